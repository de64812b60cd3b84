//! The examples in `docs/model-format.md` are current: the complete example is valid and
//! lowers as the text says, and the error example produces exactly the output shown.

use modelc::model::parse;

fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/model-format.md");
    std::fs::read_to_string(path).expect("docs/model-format.md")
}

/// The fenced code blocks of `language` in the section that starts with `heading`.
fn blocks(doc: &str, heading: &str, language: &str) -> Vec<String> {
    let start = doc
        .find(heading)
        .unwrap_or_else(|| panic!("no section {heading:?}"));
    let section = &doc[start + heading.len()..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    let fence = format!("```{language}\n");
    let mut out = Vec::new();
    let mut rest = section;
    while let Some(open) = rest.find(&fence) {
        let body = &rest[open + fence.len()..];
        let close = body.find("```").expect("closed fence");
        out.push(body[..close].to_string());
        rest = &body[close..][3..];
    }
    out
}

#[test]
fn complete_example_is_valid_and_lowers_as_documented() {
    let doc = doc();
    let example = &blocks(&doc, "## Complete example", "toml")[0];
    let model = parse(example, "leg.toml").unwrap_or_else(|e| panic!("{e}"));
    let tree = model.tree();
    let links: Vec<&str> = tree.links.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(links, ["thigh", "shank", "ankle:ankle_angle", "foot"]);
    assert_eq!(
        tree.coordinates,
        ["hip_flexion", "knee_angle", "ankle_angle", "subtalar_angle"]
    );
    assert_eq!(tree.force_points(), [0]);
}

#[test]
fn error_example_output_is_current() {
    let doc = doc();
    let source = &blocks(&doc, "## Errors", "toml")[0];
    let expected = &blocks(&doc, "## Errors", "text")[0];
    let errors = parse(source, "bad.toml").expect_err("the example is invalid");
    assert_eq!(errors.to_string(), expected.trim_end());
}

#[test]
fn model_section_example_is_valid() {
    let doc = doc();
    let example = &blocks(&doc, "## `[model]`", "toml")[0];
    let model = parse(example, "m.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.name(), "double_pendulum");
    assert_eq!(model.gravity, [0.0, -9.81, 0.0]);
}
