//! `nmsim walk` and the walking analysis (`nmsim::walking`): the files and summary of the
//! example stimulation (a walk that falls), `motion.mot` read back by the strict reader, the
//! net muscle torque against Newton–Euler inverse dynamics of the simulated motion, the stick
//! figures, and errors on bad stimulation and configuration files.

use measured_motion::table::read_table;
use nmsim::walking::analysis::trunk_joints::{torque_rows, TRUNK_JOINTS};
use nmsim::walking::analysis::{stick_figure, AnalysisWindow, WindowKind};
use nmsim::walking::{simulate_walk, WalkInputs, WalkSettings};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn data() -> PathBuf {
    nmsim::models::default_data_dir()
}

fn example_stim() -> PathBuf {
    root().join("docs/objective-example-stim.csv")
}

/// Whether the model and the Gait2392 trial are there (else the test is skipped).
fn available() -> bool {
    let ok = generated::find("kudo2seg").is_some()
        && nmsim::walking::record::gait2392_folder(&data()).is_dir();
    if !ok {
        eprintln!("kudo2seg or the Gait2392 trial is missing: skipping");
    }
    ok
}

fn nmsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nmsim"))
        .args(args)
        .output()
        .expect("run nmsim")
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nmsim-walk-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn failure(output: &Output) -> String {
    assert!(!output.status.success(), "expected failure, got {output:?}");
    let message = String::from_utf8(output.stderr.clone()).unwrap();
    assert!(message.starts_with("error: "), "{message}");
    assert!(!message.contains("panicked"), "{message}");
    message
}

