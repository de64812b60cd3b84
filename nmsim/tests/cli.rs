//! End-to-end tests of the `nmsim` binary: its output on the generated models and its errors
//! on bad input (nonzero exit, a message on standard error naming the file, no panic).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn nmsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nmsim"))
        .args(args)
        .output()
        .expect("run nmsim")
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).unwrap()
}

/// A fresh directory for one test.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nmsim-cli-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn generated(name: &str) -> bool {
    let found = generated::find(name).is_some();
    if !found {
        eprintln!("model `{name}` is not generated yet: skipping");
    }
    found
}

/// A failed run: nonzero exit, nothing on standard output, a message (not a panic) on standard
/// error. Returns the message.
fn failure(output: &Output) -> String {
    assert!(!output.status.success(), "expected failure, got {output:?}");
    let message = stderr(output);
    assert!(message.starts_with("error: "), "{message}");
    assert!(!message.contains("panicked"), "{message}");
    assert!(output.stdout.is_empty(), "{}", stdout(output));
    message
}

/// The pendulum's pivot inertia, mass, centre-of-mass distance and gravity, from its model file.
fn pendulum_parameters() -> (f64, f64, f64, f64) {
    let tree = modelc::model::load(&models_dir().join("pendulum.toml"))
        .unwrap()
        .tree();
    let link = tree.links.iter().find(|l| l.mass > 0.0).unwrap();
    let [cx, cy, cz] = link.com;
    assert_eq!(cz, 0.0, "the pendulum swings about z");
    let d2 = cx * cx + cy * cy;
    assert_eq!(tree.gravity[0], 0.0, "gravity along -y");
    let g = -tree.gravity[1];
    (link.inertia[2][2] + link.mass * d2, link.mass, d2.sqrt(), g)
}

