//! Validation errors: each kind of mistake produces its message at the right line and column,
//! and a file with several mistakes reports all of them.

use modelc::model::{load, parse, Diagnostic};

/// The diagnostics for `source`, which must be invalid.
fn errors(source: &str) -> Vec<Diagnostic> {
    match parse(source, "bad.toml") {
        Ok(_) => panic!("the model should be rejected:\n{source}"),
        Err(diagnostics) => diagnostics.errors,
    }
}

/// Asserts that `source` produces exactly one error, at `line`:`column`, whose message
/// contains every one of `parts`.
#[track_caller]
fn assert_single(source: &str, line: usize, column: usize, parts: &[&str]) {
    let errors = errors(source);
    assert_eq!(errors.len(), 1, "expected one error, got {errors:#?}");
    assert_error(&errors[0], line, column, parts);
}

#[track_caller]
fn assert_error(error: &Diagnostic, line: usize, column: usize, parts: &[&str]) {
    assert_eq!(error.file, "bad.toml");
    assert_eq!(
        (error.line, error.column),
        (line, column),
        "position of: {}",
        error.message
    );
    for part in parts {
        assert!(
            error.message.contains(part),
            "message {:?} should contain {part:?}",
            error.message
        );
    }
}

/// A valid two-body model; tests replace one line or append to it. Line numbers below refer
/// to this text (line 1 is `[model]`).
const VALID: &str = r#"[model]
name = "leg"

[[bodies]]
name = "thigh"
mass = 8.0
inertia = [0.15, 0.03, 0.16]

[[bodies]]
name = "shank"
mass = 3.5
inertia = [0.05, 0.005, 0.05]

[[joints]]
name = "hip"
type = "revolute"
parent = "ground"
child = "thigh"
axis = [0, 0, 1]
coordinate = "hip_flexion"

[[joints]]
name = "knee"
type = "revolute"
parent = "thigh"
child = "shank"
parent_point = [0, -0.4, 0]
axis = [0, 0, 1]
coordinate = "knee_angle"
"#;

/// `VALID` with the (unique) text `from` replaced by `to`.
fn with(from: &str, to: &str) -> String {
    assert_eq!(VALID.matches(from).count(), 1, "{from:?} must occur once");
    VALID.replace(from, to)
}

#[test]
fn the_base_model_is_valid() {
    let model = parse(VALID, "leg.toml").expect("valid");
    assert_eq!(model.name(), "leg");
    assert_eq!(model.source_file(), "leg.toml");
    assert_eq!(model.description(), None);
    assert_eq!(model.coordinate_names(), ["hip_flexion", "knee_angle"]);
}

#[test]
fn toml_syntax_error_has_a_position() {
    let source = with("mass = 8.0", "mass = = 8.0");
    let errors = errors(&source);
    assert_eq!(errors.len(), 1);
    assert_eq!(errors[0].line, 6);
    assert!(errors[0].column >= 7, "{:?}", errors[0]);
    assert!(
        errors[0].message.starts_with("TOML syntax"),
        "{:?}",
        errors[0]
    );
}

#[test]
fn unknown_key_lists_the_allowed_keys_and_suggests_the_closest() {
    // The misspelt key is unknown, and the key it should have been is missing.
    let errors = errors(&with("mass = 8.0", "masss = 8.0"));
    assert_eq!(errors.len(), 2, "{errors:#?}");
    assert_error(
        &errors[0],
        4,
        1,
        &["body `thigh`: missing required key `mass`"],
    );
    assert_error(
        &errors[1],
        6,
        1,
        &[
            "body `thigh`: unknown key `masss`",
            "did you mean `mass`?",
            "allowed keys: `name`, `mass`, `com`, `inertia`",
        ],
    );
}

#[test]
fn missing_required_key_points_at_the_table_header() {
    assert_single(
        &with("mass = 8.0\n", ""),
        4,
        1,
        &["body `thigh`: missing required key `mass` (a positive number (kg))"],
    );
}

#[test]
fn unknown_top_level_table_is_an_error() {
    let source = format!("{VALID}\n[[ligaments]]\nname = \"x\"\n");
    assert_single(
        &source,
        31,
        3,
        &[
            "unknown top-level table `ligaments`",
            "`model`, `bodies`, `joints`, `points`",
        ],
    );
}

