//! `nmsim optimize` end to end on kudo2seg with a tiny simulated time (0.02 s, so each
//! evaluation is cheap): a run killed with SIGKILL and resumed gives the same files, byte for
//! byte, as an uninterrupted run (which used another number of threads); bad configuration
//! files are rejected with the file, the place and what was expected.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn nmsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_nmsim"))
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nmsim-optimize-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The shared data folder (the Gait2392 trial and the Rajagopal EMG), if this machine has it.
fn shared_data() -> Option<PathBuf> {
    let dir = measured_motion::shared_data_dir(Path::new(env!("CARGO_MANIFEST_DIR")));
    if dir.is_none() {
        eprintln!("skipped: no shared data folder (set NMSIM_SHARED_DATA)");
    }
    dir
}

fn data_dir() -> PathBuf {
    shared_data().expect("the shared data folder (set NMSIM_SHARED_DATA)")
}

/// A tiny run: thesis parametrisation, CMA-ES with λ = 6, the Gait2392 start and the EMG
/// start guess, 0.02 s simulated.
fn config(dir: &Path) -> PathBuf {
    let data = data_dir();
    let text = format!(
        r#"model = "kudo2seg"
seed = 11

[parametrisation]
form = "thesis"

[optimizer]
method = "cmaes"
sigma0 = 0.2
population = 6
max_iterations = 4

[simulation]
duration_s = 0.02

[initial_state]
source = "gait2392"
gait2392 = "{}"

[start]
guess = "emg"
data_dir = "{}"
"#,
        data.join("opensim-models/Pipelines/Gait2392_Simbody")
            .display(),
        data.display()
    );
    let path = dir.join("config.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

const FILES: [&str; 5] = [
    "history.csv",
    "checkpoint.json",
    "best.json",
    "best_stimulation.csv",
    "start_stimulation.csv",
];

#[test]
fn a_killed_run_resumes_to_the_uninterrupted_result() {
    if generated::find("kudo2seg").is_none() || shared_data().is_none() {
        eprintln!("kudo2seg is not generated yet: skipping");
        return;
    }
    let dir = scratch("resume");
    let cfg = config(&dir);
    let (a, b) = (dir.join("a"), dir.join("b"));
    let run = |out: &Path, threads: &str, extra: &[&str]| {
        let mut c = nmsim();
        c.args([
            "optimize",
            cfg.to_str().unwrap(),
            "--no-progress",
            "--threads",
            threads,
            "--out",
        ])
        .arg(out)
        .args(extra);
        c
    };
    let text = ok(run(&a, "1", &[]).output().unwrap());
    assert!(text.contains("4 iterations, 24 evaluations"), "{text}");

    // The same run on 2 threads, killed once its first checkpoint is there.
    let mut child = run(&b, "2", &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !b.join("checkpoint.json").exists() && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    let resumed = ok(run(&b, "2", &["--resume"]).output().unwrap());
    assert!(resumed.contains("stopped: 4 iterations"), "{resumed}");
    for f in FILES {
        let (fa, fb) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(fa == fb, "{f} differs after the resume");
    }
    assert!(b.join("convergence.png").exists());

    // A second start in the same folder is refused; a resume with a changed configuration too.
    let again = run(&b, "2", &[]).output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("already holds a run"));
    std::fs::write(
        &cfg,
        std::fs::read_to_string(&cfg)
            .unwrap()
            .replace("seed = 11", "seed = 12"),
    )
    .unwrap();
    let changed = run(&b, "2", &["--resume"]).output().unwrap();
    assert!(!changed.status.success());
    assert!(String::from_utf8_lossy(&changed.stderr)
        .contains("differs from the configuration the run started with"));
}

#[test]
fn bad_configuration_files_name_the_file_place_and_expectation() {
    if shared_data().is_none() {
        return;
    }
    let dir = scratch("bad");
    let cfg = config(&dir);
    let text = std::fs::read_to_string(&cfg).unwrap();
    let cases = [
        ("sigma0 = 0.2", "sigma0 = 0", ":9:10: `optimizer.sigma0` is 0; expected a positive number"),
        ("form = \"thesis\"", "form = \"splines\"", ":5:8: `parametrisation.form` is \"splines\"; expected one of \"thesis\", \"piecewise-linear\""),
        ("duration_s = 0.02", "duration = 0.02", ":14:1: unknown field `duration`"),
    ];
    for (from, to, want) in cases {
        std::fs::write(&cfg, text.replace(from, to)).unwrap();
        let out = nmsim()
            .args(["optimize", cfg.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(!err.contains("panicked"), "{err}");
        let expected = format!("error: {}{want}", cfg.display());
        assert!(err.starts_with(&expected), "{err}\nexpected: {expected}");
    }
}

/// A tiny configuration that needs no shared data: the standing posture, the middle of every
/// range as the start, 0.02 s simulated.
fn standing_config(dir: &Path) -> PathBuf {
    let text = r#"model = "kudo2seg"
seed = 3

[parametrisation]
form = "thesis"

[optimizer]
method = "cmaes"
sigma0 = 0.01

[simulation]
duration_s = 0.02

[initial_state]
source = "standing"
"#;
    let path = dir.join("standing.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn probe_sigma_prints_one_row_per_step_size_the_same_on_any_thread_count() {
    let dir = scratch("probe");
    let config = standing_config(&dir);
    let probe = |threads: &str, json: &str| {
        ok(nmsim()
            .args(["probe-sigma", config.to_str().unwrap(), "--samples", "3"])
            .args(["--sigmas", "0.001,0.1", "--seed", "5", "--threads", threads])
            .args(["--json", dir.join(json).to_str().unwrap()])
            .output()
            .unwrap())
    };
    let one = probe("1", "one.json");
    let two = probe("2", "two.json");
    // Everything but the evaluator's thread count and the JSON file's name.
    let body = |s: &str| {
        s.lines()
            .skip(1)
            .filter(|l| !l.starts_with("wrote "))
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    assert_eq!(body(&one), body(&two), "{one}\n{two}");
    let rows: Vec<&str> = one
        .lines()
        .filter(|l| l.trim_start().starts_with("0.001") || l.trim_start().starts_with("0.1"))
        .collect();
    assert_eq!(rows.len(), 2, "{one}");
    assert!(one.contains("start: J = "), "{one}");
    let a = std::fs::read_to_string(dir.join("one.json")).unwrap();
    let b = std::fs::read_to_string(dir.join("two.json")).unwrap();
    assert_eq!(a, b);
    let json: serde_json::Value = serde_json::from_str(&a).unwrap();
    assert_eq!(json["probes"].as_array().unwrap().len(), 2);
    assert_eq!(json["probes"][1]["objectives"].as_array().unwrap().len(), 3);

    let bad = nmsim()
        .args([
            "probe-sigma",
            config.to_str().unwrap(),
            "--sigmas",
            "0.01,-1",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(
        msg.contains("--sigmas has -1; expected positive fractions"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
