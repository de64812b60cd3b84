//! `nmsim compare-runs`: two runs' histories on one figure and a line each saying where it
//! stands; a folder without a usable history is named with what was expected.

use std::path::PathBuf;
use std::process::Command;

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nmsim-compare-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A history of `n` generations whose best falls from 300 to `last`.
fn history(n: usize, last: f64) -> String {
    let mut text = String::from(
        "batch,iteration,evaluations,batch_best,batch_median,best,rms_ang_deg,energy_gross_j_per_kg_m,n_steps\n",
    );
    for i in 0..n {
        let best = 300.0 + (last - 300.0) * i as f64 / (n - 1) as f64;
        text.push_str(&format!(
            "{i},{i},{},{best},{},{best},{},{},3\n",
            18 * (i + 1),
            2.0 * best,
            best / 3.0,
            best / 10.0
        ));
    }
    text
}

#[test]
fn two_runs_on_one_figure_and_a_line_each() {
    let dir = scratch("two");
    let (a, b) = (dir.join("thesis/run"), dir.join("pwl/run"));
    for (d, last) in [(&a, 25.0), (&b, 30.0)] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("history.csv"), history(40, last)).unwrap();
    }
    let png = dir.join("cmp.png");
    let out = Command::new(env!("CARGO_BIN_EXE_nmsim"))
        .arg("compare-runs")
        .args([&a, &b])
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.contains("thesis/run: 720 simulations, best J 25.000 (RMS_ang 8.33 deg, 2.50 J/(kg m) gross, 3 steps)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("pwl/run: 720 simulations, best J 30.000"),
        "{stdout}"
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    assert!(bytes.len() > 10_000);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_folder_without_a_usable_history_is_named() {
    let dir = scratch("bad");
    let run = dir.join("run");
    std::fs::create_dir_all(&run).unwrap();
    let fail = |dir: &PathBuf| {
        let out = Command::new(env!("CARGO_BIN_EXE_nmsim"))
            .arg("compare-runs")
            .arg(dir)
            .arg("--out")
            .arg(dir.join("x.png"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        String::from_utf8(out.stderr).unwrap()
    };
    let e = fail(&run);
    assert!(
        e.contains("history.csv") && e.contains("cannot read"),
        "{e}"
    );
    std::fs::write(
        run.join("history.csv"),
        "batch,evaluations,best\n0,18,300\n",
    )
    .unwrap();
    let e = fail(&run);
    assert!(e.contains("history.csv`: no column `rms_ang_deg`"), "{e}");
    std::fs::write(
        run.join("history.csv"),
        history(3, 20.0).lines().next().unwrap(),
    )
    .unwrap();
    let e = fail(&run);
    assert!(e.contains("no generations yet"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