#[test]
fn section_with_the_wrong_shape() {
    let source = format!("{VALID}\n[points]\nname = \"x\"\n");
    assert_single(
        &source,
        31,
        1,
        &["`points` must be an array of tables ([[points]])"],
    );
}

#[test]
fn missing_model_table() {
    let source = VALID.replace("[model]\nname = \"leg\"\n", "");
    assert_single(&source, 1, 1, &["missing the [model] table"]);
}

#[test]
fn model_name_must_be_a_lowercase_identifier() {
    assert_single(
        &with("name = \"leg\"", "name = \"Leg-1\""),
        2,
        8,
        &["[model]: `name` must match [a-z][a-z0-9_]*", "\"Leg-1\""],
    );
}

#[test]
fn wrong_type() {
    assert_single(
        &with("mass = 8.0", "mass = \"8.0\""),
        6,
        8,
        &["body `thigh`: `mass` must be a number, found a string"],
    );
    assert_single(
        &with("coordinate = \"hip_flexion\"", "coordinate = 3"),
        20,
        14,
        &["joint `hip`: `coordinate` must be a string, found an integer"],
    );
}

#[test]
fn wrong_array_length() {
    let source = with("mass = 8.0", "mass = 8.0\ncom = [1, 2]");
    assert_single(
        &source,
        7,
        7,
        &["body `thigh`: `com` must be an array of 3 numbers [x, y, z], found 2 elements"],
    );
    assert_single(
        &with(
            "inertia = [0.15, 0.03, 0.16]",
            "inertia = [0.15, 0.03, 0.16, 0]",
        ),
        7,
        11,
        &["must have 3 numbers [Ixx, Iyy, Izz] or 6 [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], found 4"],
    );
}

#[test]
fn array_element_of_the_wrong_type_is_located() {
    assert_single(
        &with(
            "axis = [0, 0, 1]\ncoordinate = \"hip",
            "axis = [0, \"y\", 1]\ncoordinate = \"hip",
        ),
        19,
        12,
        &["joint `hip`: `axis`[1] must be a number, found a string"],
    );
}

#[test]
fn non_finite_numbers_are_rejected() {
    assert_single(
        &with("mass = 8.0", "mass = nan"),
        6,
        8,
        &["`mass` must be a finite number, found NaN"],
    );
    assert_single(
        &with("parent_point = [0, -0.4, 0]", "parent_point = [0, inf, 0]"),
        27,
        20,
        &["`parent_point`[1] must be a finite number, found inf"],
    );
}

#[test]
fn non_positive_mass() {
    for mass in ["0", "-1.5"] {
        assert_single(
            &with("mass = 8.0", &format!("mass = {mass}")),
            6,
            8,
            &["body `thigh`: `mass` must be positive"],
        );
    }
}

#[test]
fn inertia_not_positive_definite() {
    // Off-diagonal products so large that one principal moment is negative.
    assert_single(
        &with(
            "inertia = [0.15, 0.03, 0.16]",
            "inertia = [1, 1, 1, 2, 0, 0]",
        ),
        7,
        11,
        &[
            "body `thigh`: `inertia` must be positive definite",
            "principal moments are [-1, 1, 3]",
        ],
    );
    assert_single(
        &with("inertia = [0.15, 0.03, 0.16]", "inertia = [0, 1, 1]"),
        7,
        11,
        &["must be positive definite"],
    );
}

#[test]
fn inertia_violating_the_triangle_inequality() {
    assert_single(
        &with("inertia = [0.15, 0.03, 0.16]", "inertia = [1, 1, 3]"),
        7,
        11,
        &["violates the triangle inequality: principal moment 3 exceeds the sum of the other two (1 + 1)"],
    );
    // The check uses principal moments: these diagonal entries satisfy the inequality but the
    // products rotate the tensor to principal moments 1, 2 and 4.
    // [[2.5, 1.5, 0], [1.5, 2.5, 0], [0, 0, 2]] has eigenvalues 1, 4 (in the x-y plane) and 2.
    assert_single(
        &with(
            "inertia = [0.15, 0.03, 0.16]",
            "inertia = [2.5, 2.5, 2, 1.5, 0, 0]",
        ),
        7,
        11,
        &["principal moment 4 exceeds the sum of the other two (1 + 2)"],
    );
    // A flat plate (Izz = Ixx + Iyy exactly) is allowed.
    parse(
        &with(
            "inertia = [0.15, 0.03, 0.16]",
            "inertia = [0.1, 0.06, 0.16]",
        ),
        "ok.toml",
    )
    .expect("a flat plate is physical");
}