/// The example stimulation over the thesis's settings: the model falls at 0.534 s before any
/// toe-off. `nmsim walk` writes every file, its summary says so, and its objective figures
/// equal `nmsim objective`'s on the same stimulation and trial.
#[test]
fn the_example_walk_writes_its_files_and_a_summary_that_says_it_fell() {
    if !available() {
        return;
    }
    let dir = scratch("example");
    let out_dir = dir.join("out");
    let stim = example_stim();
    let out = nmsim(&[
        "walk",
        "--stim",
        stim.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--data",
        data().to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in [
        "motion.mot",
        "states.sto",
        "forces.sto",
        "activations.sto",
        "summary.json",
        "lumbar_angles.png",
        "thoracic_angles.png",
        "lumbar_torque.png",
        "thoracic_torque.png",
        "trunk_muscle_activations.png",
        "trunk_muscle_forces.png",
        "joint_angles.png",
        "stick_figure.png",
        "emg_timing.png",
        "final_posture_error.png",
    ] {
        let bytes = std::fs::read(out_dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        if file.ends_with(".png") {
            assert!(
                bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
                "{file}"
            );
        }
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    for key in [
        "rms_ang_deg",
        "energy_j_per_kg_m",
        "net_energy_j_per_kg_m",
        "n_steps",
        "min_pelvis_height_m",
        "speed_m_s",
        "objective",
        "terms",
        "fall",
        "toe_offs_s",
        "heel_strikes_s",
        "analysis_window",
        "final_posture_error_deg",
    ] {
        assert!(s.get(key).is_some(), "summary has no `{key}`: {s}");
    }
    assert_eq!(s["n_steps"], 0);
    // Which state variables set the step size: most first, shares of all attempts.
    let leaders = s["integration"]["steps_set_by"].as_array().unwrap();
    assert!(!leaders.is_empty() && leaders.len() <= 10, "{leaders:?}");
    let shares: Vec<f64> = leaders
        .iter()
        .map(|l| l["share"].as_f64().unwrap())
        .collect();
    assert!(shares.windows(2).all(|w| w[0] >= w[1]), "{shares:?}");
    assert!(shares.iter().sum::<f64>() <= 1.0 + 1e-12, "{shares:?}");
    assert!(leaders
        .iter()
        .all(|l| l["variable"].as_str().is_some_and(|v| !v.is_empty())));
    let a = &s["analysis"];
    assert!(
        a["trunk_torque_exact_accelerations_max_nm"]
            .as_f64()
            .unwrap()
            < 1e-8,
        "{a}"
    );
    assert_eq!(a["normative"]["condition"], "free");
    assert!(
        a["emg"]
            .as_str()
            .unwrap()
            .starts_with("Rajagopal trial EMG"),
        "{a}"
    );
    assert_eq!(s["fell"], true);
    assert_eq!(s["analysis_window"]["kind"], "partial_no_step");
    assert!(s["analysis_window"]["label"]
        .as_str()
        .unwrap()
        .starts_with("NO STEP completed"));
    // The example falls at 0.534 s on today's kudo2seg (docs/walking-analysis.md).
    let fall_t = s["fall"]["t_s"].as_f64().unwrap();
    assert!(fall_t > 0.3 && fall_t < 1.0, "{fall_t}");
    assert_eq!(s["simulated_until_s"].as_f64().unwrap(), fall_t);
    // A fall: the pelvis went below 0.75 of its start height, 0.944 m at the trial's toe-off.
    let min_pelvis = s["min_pelvis_height_m"].as_f64().unwrap();
    assert!(min_pelvis < 0.75 * 0.95 && min_pelvis > 0.6, "{min_pelvis}");
    // The objective command on the same stimulation and trial gives the same figures.
    let trial = nmsim::walking::record::gait2392_folder(&data());
    let objective = nmsim(&[
        "objective",
        "--stim",
        stim.to_str().unwrap(),
        "--gait2392",
        trial.to_str().unwrap(),
    ]);
    assert!(objective.status.success());
    let o: serde_json::Value = serde_json::from_slice(&objective.stdout).unwrap();
    assert_eq!(s["objective"], o["objective"]);
    assert_eq!(s["rms_ang_deg"], o["terms"]["rms_ang_deg"]);
    assert_eq!(s["energy_j_per_kg_m"], o["energy"]["gross_j_per_kg_m"]);
    assert_eq!(s["net_energy_j_per_kg_m"], o["energy"]["net_j_per_kg_m"]);
    assert_eq!(s["terms"], {
        let t = &o["terms"];
        serde_json::json!({
            "rms_ang_deg": t["rms_ang_deg"],
            "energy_per_metre_j_per_kg_m": t["energy_per_metre_j_per_kg_m"],
            "rss_head_acceleration_m_per_s2": t["rss_head_acceleration_m_per_s2"],
            "head_angular_displacement_deg": t["head_angular_displacement_deg"],
        })
    });
    let speed = s["speed_m_s"].as_f64().unwrap();
    let expected = o["distance_m"].as_f64().unwrap() / o["window_end_s"].as_f64().unwrap();
    assert!((speed - expected).abs() < 1e-12, "{speed} {expected}");

    // motion.mot through the strict reader: the model's coordinates, degrees, equal to the
    // coordinates of states.sto.
    let motion = read_table(&out_dir.join("motion.mot")).unwrap();
    let states = read_table(&out_dir.join("states.sto")).unwrap();
    let sys = generated::find("kudo2seg").unwrap();
    let names: Vec<&str> = motion.labels.iter().map(String::as_str).collect();
    assert_eq!(names, sys.coordinate_names());
    assert!(motion.in_degrees && !states.in_degrees);
    assert_eq!(motion.time, states.time);
    assert_eq!(motion.n_rows(), (fall_t / 0.002).round() as usize + 1);
    for name in ["pelvis_ty", "hip_flexion_r", "thoracic_rotation"] {
        let (m, st) = (
            motion.column_index(name).unwrap(),
            states.column_index(name).unwrap(),
        );
        let scale = if name == "pelvis_ty" {
            1.0
        } else {
            180.0 / std::f64::consts::PI
        };
        for i in 0..motion.n_rows() {
            let (a, b) = (motion.rows[i][m], states.rows[i][st] * scale);
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{name} row {i}: {a} {b}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bundled thesis run's configuration with `duration_s` replaced, written into `dir`.
fn run_config(dir: &Path, duration: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("optimizations/kudo2seg-thesis/config.toml"))
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("duration_s") {
                format!("duration_s = {duration}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        .replace(
            "guess = \"emg\"",
            &format!("guess = \"emg\"\ndata_dir = \"{}\"", data().display()),
        )
        .replace(
            "source = \"gait2392\"",
            &format!(
                "source = \"gait2392\"\ngait2392 = \"{}\"",
                nmsim::walking::record::gait2392_folder(&data()).display()
            ),
        );
    assert!(text.contains(&format!("duration_s = {duration}")));
    let path = dir.join("config.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn short_walk(duration: f64) -> nmsim::walking::WalkRecord {
    simulate_walk(&WalkInputs {
        stimulation: example_stim(),
        config: WalkSettings {
            duration,
            ..WalkSettings::thesis(&nmsim::walking::record::gait2392_folder(&data()))
        },
        config_source: "test".into(),
        data: data(),
        models_dir: None,
    })
    .unwrap()
}

/// On the simulated motion, the Newton–Euler inverse dynamics (runtime::rbd on the model
/// file's tree, the contact forces as external loads) minus the passive moments equals the
/// net muscle torque Σ r·F (the generated moment arms times the tendon forces) at the six trunk
/// coordinates: to rounding with the simulation's own accelerations, and to the five-point
/// differences' error with accelerations differentiated from the 2 ms samples.
#[test]
fn net_muscle_torque_equals_inverse_dynamics_of_the_simulated_motion() {
    if !available() {
        return;
    }
    let rec = short_walk(0.2);
    assert_eq!(rec.len(), 101);
    let rows = torque_rows(&rec, 0..rec.len()).unwrap();
    let coords: Vec<usize> = TRUNK_JOINTS
        .iter()
        .flat_map(|j| j.coordinates.iter().map(|c| rec.coordinate(c).unwrap()))
        .collect();
    let (mut worst_exact, mut worst_fd, mut largest) = (0.0f64, 0.0f64, 0.0f64);
    for (j, i) in rows.rows.clone().enumerate() {
        for &k in &coords {
            let muscle = rows.muscle[j][k];
            largest = largest.max(muscle.abs());
            let exact = rows.inverse_exact[j][k] - rows.passive[j][k] - muscle;
            worst_exact = worst_exact.max(exact.abs());
            if i >= 2 && i + 2 < rec.len() {
                let fd = rows.inverse[j][k] - rows.passive[j][k] - muscle;
                worst_fd = worst_fd.max(fd.abs());
            }
        }
    }
    eprintln!("largest trunk muscle torque {largest} N·m; exact {worst_exact:e}, differentiated {worst_fd:e}");
    assert!(largest > 1.0, "{largest}");
    assert!(worst_exact < 1e-8 * largest, "{worst_exact:e}");
    assert!(worst_fd < 0.05 * largest, "{worst_fd:e} of {largest}");
    // The same through the analysis (moment vectors in the lower segments' frames).
    let window = AnalysisWindow::of(&rec);
    assert_eq!(window.kind, WindowKind::Partial);
    let analysis = nmsim::walking::analysis::trunk_joints::analyse(&rec, &window).unwrap();
    assert!(analysis.worst_difference_exact < 1e-8 * largest);
    // Angles of the abdomen in the pelvis are the lumbar coordinates (a Z-X-Y joint).
    let lumbar = &analysis.joints[0];
    let k = rec.coordinate("lumbar_extension").unwrap();
    assert!((lumbar.angles_deg[0][0] - rec.q(0)[k].to_degrees()).abs() < 1e-9);
}

/// Stick figures: rigid segments keep their lengths from snapshot to snapshot, and the
/// figure is a PNG.
#[test]
fn stick_figures_have_rigid_bones_and_make_a_png() {
    if !available() {
        return;
    }
    let rec = short_walk(0.2);
    let rows = stick_figure::snapshot_rows(&rec);
    assert_eq!(rows.len(), 3);
    let length = |b: &stick_figure::Bone| {
        (0..3)
            .map(|k| (b.to[k] - b.from[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let first = stick_figure::bones(&rec, rows[0]);
    assert!(
        first.iter().filter(|b| b.rigid).count() >= 17,
        "{}",
        first.len()
    );
    for &i in &rows[1..] {
        for (a, b) in first
            .iter()
            .zip(stick_figure::bones(&rec, i))
            .filter(|(a, _)| a.rigid)
        {
            assert!((length(a) - length(&b)).abs() < 1e-12, "{a:?} {b:?}");
        }
    }
    let dir = scratch("stick");
    stick_figure::draw(&rec, "test", &dir).unwrap();
    let bytes = std::fs::read(dir.join("stick_figure.png")).unwrap();
    assert!(bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_stimulation_and_configuration_files_are_named_with_their_place() {
    if !available() {
        return;
    }
    let dir = scratch("bad");
    let stim = dir.join("stim.csv");
    std::fs::write(
        &stim,
        "muscle,onset_s,offset_s,amplitude\nSOLEU_r,0.0,0.3,0.2\nGMAXI_r,0.1,soon,0.1\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let run = |stim: &Path, config: Option<&Path>| {
        let mut args = vec![
            "walk".to_string(),
            "--stim".into(),
            stim.display().to_string(),
            "--out".into(),
            out_dir.display().to_string(),
        ];
        if let Some(c) = config {
            args.extend(["--config".into(), c.display().to_string()]);
        }
        nmsim(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let message = failure(&run(&stim, None));
    assert!(
        message.contains(&format!("{}:3:", stim.display())),
        "{message}"
    );
    let config = run_config(&dir, "-1.0");
    let line = std::fs::read_to_string(&config)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("duration_s"))
        .unwrap()
        + 1;
    let message = failure(&run(&example_stim(), Some(&config)));
    assert!(
        message.contains(&format!("{}:{line}:14: ", config.display()))
            && message.contains("simulation.duration_s"),
        "{message}"
    );
    let text = std::fs::read_to_string(&config)
        .unwrap()
        .replace("duration_s = -1.0", "duration_s = 0.1")
        .replace("model = \"kudo2seg\"", "model = \"kudo9seg\"");
    let model_line = text.lines().position(|l| l.starts_with("model =")).unwrap() + 1;
    std::fs::write(&config, text).unwrap();
    let message = failure(&run(&example_stim(), Some(&config)));
    assert!(
        message.contains(&format!(
            "config.toml:{model_line}:9: `model` is \"kudo9seg\"; expected a generated model"
        )),
        "{message}"
    );
    let message = failure(&run(&dir.join("missing.csv"), None));
    assert!(message.contains("missing.csv"), "{message}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The EMG comparison reads the measured envelope at the window's stride phases (placed by
/// the Gait2392 trial's events) and scales each simulated activation by its peak.
#[test]
fn emg_timing_reads_the_envelopes_at_the_window_phases() {
    if !available() {
        return;
    }
    use nmsim::walking::analysis::emg::{compare, draw, MeasuredEmg};
    let rec = short_walk(0.2);
    let window = AnalysisWindow::of(&rec);
    // A triangular envelope over the stride: 0 at foot strike, 1 at 50 %.
    let envelope: Vec<f64> = (0..101)
        .map(|k| 1.0 - (k as f64 - 50.0).abs() / 50.0)
        .collect();
    let emg = MeasuredEmg {
        source: "synthetic".into(),
        channels: vec!["SOL".into(), "GAS".into()],
        muscles: vec![
            vec!["SOLEU_r".into()],
            vec!["GASM_r".into(), "GASL_r".into()],
        ],
        envelopes: vec![envelope.clone(), envelope],
    };
    let curves = compare(&rec, &window, &emg).unwrap();
    assert_eq!(curves.len(), 2);
    assert_eq!(curves[1].simulated.len(), 2);
    let phases = rec.reference.events.phases(&window);
    for (k, &p) in phases.iter().enumerate() {
        let p = p.rem_euclid(1.0);
        let expected = 1.0 - (p * 100.0 - 50.0).abs() / 50.0;
        assert!((curves[0].emg[k] - expected).abs() < 1e-12, "{k}: {p}");
    }
    for c in &curves {
        for (_, a) in &c.simulated {
            assert!(a.iter().all(|v| (0.0..=1.0 + 1e-12).contains(v)));
        }
    }
    let dir = scratch("emg");
    draw(&curves, &emg, &window, &dir).unwrap();
    assert!(std::fs::metadata(dir.join("emg_timing.png")).unwrap().len() > 10_000);
    // A channel standing for a muscle the model lacks is an error naming it.
    let mut bad = emg.clone();
    bad.muscles[0] = vec!["SOLEUS".into()];
    let e = compare(&rec, &window, &bad).unwrap_err().to_string();
    assert!(
        e.contains("`SOLEUS`, which model `kudo2seg` does not have"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `nmsim walk` with an EMG source draws the timing figure; without one it says so.
#[test]
fn walk_with_an_emg_source_draws_the_timing_figure() {
    if !available() {
        return;
    }
    use nmsim::commands::walk::{run_with, WalkArgs, WalkSource};
    use nmsim::walking::analysis::emg::{EmgSource, MeasuredEmg};
    struct Flat;
    impl EmgSource for Flat {
        fn envelopes(&self, _: &Path) -> anyhow::Result<MeasuredEmg> {
            Ok(MeasuredEmg {
                source: "flat".into(),
                channels: vec!["TA".into()],
                muscles: vec![vec!["TIBAN_r".into()]],
                envelopes: vec![vec![0.5; 101]],
            })
        }
    }
    let dir = scratch("emg-source");
    let args = WalkArgs {
        out: dir.join("out"),
        source: WalkSource {
            stim: Some(example_stim()),
            config: Some(run_config(&dir, "0.1")),
            data: Some(data()),
            models_dir: None,
        },
        write_trial_bundle: None,
    };
    let mut text = Vec::new();
    run_with(&args, &mut text, Some(&Flat)).unwrap();
    assert!(dir.join("out/emg_timing.png").is_file());
    std::fs::remove_file(dir.join("out/emg_timing.png")).unwrap();
    let mut text = Vec::new();
    run_with(&args, &mut text, None).unwrap();
    let text = String::from_utf8(text).unwrap();
    assert!(text.contains("EMG timing figure not drawn"), "{text}");
    assert!(!dir.join("out/emg_timing.png").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `nmsim walk` of a candidate's stimulation file, with the run's configuration, is the
/// simulation `nmsim optimize` scored the candidate with: the same objective and terms, bit
/// for bit (0.3 s of the bundled thesis run, a candidate in the middle of the bounds).
#[test]
fn a_walk_reproduces_the_optimisers_evaluation_of_a_candidate() {
    if !available() {
        return;
    }
    use nmsim::walking::config::read_config;
    use nmsim::walking::problem::WalkingProblem;
    let dir = scratch("reproduce");
    let config_path = run_config(&dir, "0.3");
    let config = read_config(&config_path).unwrap();
    let problem = WalkingProblem::new(&config).unwrap();
    let (lower, upper) = problem.param.bounds();
    let x: Vec<f64> = lower
        .iter()
        .zip(upper)
        .enumerate()
        .map(|(i, (a, b))| a + (b - a) * (0.2 + 0.6 * ((i * 7) % 11) as f64 / 10.0))
        .collect();
    let scored = problem.score(&x).unwrap();
    let stim = dir.join("candidate.csv");
    std::fs::write(&stim, problem.param.file_text(&x, &[])).unwrap();
    let rec = simulate_walk(&WalkInputs {
        stimulation: stim,
        config: WalkSettings::from_run_config(&config),
        config_source: "test".into(),
        data: data(),
        models_dir: None,
    })
    .unwrap();
    assert_eq!(rec.terms, scored.terms);
    let min_pelvis = rec
        .trajectory
        .pelvis_height
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert_eq!(min_pelvis, scored.min_pelvis_height);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The analysis over a second-step window (here placed by hand inside 0.2 s of the example,
/// which takes no step): curves start and end at the window's times, and the references are
/// read from left toe-off to right toe-off of their cycles.
#[test]
fn a_second_step_window_is_resampled_between_its_toe_offs() {
    if !available() {
        return;
    }
    use nmsim::walking::analysis::{joint_angles, trunk_joints, trunk_muscles};
    use runtime::walking::Foot;
    let mut rec = short_walk(0.2);
    rec.terms.toe_offs = vec![(Foot::Left, 0.051), (Foot::Right, 0.149)];
    let window = AnalysisWindow::of(&rec);
    assert_eq!(window.kind, WindowKind::SecondStep);
    assert_eq!((window.start, window.end), (0.051, 0.149));
    let trunk = trunk_joints::analyse(&rec, &window).unwrap();
    let k = rec.coordinate("thoracic_bending").unwrap();
    // Rows every 2 ms: 0.051 s is halfway between rows 25 and 26.
    let at = |t: f64| {
        let i = (t / 0.002).floor() as usize;
        let w = (t - rec.times[i]) / (rec.times[i + 1] - rec.times[i]);
        ((1.0 - w) * rec.q(i)[k] + w * rec.q(i + 1)[k]).to_degrees()
    };
    let bending = &trunk.joints[1].angles_deg[1];
    assert!(
        (bending[0] - at(0.051)).abs() < 1e-9,
        "{} {}",
        bending[0],
        at(0.051)
    );
    assert!((bending[100] - at(0.149)).abs() < 1e-9);
    assert!(trunk.worst_difference_exact < 1e-8);
    let angles = joint_angles::compare(&rec, &window, None).unwrap();
    let phases = rec.reference.events.phases(&window);
    assert_eq!(phases[0], rec.reference.events.left_toe_off);
    assert_eq!(phases[100], rec.reference.events.right_toe_off);
    let knee = angles
        .iter()
        .find(|c| c.angle.title.starts_with("knee"))
        .unwrap();
    let kk = rec.coordinate("knee_angle_r").unwrap();
    let expected = rec.reference.cycle.joint_angles_at(phases[50])[kk].to_degrees();
    assert!((knee.trial[50] - expected).abs() < 1e-12);
    let muscles = trunk_muscles::curves(&rec, &window);
    assert_eq!(muscles.muscles.len(), 20);
    assert!(muscles
        .force
        .iter()
        .all(|(r, l)| r.len() == 101 && l.is_some()));
    let dir = scratch("second-step");
    trunk_joints::draw(&trunk, None, &window, &dir).unwrap();
    assert!(dir.join("lumbar_torque.png").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Without the Gait2392 trial (a folder that is not there), a walk starts from the committed
/// trial bundle; where the trial is there too, the two walks are the same bit for bit, and the
/// committed bundle is what the trial gives today (regenerate it with
/// `nmsim walk --write-trial-bundle optimizations/trial-gait2392-kudo2seg.json`).
#[test]
fn a_walk_without_the_trial_starts_from_the_committed_trial_bundle() {
    use nmsim::walking::trial_bundle::{bundled_path, TrialBundle};
    if generated::find("kudo2seg").is_none() {
        return;
    }
    let config = nmsim::walking::config::read_config(
        &root().join("optimizations/kudo2seg-thesis/config.toml"),
    )
    .unwrap();
    let settings = WalkSettings::from_run_config(&config);
    let walk = |gait2392: PathBuf| {
        simulate_walk(&WalkInputs {
            stimulation: example_stim(),
            config: WalkSettings {
                duration: 0.2,
                gait2392: Some(gait2392),
                ..settings.clone()
            },
            config_source: "test".into(),
            data: PathBuf::from("/nonexistent"),
            models_dir: None,
        })
        .unwrap()
    };
    let from_bundle = walk(PathBuf::from("/nonexistent/Gait2392_Simbody"));
    assert!(
        from_bundle.sources.initial_state.contains("trial bundle"),
        "{}",
        from_bundle.sources.initial_state
    );
    assert_eq!(from_bundle.len(), 101);
    if !available() {
        return;
    }
    let folder = nmsim::walking::record::gait2392_folder(&data());
    let from_trial = walk(folder.clone());
    assert_eq!(from_trial.terms, from_bundle.terms);
    assert_eq!(from_trial.states, from_bundle.states);
    assert_eq!(from_trial.reference, from_bundle.reference);
    assert_eq!(from_trial.trial_start, from_bundle.trial_start);
    let derived = nmsim::walking::record::derive_trial_bundle(&settings, &folder, None).unwrap();
    let committed = TrialBundle::read(&bundled_path("kudo2seg")).unwrap();
    assert!(
        derived == committed,
        "optimizations/trial-gait2392-kudo2seg.json is stale: regenerate it with `nmsim walk --write-trial-bundle optimizations/trial-gait2392-kudo2seg.json`"
    );
    // A broken bundle is named with the key.
    let dir = scratch("bundle");
    let bad = dir.join("bundle.json");
    std::fs::write(&bad, committed.to_json().replace("\"steps\"", "\"stepz\"")).unwrap();
    let e = format!("{:#}", TrialBundle::read(&bad).unwrap_err());
    assert!(
        e.contains("bundle.json") && e.contains("no key `steps`"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The energy by muscle adds up to the objective's energy per metre: the muscles' parts to
/// the net figure, with the basal rate to the gross, each part from the same trapezoid over
/// the objective's window; and the figure is a PNG.
#[test]
fn energy_by_muscle_adds_up_to_the_objectives_energy_per_metre() {
    if !available() {
        return;
    }
    let rec = short_walk(0.3);
    // The record says what the integration cost (it ran to the end: steps known).
    let (accepted, _) = rec.integration.steps.expect("ran to the end");
    assert!(accepted > 0 && rec.integration.evaluations as usize > 3 * accepted);
    let b = nmsim::walking::analysis::muscle_energy::breakdown(&rec).expect("forward progress");
    assert_eq!(b.muscles.len(), rec.sys.muscle_names().len());
    let (net, gross) = (
        rec.terms.energy_net_per_metre.unwrap(),
        rec.terms.energy_gross_per_metre.unwrap(),
    );
    assert!((b.net() - net).abs() < 1e-9 * net, "{} {net}", b.net());
    assert!(
        (b.gross() - gross).abs() < 1e-9 * gross,
        "{} {gross}",
        b.gross()
    );
    // By term: the objective's own totals (J) per metre, term by term.
    let e = &rec.terms.energy;
    let per_metre = |j: f64| j / (rec.trajectory.body_mass * rec.terms.distance);
    let c = &b.components;
    let close = |a: f64, b: f64, what: &str| {
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
            "{what}: {a} vs {b}"
        );
    };
    close(
        c.activation_maintenance,
        per_metre(e.activation_maintenance),
        "activation",
    );
    close(
        c.shortening_heat + c.lengthening_heat,
        per_metre(e.shortening_lengthening),
        "shortening and lengthening heat",
    );
    close(c.heat_floor, per_metre(e.heat_floor), "heat floor");
    close(c.positive_work + c.negative_work, per_metre(e.work), "work");
    close(c.total(), b.net(), "components against muscles");
    assert!(c.activation_maintenance > 0.0 && c.shortening_heat >= 0.0);
    assert!(c.lengthening_heat >= 0.0 && c.positive_work >= 0.0 && c.negative_work <= 0.0);
    // Umberger 2010 on the same motion: lengthening heat 0.3/4 of 2003's, no negative work,
    // the other heat and the positive work unchanged.
    let d = &b.components_umberger2010;
    close(
        d.lengthening_heat,
        0.075 * c.lengthening_heat,
        "2010 lengthening heat",
    );
    assert_eq!(d.negative_work, 0.0);
    close(
        d.activation_maintenance,
        c.activation_maintenance,
        "2010 activation",
    );
    close(d.shortening_heat, c.shortening_heat, "2010 shortening heat");
    close(d.positive_work, c.positive_work, "2010 positive work");
    let ranked = b.ranked();
    assert!(ranked
        .windows(2)
        .all(|w| w[0].j_per_kg_m >= w[1].j_per_kg_m));
    assert!(ranked[0].j_per_kg_m > 0.0);
    assert!(b
        .muscles
        .iter()
        .all(|m| (0.0..=1.0).contains(&m.mean_activation)));
    let json = b.to_json();
    assert_eq!(json["muscles"][0]["muscle"], ranked[0].name.as_str());
    let dir = scratch("energy_by_muscle");
    nmsim::walking::analysis::muscle_energy::draw(&b, 30, &dir).unwrap();
    let png = std::fs::read(dir.join("energy_by_muscle.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Static optimisation along the first 0.4 s of the bundled walk (from the committed trial
/// bundle, so it runs without the shared data): on the walk's own model every sample's joint
/// moments are met, with far less activation than the walk's own and a lower energy; the
/// re-pathed hip variant puts exactly its eight changed muscles on rigid tendons; a model with
/// other muscles is refused by name.
#[test]
fn static_optimum_meets_the_walks_joint_moments_with_less_activation() {
    use nmsim::walking::analysis::static_optimum::analyse;
    let Some(hip) = generated::find("kudo2seg_hip") else {
        return;
    };
    let (stim, config) = nmsim::walking::bundled::BUNDLED_WALK.paths().unwrap();
    let settings = WalkSettings::read(&config).unwrap();
    let rec = simulate_walk(&WalkInputs {
        stimulation: stim,
        config: WalkSettings {
            duration: 0.4,
            gait2392: Some(PathBuf::from("/nonexistent/Gait2392_Simbody")),
            ..settings
        },
        config_source: "test".into(),
        data: PathBuf::from("/nonexistent"),
        models_dir: None,
    })
    .unwrap();
    let own = analyse(&rec, rec.sys).unwrap();
    assert_eq!(own.times.len(), own.activations.len());
    assert!(own.times.len() > 150, "{} samples", own.times.len());
    assert_eq!(
        own.samples_missed, 0,
        "largest miss {} N·m",
        own.largest_miss_nm
    );
    assert!(own.largest_miss_nm < 1e-6, "{}", own.largest_miss_nm);
    assert!(own.rigid_tendon.is_empty(), "{:?}", own.rigid_tendon);
    // The force model (force proportional to activation at the walk's fibre states) with the
    // walk's own activations reproduces the walk's joint moments closely.
    assert!(
        own.walk_moment_error_rms_nm < 0.15 * own.joint_moment_rms_nm,
        "{} N·m RMS against moments of {} N·m RMS",
        own.walk_moment_error_rms_nm,
        own.joint_moment_rms_nm
    );
    assert!(own
        .activations
        .iter()
        .flatten()
        .all(|a| (0.01..=1.0).contains(a)));
    assert!(
        own.optimum.mean_sum_a2 < 0.5 * own.walk.mean_sum_a2,
        "{:?} against {:?}",
        own.optimum,
        own.walk
    );
    assert!(
        own.optimum.gross < own.walk.gross,
        "{:?} {:?}",
        own.optimum,
        own.walk
    );
    // The walk's activations priced here are the objective's muscle energy but for the
    // stimulation (here equal to the activation): within a tenth.
    let objective = rec.terms.energy_net_per_metre.unwrap();
    assert!(
        (own.walk.muscles - objective).abs() < 0.1 * objective,
        "{} against the objective's {objective}",
        own.walk.muscles
    );
    let variant = analyse(&rec, hip).unwrap();
    let mut rigid = variant.rigid_tendon.clone();
    rigid.sort();
    assert_eq!(
        rigid,
        ["ADDMA_l", "ADDMA_r", "GMAXI_l", "GMAXI_r", "GMEDI_l", "GMEDI_r", "GMINI_l", "GMINI_r"]
    );
    let json = own.to_json();
    assert_eq!(json["samples_missed"], 0);
    assert!(json["static_optimum"]["gross_j_per_kg_m"].as_f64().unwrap() > 0.0);
    if let Some(other) = generated::find("kudo1seg") {
        let e = format!("{:#}", analyse(&rec, other).unwrap_err());
        assert!(e.contains("kudo1seg") && e.contains("kudo2seg"), "{e}");
    }
}

/// `nmsim static-opt` refuses an unknown model by name before simulating.
#[test]
fn static_opt_refuses_an_unknown_model() {
    let dir = scratch("static-opt");
    let out = dir.join("out");
    let message = failure(&nmsim(&[
        "static-opt",
        "--model",
        "kudo9seg",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(message.contains("kudo9seg"), "{message}");
    assert!(!out.exists(), "nothing written");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bundled walk is its run's best: simulated from the committed trial bundle (no shared
/// data needed) with the run's own settings, the bundled stimulation scores the objective
/// value that `nmsim optimize` recorded in the run's `best.json`, bit for bit. A change to the
/// model, the solver, the driver or the objective that moves the walk fails here: the bundled
/// result must then come from a new run of the changed code.
#[test]
fn the_bundled_walk_scores_its_runs_recorded_best_bit_for_bit() {
    use nmsim::walking::bundled::BUNDLED_WALK;
    use nmsim::walking::config::read_config;
    if generated::find("kudo2seg").is_none() {
        return;
    }
    let (stim, config_path) = BUNDLED_WALK.paths().unwrap();
    let config = read_config(&config_path).unwrap();
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(config.out_dir.join("best.json")).unwrap())
            .unwrap();
    let recorded = best["value"].as_f64().unwrap();
    let rec = simulate_walk(&WalkInputs {
        stimulation: stim,
        config: WalkSettings {
            gait2392: Some(PathBuf::from("/nonexistent/Gait2392_Simbody")),
            ..WalkSettings::from_run_config(&config)
        },
        config_source: "test".into(),
        data: PathBuf::from("/nonexistent"),
        models_dir: None,
    })
    .unwrap();
    assert_eq!(
        rec.terms.objective, recorded,
        "the bundled walk `{}` no longer scores its run's best: rerun or replace the bundled run",
        BUNDLED_WALK.config
    );
    assert!(rec.terms.steps_completed >= 3, "{:?}", rec.terms.toe_offs);
}

/// The objective's energy is converged in its sampling: it integrates the energy rate over the
/// integrator's accepted steps (and both sides of every pulse edge), not only over the output
/// rows, so the bundled walk costs the same per metre with 2 ms rows as with 0.5 ms rows. (When
/// the energy was the trapezoid over the rows alone, the search had found fast
/// semitendinosus transients between them: 13.19 against 14.02 J/(kg·m).)
#[test]
fn the_bundled_walks_energy_does_not_depend_on_the_output_rows() {
    use nmsim::walking::bundled::BUNDLED_WALK;
    if generated::find("kudo2seg").is_none() {
        return;
    }
    let (stim, config) = BUNDLED_WALK.paths().unwrap();
    let settings = WalkSettings::read(&config).unwrap();
    let energy = |output_step: f64| {
        let rec = simulate_walk(&WalkInputs {
            stimulation: stim.clone(),
            config: WalkSettings {
                output_step,
                gait2392: Some(PathBuf::from("/nonexistent/Gait2392_Simbody")),
                ..settings.clone()
            },
            config_source: "test".into(),
            data: PathBuf::from("/nonexistent"),
            models_dir: None,
        })
        .unwrap();
        assert!(rec.terms.steps_completed >= 3, "{:?}", rec.terms.toe_offs);
        rec.terms.energy_gross_per_metre.unwrap()
    };
    let (rows_2ms, rows_05ms) = (energy(0.002), energy(0.0005));
    assert!(
        (rows_2ms - rows_05ms).abs() < 2e-3 * rows_05ms,
        "{rows_2ms} J/(kg·m) with 2 ms rows against {rows_05ms} with 0.5 ms rows"
    );
}
