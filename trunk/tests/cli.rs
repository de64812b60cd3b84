//! The `nmsim trunk` commands end to end on synthetic files.

use clap::Parser;
use std::path::PathBuf;
use trunk::cli::{run, run_aicc, AiccArgs, TrunkArgs};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: TrunkArgs,
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trunk-cli-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn trunk(args: &[&str]) -> Result<(), Box<dyn std::error::Error>> {
    let mut argv = vec!["trunk"];
    argv.extend_from_slice(args);
    run(Cli::try_parse_from(argv)?.args)
}

#[test]
fn synth_then_aicc_selects_the_generating_model_and_prints_json() {
    let dir = scratch("aicc");
    let trial = dir.join("m2.trc");
    let stat = dir.join("m2_static.trc");
    trunk(&[
        "synth",
        "--truth",
        "M2",
        "--noise-mm",
        "1",
        "--seed",
        "5",
        "--frames",
        "150",
        "--rate",
        "50",
        "--out",
        trial.to_str().unwrap(),
        "--static-out",
        stat.to_str().unwrap(),
    ])
    .unwrap();
    let json = run_aicc(&AiccArgs {
        files: vec![trial.clone()],
        models: "M1,M2,M3,M6".into(),
        static_files: vec![stat],
        out_dir: dir.join("out"),
        up: "auto".into(),
    })
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["selected"], "M2", "{json}");
    for m in ["M1", "M2", "M3", "M6"] {
        assert!(v["aicc"][m].is_f64(), "{json}");
    }
    assert!(dir.join("out/aicc.csv").exists());
    assert!(dir.join("out/aicc.png").exists());
    // fit and deform run on the same file and write their tables.
    trunk(&[
        "fit",
        trial.to_str().unwrap(),
        "--models",
        "M1,M2",
        "--out-dir",
        dir.join("fit").to_str().unwrap(),
    ])
    .unwrap();
    let table = std::fs::read_to_string(dir.join("fit/table_3_2.csv")).unwrap();
    assert!(table.lines().nth(1).unwrap().starts_with("M1,6,"));
    trunk(&[
        "deform",
        trial.to_str().unwrap(),
        "--out-dir",
        dir.join("deform").to_str().unwrap(),
    ])
    .unwrap();
    assert!(dir.join("deform/table_2_1.csv").exists());
    assert!(dir.join("deform/normal_sd_frontal.png").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_file_without_the_grid_names_the_missing_markers() {
    let gait = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc");
    if !gait.exists() {
        return;
    }
    let dir = scratch("missing");
    let err = trunk(&[
        "fit",
        gait.to_str().unwrap(),
        "--out-dir",
        dir.to_str().unwrap(),
    ])
    .unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("missing markers B.R1C1, B.R1C2"),
        "{message}"
    );
    assert!(message.contains("F.R7C5"), "{message}");
    let err = trunk(&[
        "deform",
        gait.to_str().unwrap(),
        "--out-dir",
        dir.to_str().unwrap(),
    ])
    .unwrap_err();
    assert!(err.to_string().contains("B.R{row}C{col}"), "{err}");
    let err = trunk(&["synth", "--truth", "M4", "--out", "x.trc"]).unwrap_err();
    assert!(err.to_string().contains("M4"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sparse_trunk_markers_of_the_gait2392_trial() {
    let gait = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc");
    if !gait.exists() {
        return;
    }
    let dir = scratch("sparse");
    trunk(&[
        "deform",
        gait.to_str().unwrap(),
        "--markers",
        "Sternum,R.Acromium,L.Acromium,V.Sacral",
        "--out-dir",
        dir.to_str().unwrap(),
    ])
    .unwrap();
    let pairs = std::fs::read_to_string(dir.join("marker_set_distance_cv.csv")).unwrap();
    assert_eq!(pairs.lines().count(), 1 + 6);
    std::fs::remove_dir_all(&dir).ok();
}