#[test]
fn duplicate_names() {
    let source = with(
        "[[joints]]\nname = \"hip\"",
        "[[bodies]]\nname = \"thigh\"\nmass = 1\ninertia = [1, 1, 1]\n\n[[joints]]\nname = \"hip\"",
    );
    assert_single(
        &source,
        15,
        8,
        &["duplicate body name `thigh` (first defined at line 5)"],
    );
}

#[test]
fn duplicate_joint_and_coordinate_names() {
    let source = with("name = \"knee\"", "name = \"hip\"");
    assert_single(
        &source,
        23,
        8,
        &["duplicate joint name `hip` (first defined at line 15)"],
    );
    let source = with(
        "coordinate = \"knee_angle\"",
        "coordinate = \"hip_flexion\"",
    );
    assert_single(
        &source,
        29,
        14,
        &["duplicate coordinate name `hip_flexion` (first defined in joint `hip` at line 20)"],
    );
}

#[test]
fn duplicate_point_names() {
    let source = format!(
        "{VALID}\n[[points]]\nname = \"p\"\nbody = \"thigh\"\nposition = [0, 0, 0]\n\n[[points]]\nname = \"p\"\nbody = \"shank\"\nposition = [0, 0, 0]\n"
    );
    assert_single(
        &source,
        37,
        8,
        &["duplicate point name `p` (first defined at line 32)"],
    );
}

#[test]
fn unknown_parent_lists_the_bodies() {
    assert_single(
        &with("parent = \"thigh\"", "parent = \"thig\""),
        25,
        10,
        &[
            "joint `knee`: unknown parent `thig`",
            "did you mean `thigh`?",
            "bodies: `thigh`, `shank`; or `ground`",
        ],
    );
}

#[test]
fn unknown_child_and_point_body() {
    // Renaming the child leaves `shank` without a joint: two errors.
    let errors = errors(&with("child = \"shank\"", "child = \"foot\""));
    assert_eq!(errors.len(), 2, "{errors:#?}");
    assert_error(
        &errors[0],
        10,
        8,
        &["body `shank` is not the child of any joint"],
    );
    assert_error(
        &errors[1],
        26,
        9,
        &[
            "joint `knee`: unknown child `foot`",
            "bodies: `thigh`, `shank`",
        ],
    );

    let source =
        format!("{VALID}\n[[points]]\nname = \"p\"\nbody = \"shnak\"\nposition = [0, 0, 0]\n");
    assert_single(
        &source,
        33,
        8,
        &["point `p`: unknown body `shnak`", "did you mean `shank`?"],
    );
}

#[test]
fn points_on_ground_are_rejected_with_an_explanation() {
    let source = format!(
        "{VALID}\n[[points]]\nname = \"origin\"\nbody = \"ground\"\nposition = [0, 0, 0]\n"
    );
    assert_single(&source, 33, 8, &["points on `ground` are not supported"]);
}

#[test]
fn ground_is_reserved() {
    let errors = errors(&with("name = \"shank\"", "name = \"ground\""));
    assert_error(&errors[0], 10, 8, &["body name `ground` is reserved"]);
}

#[test]
fn disconnected_body() {
    let source = with(
        "[[bodies]]\nname = \"shank\"",
        "[[bodies]]\nname = \"foot\"\nmass = 1\ninertia = [1, 1, 1]\n\n[[bodies]]\nname = \"shank\"",
    );
    assert_single(
        &source,
        10,
        8,
        &["body `foot` is not the child of any joint; add a joint with `child = \"foot\"`"],
    );
}

#[test]
fn body_that_is_the_child_of_two_joints() {
    let source = format!(
        "{VALID}\n[[joints]]\nname = \"extra\"\ntype = \"weld\"\nparent = \"ground\"\nchild = \"shank\"\n"
    );
    assert_single(
        &source,
        35,
        9,
        &["joint `extra`: body `shank` is already the child of joint `knee` (line 22); every body is the child of exactly one joint"],
    );
}

