//! `nmsim simulate`'s files: a run killed (SIGKILL) at a random moment leaves `.sto` and CSV
//! files of whole rows only, and bad stimulation tables are refused naming the file, the line
//! and what was expected.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn nmsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nmsim"))
        .args(args)
        .output()
        .expect("run nmsim")
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nmsim-files-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The header, the column count and the rows of a row file, every row whole and numeric. With
/// `allow_partial_tail` a last line without its newline is returned apart instead of failing:
/// the one row a SIGKILL can cut, when it arrives during the kernel's copy of a row longer
/// than a page (`nmsim::row_file`).
fn rows_and_partial_tail(
    path: &Path,
    separator: char,
    allow_partial_tail: bool,
) -> (String, usize, Vec<Vec<f64>>, Option<String>) {
    let mut text = std::fs::read_to_string(path).unwrap();
    let mut partial = None;
    if allow_partial_tail && !text.ends_with('\n') {
        let cut = text.rfind('\n').map_or(0, |i| i + 1);
        partial = Some(text.split_off(cut));
    }
    let (header, body) = if separator == '\t' {
        let (h, b) = text
            .split_once("endheader\n")
            .unwrap_or_else(|| panic!("{}: no header", path.display()));
        (h.to_string(), b)
    } else {
        (String::new(), text.as_str())
    };
    assert!(
        body.ends_with('\n'),
        "{} ends in a partial row: {:?}",
        path.display(),
        &body[body.len().saturating_sub(80)..]
    );
    let mut lines = body.lines();
    let n = lines.next().unwrap().split(separator).count();
    let rows: Vec<Vec<f64>> = lines
        .enumerate()
        .map(|(i, line)| {
            let row: Vec<f64> = line
                .split(separator)
                .map(|v| {
                    v.parse()
                        .unwrap_or_else(|_| panic!("{} row {i}: `{v}`", path.display()))
                })
                .collect();
            assert_eq!(
                row.len(),
                n,
                "{} row {i} has {} values",
                path.display(),
                row.len()
            );
            row
        })
        .collect();
    (header, n, rows, partial)
}

/// A number from the clock, for the moment of the kill.
fn random_below(limit: u64) -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    (nanos ^ (nanos >> 17)).wrapping_mul(0x9E37_79B9_7F4A_7C15) % limit
}