#[test]
fn eval_on_the_pendulum_prints_the_mass_matrix_forcing_and_acceleration() {
    if !generated("pendulum") {
        return;
    }
    let dir = scratch("eval");
    let state = dir.join("s.json");
    std::fs::write(&state, r#"{"q": [0.5], "u": [1.0]}"#).unwrap();
    let output = nmsim(&[
        "eval",
        "--model",
        "pendulum",
        "--state",
        state.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let value: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    for key in ["coordinates", "q", "u", "mass_matrix", "forcing", "udot"] {
        assert!(value.get(key).is_some(), "{key} missing in {value}");
    }
    let (i_pivot, m, d, g) = pendulum_parameters();
    assert_eq!(value["coordinates"], serde_json::json!(["theta"]));
    assert_eq!(value["q"][0], 0.5);
    assert_eq!(value["u"][0], 1.0);
    let m11 = value["mass_matrix"][0][0].as_f64().unwrap();
    assert!(
        (m11 - i_pivot).abs() < 1e-14 * i_pivot,
        "M = {m11}, I_pivot = {i_pivot}"
    );
    let forcing = value["forcing"][0].as_f64().unwrap();
    let expected = -m * g * d * 0.5f64.sin();
    assert!(
        (forcing - expected).abs() < 1e-13,
        "F = {forcing}, expected {expected}"
    );
    let udot = value["udot"][0].as_f64().unwrap();
    assert!((udot - expected / i_pivot).abs() < 1e-13);
    // The bob sits at the centre of mass, d from the pivot: (d sin θ, -d cos θ, 0).
    assert_eq!(value["points"], serde_json::json!(["bob"]));
    let (s, c) = 0.5f64.sin_cos();
    let expected_position = [d * s, -d * c, 0.0];
    let expected_velocity = [d * c * 1.0, d * s * 1.0, 0.0];
    for k in 0..3 {
        let p = value["point_positions"][0][k].as_f64().unwrap();
        let v = value["point_velocities"][0][k].as_f64().unwrap();
        let com = value["center_of_mass"][k].as_f64().unwrap();
        assert!(
            (p - expected_position[k]).abs() < 1e-14,
            "position[{k}] = {p}"
        );
        assert!(
            (v - expected_velocity[k]).abs() < 1e-14,
            "velocity[{k}] = {v}"
        );
        assert!(
            (com - expected_position[k]).abs() < 1e-14,
            "com[{k}] = {com}"
        );
    }
    let kinetic = value["kinetic_energy"].as_f64().unwrap();
    assert!(
        (kinetic - 0.5 * i_pivot).abs() < 1e-14,
        "kinetic energy {kinetic}"
    );
    let potential = value["potential_energy"].as_f64().unwrap();
    assert!(
        (potential + m * g * d * c).abs() < 1e-13,
        "potential energy {potential}"
    );
}

#[test]
fn eval_and_inverse_on_arrays_of_states_undo_each_other() {
    if !generated("double_pendulum") {
        return;
    }
    let dir = scratch("inverse");
    let state = dir.join("s.json");
    std::fs::write(
        &state,
        r#"[{"q": [0.3, -1.1], "u": [0.7, 2.0], "tau": [1.5, -0.25]},
            {"q": [2.0, 0.4], "u": [-1.0, 0.1]}]"#,
    )
    .unwrap();
    let output = nmsim(&[
        "eval",
        "--model",
        "double_pendulum",
        "--state",
        state.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let forward: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    let forward = forward.as_array().unwrap();
    assert_eq!(forward.len(), 2);
    // Feed the accelerations back: inverse dynamics must return the applied forces.
    let states: Vec<serde_json::Value> = forward
        .iter()
        .map(|e| serde_json::json!({"q": e["q"], "u": e["u"], "udot": e["udot"]}))
        .collect();
    std::fs::write(&state, serde_json::to_string(&states).unwrap()).unwrap();
    let output = nmsim(&[
        "inverse",
        "--model",
        "double_pendulum",
        "--state",
        state.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let inverse: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    for (k, expected) in [[1.5, -0.25], [0.0, 0.0]].iter().enumerate() {
        for (i, want) in expected.iter().enumerate() {
            let got = inverse[k]["tau"][i].as_f64().unwrap();
            assert!(
                (got - want).abs() < 1e-12,
                "state {k} tau[{i}] = {got}, expected {want}"
            );
        }
    }
    // --tau on the command line overrides the file.
    let output = nmsim(&[
        "eval",
        "--model",
        "double_pendulum",
        "--state",
        state.to_str().unwrap(),
        "--tau",
        "-1,2",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let value: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    assert_eq!(value[1]["tau"], serde_json::json!([-1.0, 2.0]));
}

#[test]
fn bad_state_files_are_reported_with_the_file_and_what_was_expected() {
    if !generated("pendulum") {
        return;
    }
    let dir = scratch("bad-state");
    let missing = dir.join("missing.json");
    let message = failure(&nmsim(&[
        "eval",
        "--model",
        "pendulum",
        "--state",
        missing.to_str().unwrap(),
    ]));
    assert!(message.contains("cannot read state file"), "{message}");
    assert!(message.contains("missing.json"), "{message}");

    let bad_json = dir.join("bad.json");
    std::fs::write(&bad_json, "{\"q\": [0.5],\n \"u\": [1.0").unwrap();
    let message = failure(&nmsim(&[
        "eval",
        "--model",
        "pendulum",
        "--state",
        bad_json.to_str().unwrap(),
    ]));
    assert!(message.contains("bad.json` is not valid JSON"), "{message}");
    assert!(message.contains("line 2"), "{message}");

    let wrong = dir.join("wrong.json");
    std::fs::write(&wrong, r#"{"q": [0.5, 0.1], "u": [1.0]}"#).unwrap();
    let message = failure(&nmsim(&[
        "eval",
        "--model",
        "pendulum",
        "--state",
        wrong.to_str().unwrap(),
    ]));
    assert!(message.contains("wrong.json"), "{message}");
    assert!(message.contains("`q` has 2 values but model `pendulum` has 1 coordinate (theta)"));

    let message = failure(&nmsim(&[
        "inverse",
        "--model",
        "pendulum",
        "--state",
        wrong.to_str().unwrap(),
    ]));
    assert!(message.contains("wrong.json"), "{message}");

    let message = failure(&nmsim(&[
        "eval",
        "--model",
        "pendulum",
        "--state",
        wrong.to_str().unwrap(),
        "--tau",
        "1,2",
    ]));
    assert!(message.contains("--tau has 2 values"), "{message}");
}

#[test]
fn an_unknown_model_lists_the_available_ones() {
    let message = failure(&nmsim(&[
        "eval",
        "--model",
        "no_such_model",
        "--state",
        "x.json",
    ]));
    assert!(
        message.contains("unknown model `no_such_model`"),
        "{message}"
    );
    for sys in generated::systems() {
        assert!(message.contains(sys.name()), "{message}");
    }
}

/// The moving joints' names in an exported file, in file order.
fn moving_joints(text: &str, format: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("joint"))
        .filter(|n| format == "mjcf" || n.attribute("type") != Some("fixed"))
        .map(|n| n.attribute("name").unwrap().to_string())
        .collect()
}

#[test]
fn export_writes_one_joint_per_coordinate_named_after_it_for_every_model() {
    let dir = scratch("export");
    let mut exported = 0;
    for entry in std::fs::read_dir(models_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let model = path.file_stem().unwrap().to_str().unwrap().to_string();
        let tree = match modelc::model::load(&path) {
            Ok(model) => model.tree(),
            Err(e) => panic!("{e}"),
        };
        for format in ["urdf", "mjcf"] {
            let out = dir.join(format!("{model}.{format}"));
            let output = nmsim(&[
                "export",
                "--model",
                &model,
                "--format",
                format,
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(
                output.status.success(),
                "{model} {format}: {}",
                stderr(&output)
            );
            let text = std::fs::read_to_string(&out).unwrap();
            let mut joints = moving_joints(&text, format);
            if format == "urdf" {
                // URDF joints follow the tree's links, whose coordinates are in index order.
                assert_eq!(joints, tree.coordinates, "{model} {format}");
            } else {
                // MJCF joints follow a depth-first walk; every coordinate appears once.
                joints.sort();
                let mut coordinates = tree.coordinates.clone();
                coordinates.sort();
                assert_eq!(joints, coordinates, "{model} {format}");
            }
        }
        exported += 1;
    }
    assert!(exported > 0, "no model files in {}", models_dir().display());
}

#[test]
fn export_reports_model_file_errors_with_their_position() {
    let dir = scratch("export-errors");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[model]\nname = \"bad\"\n\n[[bodies]]\nname = \"b\"\nmass = -1.0\ninertia = [1, 1, 1]\n",
    )
    .unwrap();
    let message = failure(&nmsim(&[
        "export",
        "--model",
        bad.to_str().unwrap(),
        "--format",
        "urdf",
    ]));
    assert!(message.contains("bad.toml:"), "{message}");
    let message = failure(&nmsim(&[
        "export",
        "--model",
        "nope",
        "--format",
        "mjcf",
        "--models-dir",
        dir.to_str().unwrap(),
    ]));
    assert!(message.contains("no model file"), "{message}");
    assert!(message.contains("bad"), "{message}");
}

/// A `.sto` file read strictly: its header's `nRows` and `nColumns`, the column labels, and
/// the rows, each with exactly one number per column.
fn read_sto(path: &Path) -> (usize, Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let (header, body) = text.split_once("endheader\n").unwrap();
    let field = |key: &str| -> usize {
        header
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no {key} in {}", path.display()))
            .parse()
            .unwrap()
    };
    let (n_rows, n_columns) = (field("nRows="), field("nColumns="));
    assert!(
        body.ends_with('\n'),
        "{} ends in a partial row",
        path.display()
    );
    let mut lines = body.lines();
    let labels: Vec<String> = lines
        .next()
        .unwrap()
        .split('\t')
        .map(String::from)
        .collect();
    assert_eq!(labels.len(), n_columns);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            let row: Vec<f64> = l.split('\t').map(|v| v.parse().unwrap()).collect();
            assert_eq!(row.len(), n_columns, "{l}");
            row
        })
        .collect();
    (n_rows, labels, rows)
}

#[test]
fn simulate_writes_a_sto_file_and_a_small_swing_returns_after_one_period() {
    if !generated("pendulum") {
        return;
    }
    let dir = scratch("simulate");
    let state = dir.join("s.json");
    let theta0 = 1e-3;
    std::fs::write(&state, format!(r#"{{"q": [{theta0}], "u": [0]}}"#)).unwrap();
    let (i_pivot, m, d, g) = pendulum_parameters();
    let period = 2.0 * std::f64::consts::PI * (i_pivot / (m * g * d)).sqrt();
    // The output directory does not exist yet: simulate creates it.
    let out = dir.join("new").join("p");
    let output = nmsim(&[
        "simulate",
        "--model",
        "pendulum",
        "--duration",
        &period.to_string(),
        "--initial-state",
        state.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--output-step",
        "0.01",
        "--no-progress",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let summary = stdout(&output);
    assert!(
        summary.contains("steps") && summary.contains("energy"),
        "{summary}"
    );
    // One pendulum, two state variables: between them they set every step.
    let set_by = summary
        .lines()
        .find_map(|l| l.strip_prefix("step size set by "))
        .unwrap_or_else(|| panic!("no step leaders in {summary}"));
    let shares: Vec<f64> = set_by
        .split(", ")
        .map(|item| {
            let (name, share) = item.rsplit_once(' ').unwrap().0.rsplit_once(' ').unwrap();
            assert!(name == "theta" || name == "theta_u", "{set_by}");
            share.parse().unwrap()
        })
        .collect();
    let total: f64 = shares.iter().sum();
    assert!((99.0..=101.0).contains(&total), "{set_by}");
    let text = std::fs::read_to_string(out.join("states.sto")).unwrap();
    let header: Vec<&str> = text.lines().take(6).collect();
    assert_eq!(header[0], "pendulum");
    assert_eq!(header[1], "version=1");
    assert_eq!(header[3], "nColumns=3");
    assert_eq!(header[4], "inDegrees=no");
    let (n_rows, labels, rows) = read_sto(&out.join("states.sto"));
    assert_eq!(labels, ["time", "theta", "theta_u"]);
    assert_eq!(n_rows, rows.len());
    assert_eq!(rows.len(), (period / 0.01).floor() as usize + 2);
    assert_eq!(rows[0], [0.0, theta0, 0.0]);
    let last = rows.last().unwrap();
    assert_eq!(last[0], period);
    // After one small-angle period the swing is back where it started: the amplitude's effect
    // on the period (a phase lag of about 2π θ0²/16) moves θ by ~θ0 · 1e-13 and θ' by ~1e-9,
    // the integration tolerance (rtol 1e-8) both by ~1e-11.
    assert!((last[1] - theta0).abs() < 1e-10, "θ(T) = {}", last[1]);
    assert!(last[2].abs() < 1e-8, "θ'(T) = {}", last[2]);
    // The CSV has the same rows with the energies, the joint angles are plotted.
    let csv = std::fs::read_to_string(out.join("simulation.csv")).unwrap();
    assert!(csv.starts_with("time,theta,theta_u,kinetic_energy,potential_energy\n"));
    assert_eq!(csv.lines().count(), rows.len() + 1);
    assert!(out.join("joint_angles.png").is_file());
}

#[test]
fn simulate_refuses_bad_settings_and_flags_that_need_muscles() {
    if !generated("pendulum") {
        return;
    }
    let dir = scratch("simulate-bad");
    let out = dir.join("p");
    let out = out.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["simulate", "--model", "pendulum", "--out-dir", out];
        args.extend_from_slice(extra);
        failure(&nmsim(&args))
    };
    let message = run(&["--integrator", "rk4"]);
    assert!(
        message.contains("--integrator rk4 needs a fixed step"),
        "{message}"
    );
    let message = run(&["--duration", "-1"]);
    assert!(
        message.contains("the duration must be a positive number of seconds, got -1"),
        "{message}"
    );
    let message = run(&["--constant-stim", "0.1", "--support"]);
    assert!(
        message.contains(
            "--constant-stim, --support apply only to models with muscles; `pendulum` has none"
        ),
        "{message}"
    );
    let message = run(&["--integrator", "rosenbrock"]);
    assert!(
        message.contains("`pendulum` has none: use dopri5 or rk4"),
        "{message}"
    );
    let state = dir.join("s.json");
    std::fs::write(&state, r#"{"q": [0.1], "activation": 0.2}"#).unwrap();
    let message = run(&["--initial-state", state.to_str().unwrap()]);
    assert!(
        message.contains("`activation` given, but model `pendulum` has no muscles"),
        "{message}"
    );
    // The old flag of the passive simulation names its replacement.
    let message = stderr(&nmsim(&["simulate", "--model", "pendulum", "--out", out]));
    assert!(message.contains("--out-dir"), "{message}");
}

#[test]
fn a_diverging_simulation_names_the_variables_and_keeps_the_rows_computed() {
    if !generated("chain") {
        return;
    }
    // RK4 with a half-second step on a spinning chain of 0.3 m links blows up within seconds.
    let dir = scratch("diverge");
    let n = generated::find("chain").unwrap().n_q();
    let state = dir.join("s.json");
    let spin = serde_json::json!({"q": vec![0.0; n], "u": vec![1.0; n]});
    std::fs::write(&state, spin.to_string()).unwrap();
    let out = dir.join("c");
    let output = nmsim(&[
        "simulate",
        "--model",
        "chain",
        "--duration",
        "1000",
        "--integrator",
        "rk4",
        "--step",
        "0.5",
        "--every-step",
        "--initial-state",
        state.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--no-progress",
    ]);
    assert!(!output.status.success());
    let message = stderr(&output);
    assert!(
        message.starts_with("error: simulation of `chain` diverged after t = "),
        "{message}"
    );
    assert!(message.contains("_u"), "{message}");
    assert!(message.contains("rows computed up to t = "), "{message}");
    let (n_rows, _, rows) = read_sto(&out.join("states.sto"));
    assert!(n_rows >= 1);
    assert_eq!(n_rows, rows.len());
    let last = &rows[n_rows - 1];
    assert_eq!(last.len(), 1 + 2 * n);
    assert!(last.iter().all(|v| v.is_finite()));
}

#[test]
fn trunk_commands_are_wired_in() {
    let dir = scratch("trunk");
    let trial = dir.join("t.trc");
    let output = nmsim(&[
        "trunk",
        "synth",
        "--truth",
        "M2",
        "--frames",
        "50",
        "--seed",
        "3",
        "--out",
        trial.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stdout(&output).starts_with("wrote "), "{}", stdout(&output));
    let text = std::fs::read_to_string(&trial).unwrap();
    assert!(
        text.starts_with("PathFileType"),
        "{}",
        &text[..text.len().min(200)]
    );
    let missing = dir.join("missing.trc");
    let message = failure(&nmsim(&[
        "trunk",
        "fit",
        missing.to_str().unwrap(),
        "--models",
        "M1",
    ]));
    assert!(message.contains("missing.trc"), "{message}");
}

#[test]
fn segments_prints_the_trunk_segments_their_masses_and_the_crossing_muscles() {
    let output = nmsim(&[
        "segments",
        "kudo3seg",
        "--models-dir",
        models_dir().to_str().unwrap(),
    ]);
    let text = stdout(&output);
    assert!(output.status.success(), "{}", stderr(&output));
    for line in [
        "trunk_t12_s1       s1 .. t12  y 0.0529 .. 0.2144 m   mass 6.620454 kg",
        "trunk_t6_t12      t12 .. t6   y 0.2144 .. 0.3758 m   mass 8.915485 kg",
        "trunk_c7_t6        t6 .. c7   y 0.3758 .. 0.5372 m   mass 7.971181 kg",
        "segments together: 23.507120 kg",
        "joint t6 (trunk_t6_t12 → trunk_c7_t6, t6_extension, t6_bending, t6_rotation): 4 muscles cross it",
        "LONGISTHOR_THOR2_r LONGISTHOR_THOR_RIB2_r LONGISTHOR_THOR2_l LONGISTHOR_THOR_RIB2_l",
    ] {
        assert!(text.contains(line), "missing `{line}` in\n{text}");
    }
    // A bad declaration is reported with its file and line.
    let dir = scratch("segments");
    let file = dir.join("bad.toml");
    let base = models_dir().join("kudo3seg.toml");
    let source = std::fs::read_to_string(&base)
        .unwrap()
        .replace(
            "extends = \"kudo2seg.toml\"",
            &format!(
                "extends = {:?}",
                models_dir().join("kudo2seg.toml").display().to_string()
            ),
        )
        .replace(
            "levels = [\"s1\", \"t12\", \"t6\", \"c7\"]",
            "levels = [\"s1\", \"t6\", \"t12\", \"c7\"]",
        );
    std::fs::write(&file, &source).unwrap();
    let line = source
        .lines()
        .position(|l| l.starts_with("levels"))
        .unwrap()
        + 1;
    let output = nmsim(&["segments", file.to_str().unwrap()]);
    let err = failure(&output);
    assert!(
        err.contains(&format!("bad.toml:{line}:")) && err.contains("`t12` is out of order"),
        "{err}"
    );
}