#[test]
fn joint_connecting_a_body_to_itself() {
    let source = with("parent = \"thigh\"", "parent = \"shank\"");
    let errors = errors(&source);
    assert_eq!(errors.len(), 1, "{errors:#?}");
    assert_error(
        &errors[0],
        26,
        9,
        &["joint `knee` connects body `shank` to itself"],
    );
}

#[test]
fn cycle_of_joints() {
    // hip: shank -> thigh and knee: thigh -> shank, with nothing on the ground.
    let source = with("parent = \"ground\"", "parent = \"shank\"");
    assert_single(
        &source,
        14,
        1,
        &[
            "joints `hip`, `knee` form a cycle (`shank` → `thigh` → `shank`)",
            "tree rooted at `ground`",
        ],
    );
}

#[test]
fn joints_listed_before_their_parents_joint() {
    // Swap the two joint tables.
    let hip = &VALID[VALID.find("[[joints]]\nname = \"hip\"").unwrap()
        ..VALID.find("[[joints]]\nname = \"knee\"").unwrap()];
    let knee = &VALID[VALID.find("[[joints]]\nname = \"knee\"").unwrap()..];
    let source = VALID.replace(hip, "").replace(knee, "") + knee + "\n" + hip;
    let errors = errors(&source);
    assert_eq!(errors.len(), 1, "{errors:#?}");
    assert_error(
        &errors[0],
        17,
        10,
        &["joint `knee` is listed before joint `hip` (line 23), which connects its parent `thigh`; list joints parents first"],
    );
}

#[test]
fn unknown_joint_type() {
    assert_single(
        &with(
            "type = \"revolute\"\nparent = \"ground\"",
            "type = \"hinge\"\nparent = \"ground\"",
        ),
        16,
        8,
        &[
            "joint `hip`: unknown joint type `hinge`",
            "expected one of: `free`, `ball`, `revolute`, `prismatic`, `weld`, `sequence`",
        ],
    );
}

#[test]
fn key_not_allowed_for_the_joint_type() {
    let source = with(
        "axis = [0, 0, 1]\ncoordinate = \"knee_angle\"",
        "axis = [0, 0, 1]\ncoordinate = \"knee_angle\"\naxes = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
    );
    assert_single(
        &source,
        30,
        1,
        &["joint `knee`: key `axes` is not allowed for a `revolute` joint (it takes `axis`, `coordinate`)"],
    );
    let source = with(
        "type = \"revolute\"\nparent = \"thigh\"",
        "type = \"weld\"\nparent = \"thigh\"",
    );
    let errors = errors(&source);
    assert_eq!(errors.len(), 2, "{errors:#?}");
    assert_error(
        &errors[0],
        28,
        1,
        &["key `axis` is not allowed for a `weld` joint (it takes no coordinates or axes)"],
    );
    assert_error(
        &errors[1],
        29,
        1,
        &["key `coordinate` is not allowed for a `weld` joint"],
    );
}

#[test]
fn zero_length_axis() {
    assert_single(
        &with(
            "axis = [0, 0, 1]\ncoordinate = \"hip",
            "axis = [0, 0, 0]\ncoordinate = \"hip",
        ),
        19,
        8,
        &["joint `hip`: `axis` must be a non-zero axis"],
    );
}

#[test]
fn wrong_number_of_coordinates_for_the_joint_type() {
    let source = with(
        "type = \"revolute\"\nparent = \"thigh\"\nchild = \"shank\"\nparent_point = [0, -0.4, 0]\naxis = [0, 0, 1]\ncoordinate = \"knee_angle\"",
        "type = \"ball\"\nparent = \"thigh\"\nchild = \"shank\"\ncoordinates = [\"a\", \"b\"]",
    );
    assert_single(
        &source,
        27,
        15,
        &["joint `knee`: `coordinates` must list 3 names (a `ball` joint has 3 coordinates), found 2"],
    );
    let source = with(
        "type = \"revolute\"\nparent = \"ground\"\nchild = \"thigh\"\naxis = [0, 0, 1]\ncoordinate = \"hip_flexion\"",
        "type = \"free\"\nparent = \"ground\"\nchild = \"thigh\"\ncoordinates = [\"x\", \"y\", \"z\"]",
    );
    assert_single(
        &source,
        19,
        15,
        &["must list 6 names (a `free` joint has 6 coordinates), found 3"],
    );
}

