//! Every model file in `models/` loads, validates and lowers to a consistent tree.

use std::path::PathBuf;

fn model_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|entries| {
            entries
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|path| path.extension().is_some_and(|ext| ext == "toml"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

#[test]
fn every_model_file_loads_and_lowers() {
    let mut failures = Vec::new();
    let mut names = std::collections::BTreeMap::new();
    for path in model_files() {
        match modelc::model::load(&path) {
            Err(diagnostics) => failures.push(diagnostics.to_string()),
            Ok(model) => {
                let tree = model.tree();
                // Each model becomes generated/src/<name>.rs: names must not collide.
                if let Some(other) = names.insert(model.name().to_string(), path.clone()) {
                    failures.push(format!(
                        "{}: model name `{}` is also used by {}",
                        path.display(),
                        model.name(),
                        other.display()
                    ));
                }
                assert_eq!(tree.n_q(), model.coordinate_names().len());
                assert_eq!(tree.coordinate_is_angle.len(), tree.n_q());
                for (i, link) in tree.links.iter().enumerate() {
                    assert!(link.parent.is_none_or(|p| p < i), "parents first");
                }
                for k in 0..tree.n_q() {
                    assert!(tree.link_of_coordinate(k).is_some());
                }
                let total: f64 = model.bodies.iter().map(|b| b.mass).sum();
                assert!((tree.total_mass() - total).abs() < 1e-12);
            }
        }
    }
    assert!(
        failures.is_empty(),
        "model files with errors:\n{}",
        failures.join("\n")
    );
}
