//! Snapshots of the generated code of the small models: one formatted snapshot per model
//! file. Review changes with `cargo insta review`.

#[test]
fn generated_code_of_small_models() {
    insta::glob!(
        "../../models",
        "{pendulum,double_pendulum,free_body,muscle_arm}.toml",
        |path| {
            let source = std::fs::read_to_string(path).expect("model file is readable");
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("model");
            let compiled = modelc::compile(&source, &format!("models/{name}"))
                .unwrap_or_else(|d| panic!("{d}"));
            insta::assert_snapshot!(compiled.source);
        }
    );
}