#[test]
fn ball_axes_must_be_three_non_parallel_axes() {
    let ball = |axes: &str| {
        with(
            "type = \"revolute\"\nparent = \"thigh\"\nchild = \"shank\"\nparent_point = [0, -0.4, 0]\naxis = [0, 0, 1]\ncoordinate = \"knee_angle\"",
            &format!("type = \"ball\"\nparent = \"thigh\"\nchild = \"shank\"\ncoordinates = [\"a\", \"b\", \"c\"]\naxes = {axes}"),
        )
    };
    assert_single(
        &ball("[[1, 0, 0], [0, 1, 0]]"),
        28,
        8,
        &["`axes` must be an array of 3 axes"],
    );
    assert_single(
        &ball("[[1, 0, 0], [0, 0, 0], [0, 0, 1]]"),
        28,
        20,
        &["`axes`[1] must be a non-zero axis"],
    );
    assert_single(
        &ball("[[1, 0, 0], [2, 0, 0], [0, 0, 1]]"),
        28,
        8,
        &["joint `knee`: `axes`[0] and `axes`[1] are parallel"],
    );
    parse(&ball("[[1, 0, 0], [0, 1, 0], [1, 0, 0]]"), "ok.toml")
        .expect("x-y-x Euler angles are fine");
}

#[test]
fn sequence_step_errors() {
    let sequence = |steps: &str| {
        with(
            "type = \"revolute\"\nparent = \"thigh\"\nchild = \"shank\"\nparent_point = [0, -0.4, 0]\naxis = [0, 0, 1]\ncoordinate = \"knee_angle\"",
            &format!("type = \"sequence\"\nparent = \"thigh\"\nchild = \"shank\"\nsteps = [{steps}]"),
        )
    };
    // Line 27 is `steps = [...`; the first step starts at column 10.
    assert_single(
        &sequence(""),
        27,
        9,
        &["joint `knee`: `steps` must have at least one step"],
    );
    assert_single(
        &sequence("{ rotate = [0, 0, 1] }"),
        27,
        10,
        &["joint `knee` step 1: missing required key `coordinate`"],
    );
    assert_single(
        &sequence("{ offset = [0, 1, 0], angle = 3 }"),
        27,
        32,
        &["joint `knee` step 1: key `angle` is not allowed in an `offset` step (it takes `offset`)"],
    );
    let errors = errors(&sequence(
        "{ rotate = [0, 0, 1], coordinate = \"k\" }, { spin = 1 }",
    ));
    assert_eq!(errors.len(), 2, "{errors:#?}");
    assert_error(
        &errors[0],
        27,
        52,
        &["joint `knee` step 2: a step must have one of `rotate`, `translate`, `offset`, `rotate_fixed_deg`"],
    );
    assert_error(
        &errors[1],
        27,
        54,
        &["joint `knee` step 2: unknown key `spin`"],
    );
}

#[test]
fn sequence_step_with_two_kinds_and_unknown_keys() {
    let source = with(
        "type = \"revolute\"\nparent = \"thigh\"\nchild = \"shank\"\nparent_point = [0, -0.4, 0]\naxis = [0, 0, 1]\ncoordinate = \"knee_angle\"",
        "type = \"sequence\"\nparent = \"thigh\"\nchild = \"shank\"\nsteps = [{ rotate = [0, 0, 1], offset = [1, 0, 0] }, { spin = 1 }, { rotate_fixed_deg = [1, 0, 0] }]",
    );
    let errors = errors(&source);
    assert_eq!(errors.len(), 4, "{errors:#?}");
    assert_error(
        &errors[0],
        27,
        32,
        &["step 1: a step does one thing, but this one has both `rotate` and `offset`"],
    );
    assert_error(&errors[1], 27, 54, &["step 2: a step must have one of"]);
    assert_error(&errors[2], 27, 56, &["step 2: unknown key `spin`"]);
    assert_error(
        &errors[3],
        27,
        68,
        &["step 3: missing required key `angle`"],
    );
}