#[test]
fn a_run_killed_at_a_random_moment_keeps_every_finished_row() {
    if generated::find("kudo2seg").is_none() {
        return;
    }
    let dir = scratch("killed");
    let out = dir.join("run");
    // Far longer than the test waits: the run is still going when it is killed (a 30 s run
    // with rows every 2 ms took 1.0 s of a release build by 2026-12-25; supported, it
    // simulates about 170 s per second with rows every 20 ms, so 3000 s take about 18 s).
    let mut child = Command::new(env!("CARGO_BIN_EXE_nmsim"))
        .args(["simulate", "--model", "kudo2seg", "--constant-stim", "0.02"])
        .args([
            "--support",
            "--duration",
            "3000",
            "--output-step",
            "0.02",
            "--no-progress",
            "--out-dir",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the first rows, then kill at a random moment within the next 1.5 s.
    let states = out.join("states.sto");
    let start = Instant::now();
    while std::fs::read_to_string(&states)
        .map(|t| t.lines().count() < 9)
        .unwrap_or(true)
    {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no rows after 2 minutes"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let delay = random_below(1500);
    std::thread::sleep(Duration::from_millis(delay));
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run ended before the kill");
    let mut counts = Vec::new();
    for file in ["states.sto", "muscle_forces.sto", "contact_forces.sto"] {
        let path = out.join(file);
        let (header, n, rows, partial) = rows_and_partial_tail(&path, '\t', true);
        let field = |key: &str| -> usize {
            header
                .lines()
                .find_map(|l| l.strip_prefix(key))
                .unwrap()
                .parse()
                .unwrap()
        };
        assert_eq!(field("nColumns="), n, "{file}");
        // nRows counts the whole rows; it lags by one only between a row and its update. A row
        // cut by the kill (possible for rows longer than a page) is never counted, so a
        // reader that honours nRows (OpenSim's Storage) reads whole rows only.
        let n_rows = field("nRows=");
        if let Some(tail) = &partial {
            assert_eq!(
                n_rows,
                rows.len(),
                "{file}: nRows counts the cut row {tail:?}"
            );
        }
        assert!(
            n_rows == rows.len() || n_rows + 1 == rows.len(),
            "{file}: nRows {n_rows}, {} rows",
            rows.len()
        );
        // The rows are the output grid, 20 ms apart.
        for (i, row) in rows.iter().enumerate() {
            assert!((row[0] - 0.02 * i as f64).abs() < 1e-12, "{file} row {i}");
        }
        counts.push(rows.len());
    }
    let (_, n, csv, _) = rows_and_partial_tail(&out.join("simulation.csv"), ',', true);
    assert_eq!(n, 1 + 24 * 2 + 90 * 3 + 10 * 3 + 3);
    counts.push(csv.len());
    // The files are written one after the other for each row: at most one row apart.
    let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
    assert!(hi - lo <= 1, "{counts:?}");
    eprintln!("killed {delay} ms after the first rows: {counts:?} rows");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_stimulation_tables_name_the_file_the_line_and_what_was_expected() {
    if generated::find("kudo2seg").is_none() {
        return;
    }
    let dir = scratch("stim");
    let out = dir.join("out");
    let cases: &[(&str, &str)] = &[
        (
            "muscle,onset_s,offset_s,amplitude\nGMAXI_r,0.1,0.3\n",
            ":2: expected 4 comma-separated fields `muscle,onset_s,offset_s,amplitude`, found 3",
        ),
        (
            "GMAXI_r,0.1,0.3,0.5\n# a comment\nVASL_r,0.1,late,0.5\n",
            ":3: offset_s of `VASL_r`: expected a number, found `late`",
        ),
        (
            "GMAXI_r,0.1,1.5,0.5\n",
            ":1: offset_s of `GMAXI_r` is 1.5 s; expected a time within the cycle, 0 to 1.12 s",
        ),
        (
            "GMAXI_r,0.1,0.3,2\n",
            ":1: amplitude of `GMAXI_r` is 2; expected 0 to 1",
        ),
        (
            "GMAXI_r,0.1,0.3,0.5\n\nGMAXI_r,0.2,0.4,0.5\n",
            ":3: muscle `GMAXI_r` listed twice (first on line 1); expected one line per muscle",
        ),
        (
            "GMAXI_r,0.1,0.3,0.5\nGMAX_r,0.1,0.3,0.5\n",
            ":2: model `kudo2seg` has no muscle `GMAX_r`; expected one of its 90 muscle names, \
             such as the close GMAXI_r",
        ),
        (
            "soleus_r,0.1,0.3,0.5\n",
            ":1: model `kudo2seg` has no muscle `soleus_r`; expected one of its 90 muscle names, \
             such as the close SOLEU_r",
        ),
        (
            "VASL_r,0.1,0.3,0.5\nVASL_l,0.2,0.4,0.5\n",
            ":2: `VASL_l` is listed, but it is also the mirror of the listed `VASL_r`",
        ),
    ];
    for (i, (table, expected)) in cases.iter().enumerate() {
        let stim = dir.join(format!("stim{i}.csv"));
        std::fs::write(&stim, table).unwrap();
        let output = nmsim(&[
            "simulate",
            "--model",
            "kudo2seg",
            "--stim",
            stim.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
            "--no-progress",
        ]);
        assert!(!output.status.success(), "case {i}");
        let message = String::from_utf8(output.stderr).unwrap();
        let want = format!("error: {}{expected}", stim.display());
        assert!(
            message.starts_with(&want),
            "case {i}:\n{message}\nwanted\n{want}"
        );
        assert!(!message.contains("panicked"), "{message}");
        // Nothing was simulated.
        assert!(!out.join("states.sto").exists(), "case {i}");
    }
    let missing = dir.join("missing.csv");
    let output = nmsim(&[
        "simulate",
        "--model",
        "kudo2seg",
        "--stim",
        missing.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    let message = String::from_utf8(output.stderr).unwrap();
    assert!(
        message.starts_with(&format!(
            "error: cannot read stimulation table `{}`",
            missing.display()
        )),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