#[test]
fn names_must_be_identifiers() {
    assert_single(
        &with("coordinate = \"knee_angle\"", "coordinate = \"knee angle\""),
        29,
        14,
        &[
            "joint `knee`: `coordinate` must be an identifier",
            "\"knee angle\"",
        ],
    );
}

#[test]
fn a_file_with_many_errors_reports_all_of_them_in_source_order() {
    let source = r#"[model]
name = "Bad"
colour = "red"

[[bodies]]
name = "thigh"
mass = -1
com = [1, 2]
inertia = [1, 1, 3]

[[bodies]]
name = "thigh"
mass = 1
inertia = [1, 1, 1]

[[joints]]
name = "hip"
type = "ball"
parent = "pelvis"
child = "thigh"
coordinates = ["a", "b"]
axis = [1, 0, 0]

[[points]]
name = "marker"
body = "thigh"
position = [0, 0]
force = "yes"
"#;
    let errors = errors(source);
    let positions: Vec<(usize, usize)> = errors.iter().map(|e| (e.line, e.column)).collect();
    assert_eq!(
        positions,
        [
            (2, 8),
            (3, 1),
            (7, 8),
            (8, 7),
            (9, 11),
            (12, 8),
            (19, 10),
            (21, 15),
            (22, 1),
            (27, 12),
            (28, 9)
        ],
        "{errors:#?}"
    );
    let text = parse(source, "bad.toml").unwrap_err().to_string();
    assert_eq!(text.lines().count(), errors.len());
    assert!(
        text.starts_with("bad.toml:2:8: error: [model]: `name` must match"),
        "{text}"
    );
}

#[test]
fn load_reports_a_missing_file_without_a_position() {
    let path = std::path::Path::new("/nonexistent/model.toml");
    let diagnostics = load(path).unwrap_err();
    assert_eq!(diagnostics.errors.len(), 1);
    assert_eq!(diagnostics.errors[0].line, 0);
    let text = diagnostics.to_string();
    assert!(
        text.starts_with("/nonexistent/model.toml: error: cannot read the model file"),
        "{text}"
    );
}

#[test]
fn columns_count_characters_not_bytes() {
    // `é` is two bytes in UTF-8; the error at `masss` is still reported at character columns.
    let source = with("mass = 8.0", "# é\n  masss = 8.0\nmass = 8.0");
    assert_single(&source, 7, 3, &["unknown key `masss`"]);
    let source = with(
        "name = \"thigh\"\nmass = 8.0",
        "name = \"thigh\"\nmass = 8.0\ncom = [\"é\", 0, 0]",
    );
    assert_single(
        &source,
        7,
        8,
        &["`com`[0] must be a number, found a string"],
    );
}

/// `VALID` with one muscle from the thigh to the shank, with `extra` lines in its table.
fn with_muscle(extra: &str) -> String {
    format!(
        "{VALID}\n[[muscles]]\nname = \"vas\"\nfmax = 1000.0\noptimal_fiber_length = 0.1\n\
         tendon_slack_length = 0.2\npennation_deg = 3.0\nfast_twitch = 0.5\n{extra}\
         path = [{{ body = \"thigh\", position = [0.03, -0.1, 0] }}, \
         {{ body = \"shank\", position = [0.04, 0.0, 0] }}]\n"
    )
}

#[test]
fn tendon_reference_length_defaults_to_the_slack_length_and_must_be_positive() {
    let lowered = |source: &str| {
        let model = parse(source, "m.toml").expect("valid");
        let tree = model.tree();
        model.force_elements(&tree).muscles[0].params
    };
    let p = lowered(&with_muscle(""));
    assert_eq!((p.l_slack, p.see_reference_length), (0.2, None));
    let p = lowered(&with_muscle("tendon_reference_length = 0.35\n"));
    assert_eq!((p.l_slack, p.see_reference_length), (0.2, Some(0.35)));
    for bad in ["0", "-0.02"] {
        let source = with_muscle(&format!("tendon_reference_length = {bad}\n"));
        let line = source
            .lines()
            .position(|l| l.starts_with("tendon_reference_length"))
            .unwrap()
            + 1;
        assert_single(
            &source,
            line,
            27,
            &["muscle `vas`: `tendon_reference_length` must be positive"],
        );
    }
}
