//! OpenSim 4.6 part of `cargo xtask crosscheck`, and the OpenSim forward-simulation timing
//! the benchmarks use.
//!
//! For every checked model that has muscles, `nmsim export --format osim` writes
//! `target/crosscheck/<model>.osim`, and `xtask/crosscheck/osim_crosscheck.py` (run in a
//! virtual environment with the `opensim` package from the Python package index) loads it with
//! OpenSim and compares, at random states, every muscle's length, lengthening speed and moment
//! arm about every coordinate, and the mass matrix, with `nmsim eval`, and each passive joint
//! moment with the model file's formula. It prints the worst
//! absolute differences; one above the tolerance fails the command.
//!
//! [`crosscheck_inverse_dynamics`] runs `xtask/crosscheck/osim_inverse.py`: OpenSim's
//! InverseDynamicsTool on the exported kudo2seg with the Gait2392 trial mapped to it, against
//! `nmsim inverse` on the same files.
//!
//! [`killed_run`] kills an `nmsim simulate` run of a muscle model (SIGKILL) at a random
//! moment and has `xtask/crosscheck/osim_killed_run.py` read its `.sto` files with OpenSim:
//! `TimeSeriesTable` and `Storage` must read every whole row, and the states file's labels
//! must map (OpenSim's `updateStateLabels40`) onto every state variable of the exported model.
//!
//! [`walk_motion`] has OpenSim read `nmsim walk`'s `motion.mot` on the exported kudo2seg
//! (`xtask/crosscheck/osim_walk_motion.py`): labels, degrees, the states' values.
//!
//! [`opensim_forward_seconds`] runs `xtask/bench/osim_forward.py`: OpenSim's forward
//! simulation of an exported model with a constant excitation, returning the integration's
//! wall time.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `opensim` wheel: OpenSim 4.6, the version issue 4 names.
pub const OPENSIM_PACKAGE: &str = "opensim==4.6";

/// Run `command`, failing with its output if it fails; returns standard output.
fn run_checked(command: &mut Command, what: &str) -> Result<String, String> {
    let output = command
        .output()
        .map_err(|e| format!("{what}: cannot start {:?}: {e}", command.get_program()))?;
    if !output.status.success() {
        return Err(format!(
            "{what} failed ({}):\n{}{}",
            output.status,
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    Ok(String::from_utf8_lossy(&output.stdout).into_owned())
}

/// Install [`OPENSIM_PACKAGE`] (and numpy) into the virtual environment whose interpreter is
/// `python`, unless a stamp file beside it says it is there already.
pub fn ensure_opensim(python: &Path) -> Result<(), String> {
    let venv = python
        .parent()
        .and_then(Path::parent)
        .ok_or_else(|| format!("{} is not inside a virtual environment", python.display()))?;
    let stamp = venv.join("nmsim-opensim-installed");
    if stamp.exists() {
        return Ok(());
    }
    eprintln!("installing {OPENSIM_PACKAGE} into {}", venv.display());
    run_checked(
        Command::new(python).args(["-m", "pip", "install", "--quiet", OPENSIM_PACKAGE, "numpy"]),
        "pip install opensim",
    )?;
    run_checked(
        Command::new(python).args(["-c", "import opensim; print(opensim.GetVersion())"]),
        "import opensim",
    )?;
    std::fs::write(&stamp, OPENSIM_PACKAGE)
        .map_err(|e| format!("cannot write {}: {e}", stamp.display()))
}

/// Export `model` as an OpenSim model to `out` with the `nmsim` binary.
pub fn export_osim(nmsim: &Path, model: &str, out: &Path) -> Result<(), String> {
    run_checked(
        Command::new(nmsim)
            .args(["export", "--model", model, "--format", "osim", "--out"])
            .arg(out),
        &format!("nmsim export {model} osim"),
    )
    .map(|_| ())
}

/// Settings of the OpenSim cross-check.
#[derive(Clone, Debug)]
pub struct OsimCheck {
    /// Random states per model.
    pub samples: usize,
    /// Seed of the random states.
    pub seed: u64,
    /// Largest accepted absolute length, speed and moment-arm difference (m, m/s).
    pub tolerance: f64,
    /// Largest accepted relative mass-matrix difference.
    pub mass_tolerance: f64,
}

impl Default for OsimCheck {
    fn default() -> Self {
        OsimCheck {
            samples: 20,
            seed: 1,
            tolerance: 1e-6,
            mass_tolerance: 1e-8,
        }
    }
}

/// Cross-check the muscle models among `models` with OpenSim: export each to
/// `<work>/<model>.osim` and compare with `nmsim eval` (see the module docs). Returns the
/// models that disagreed; the script prints the worst differences.
pub fn crosscheck(
    root: &Path,
    python: &Path,
    nmsim: &Path,
    work: &Path,
    models: &[String],
    check: &OsimCheck,
) -> Result<Vec<String>, String> {
    let mut with_muscles = Vec::new();
    for model in models {
        let file = root.join("models").join(format!("{model}.toml"));
        let loaded = modelc::model::load(&file).map_err(|d| format!("{d}"))?;
        if !loaded.muscles.is_empty() {
            with_muscles.push(model.clone());
        }
    }
    if with_muscles.is_empty() {
        println!("OpenSim: none of the checked models has muscles");
        return Ok(Vec::new());
    }
    ensure_opensim(python)?;
    let script = root
        .join("xtask")
        .join("crosscheck")
        .join("osim_crosscheck.py");
    println!(
        "OpenSim: worst absolute differences over {} random states (tolerance {:e} m)",
        check.samples, check.tolerance
    );
    let mut failed = Vec::new();
    for model in &with_muscles {
        let osim = work.join(format!("{model}.osim"));
        export_osim(nmsim, model, &osim)?;
        let status = Command::new(python)
            .arg(&script)
            .arg("--nmsim")
            .arg(nmsim)
            .args(["--model", model])
            .arg("--osim")
            .arg(&osim)
            .args(["--samples", &check.samples.to_string()])
            .args(["--seed", &check.seed.to_string()])
            .args(["--tolerance", &format!("{:e}", check.tolerance)])
            .args(["--mass-tolerance", &format!("{:e}", check.mass_tolerance)])
            .arg("--model-file")
            .arg(root.join("models").join(format!("{model}.toml")))
            .arg("--workdir")
            .arg(work)
            .arg("--summary")
            .arg(work.join(format!("{model}-osim.json")))
            .status()
            .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
        if !status.success() {
            failed.push(model.clone());
        }
    }
    let model = &with_muscles[0];
    let osim = work.join(format!("{model}.osim"));
    if let Err(e) = killed_run(root, python, nmsim, work, model, &osim) {
        eprintln!("OpenSim on a killed run of `{model}`: {e}");
        failed.push(format!("{model} (killed run)"));
    }
    if with_muscles.iter().any(|m| m == "kudo2seg") {
        let osim = work.join("kudo2seg.osim");
        if let Err(e) = walk_motion(root, python, nmsim, work, &osim) {
            eprintln!("OpenSim on `nmsim walk`'s motion.mot: {e}");
            failed.push("kudo2seg (nmsim walk motion.mot)".to_string());
        }
    }
    Ok(failed)
}

/// Run `nmsim walk` on the example stimulation (`docs/objective-example-stim.csv`, kudo2seg
/// from the Gait2392 trial's right toe-off) and check with
/// `xtask/crosscheck/osim_walk_motion.py` that OpenSim reads its `motion.mot` on the exported
/// `osim`: the labels are the model's coordinates, the values, in degrees, its states, and
/// OpenSim's centre of mass at the motion's rows `nmsim eval`'s.
pub fn walk_motion(
    root: &Path,
    python: &Path,
    nmsim: &Path,
    work: &Path,
    osim: &Path,
) -> Result<(), String> {
    let out = work.join("kudo2seg-walk");
    run_checked(
        Command::new(nmsim)
            .arg("walk")
            .arg("--stim")
            .arg(root.join("docs").join("objective-example-stim.csv"))
            .arg("--out")
            .arg(&out),
        "nmsim walk",
    )?;
    let script = root
        .join("xtask")
        .join("crosscheck")
        .join("osim_walk_motion.py");
    println!("OpenSim on `nmsim walk`'s motion.mot and the exported kudo2seg:");
    let status = Command::new(python)
        .arg(&script)
        .arg("--dir")
        .arg(&out)
        .arg("--osim")
        .arg(osim)
        .arg("--nmsim")
        .arg(nmsim)
        .arg("--summary")
        .arg(work.join("kudo2seg-walk.json"))
        .status()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{} failed", script.display()))
    }
}

/// Start `nmsim simulate` on `model` (standing, 600 s), kill it (SIGKILL) at a random moment
/// after its first rows, and check with OpenSim that its `.sto` files hold every whole row and
/// that the states file's labels are the state variables of the exported `osim`.
pub fn killed_run(
    root: &Path,
    python: &Path,
    nmsim: &Path,
    work: &Path,
    model: &str,
    osim: &Path,
) -> Result<(), String> {
    let out = work.join(format!("{model}-killed"));
    if out.exists() {
        std::fs::remove_dir_all(&out)
            .map_err(|e| format!("cannot remove {}: {e}", out.display()))?;
    }
    let mut child = Command::new(nmsim)
        .args([
            "simulate",
            "--model",
            model,
            "--constant-stim",
            "0.02",
            "--support",
        ])
        // Long enough to be still running when killed: a standing kudo model simulates at
        // about 50× real time (more with the support), so 30 s could end within the kill
        // delay. Rows every 20 ms: OpenSim's StatesTrajectory of every row of the killed run
        // must fit in memory (at 2 ms, 18 208 rows of kudo1seg's 222 states got the checking
        // script killed).
        .args([
            "--duration",
            "600",
            "--output-step",
            "0.02",
            "--no-progress",
            "--out-dir",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", nmsim.display()))?;
    let states = out.join("states.sto");
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&states)
        .map(|t| t.lines().count() < 9)
        .unwrap_or(true)
    {
        if start.elapsed().as_secs() > 120 {
            let _ = child.kill();
            return Err("no rows after 2 minutes".into());
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let delay = 200 + u64::from(nanos) % 1000;
    std::thread::sleep(std::time::Duration::from_millis(delay));
    child
        .kill()
        .map_err(|e| format!("cannot kill nmsim: {e}"))?;
    let status = child.wait().map_err(|e| format!("nmsim: {e}"))?;
    if status.success() {
        return Err("the run ended before it was killed".into());
    }
    let script = root
        .join("xtask")
        .join("crosscheck")
        .join("osim_killed_run.py");
    println!("OpenSim on the run of `{model}` killed {delay} ms after its first rows:");
    let status = Command::new(python)
        .arg(&script)
        .arg("--dir")
        .arg(&out)
        .arg("--osim")
        .arg(osim)
        .arg("--summary")
        .arg(work.join(format!("{model}-killed.json")))
        .status()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{} failed", script.display()))
    }
}

/// Result of one OpenSim forward simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct ForwardTiming {
    /// Wall time of the integration (s), the best of the repeats.
    pub seconds: f64,
    /// Integrator steps taken.
    pub steps: u64,
    /// Loading, initialisation and muscle equilibration (s).
    pub setup_seconds: f64,
}

/// Simulate the exported model `osim` forward with OpenSim for `duration` seconds at
/// integrator accuracy `accuracy` (constant excitation 0.05 on every muscle, from rest at the
/// default configuration; no ground contact, so the model falls), installing OpenSim into
/// `python`'s virtual environment if needed: the integration's wall time (best of `repeats`
/// runs), steps and setup time.
pub fn opensim_forward(
    python: &Path,
    osim: &Path,
    duration: f64,
    accuracy: f64,
    repeats: usize,
) -> Result<ForwardTiming, String> {
    ensure_opensim(python)?;
    let script = forward_script();
    let stdout = run_checked(
        Command::new(python)
            .arg(&script)
            .arg("--osim")
            .arg(osim)
            .args(["--duration", &format!("{duration:e}")])
            .args(["--accuracy", &format!("{accuracy:e}")])
            .args(["--repeats", &repeats.max(1).to_string()]),
        "OpenSim forward simulation",
    )?;
    let json: serde_json::Value = serde_json::from_str(stdout.trim())
        .map_err(|e| format!("{} printed no JSON ({e}): {stdout}", script.display()))?;
    let field = |key: &str| {
        json.get(key)
            .and_then(serde_json::Value::as_f64)
            .ok_or_else(|| format!("{} printed no `{key}`: {stdout}", script.display()))
    };
    Ok(ForwardTiming {
        seconds: field("seconds")?,
        steps: field("steps")? as u64,
        setup_seconds: field("setup_seconds")?,
    })
}

/// `xtask/bench/osim_forward.py`.
fn forward_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bench")
        .join("osim_forward.py")
}

/// The Gait2392 walking trial in the shared data folder (`../shared/data`, SOURCES.md 1a).
fn gait2392_trial(root: &Path) -> PathBuf {
    root.join("../../shared/data/opensim-models/Pipelines/Gait2392_Simbody")
}

/// Inverse dynamics of the Gait2392 trial on `model` (kudo2seg): `nmsim inverse` against
/// OpenSim 4.6's InverseDynamicsTool on the exported model with the same mapped motion, forces,
/// 6 Hz low-pass and time range (`xtask/crosscheck/osim_inverse.py`). Returns whether they
/// agree; `Ok(true)` without running when the trial's files are absent.
pub fn crosscheck_inverse_dynamics(
    root: &Path,
    python: &Path,
    nmsim: &Path,
    work: &Path,
    model: &str,
) -> Result<bool, String> {
    let trial = gait2392_trial(root);
    let ik = trial.join("subject01_walk1_ik.mot");
    if !ik.exists() {
        println!(
            "OpenSim inverse dynamics: {} not found, skipped",
            ik.display()
        );
        return Ok(true);
    }
    ensure_opensim(python)?;
    let osim = work.join(format!("{model}.osim"));
    export_osim(nmsim, model, &osim)?;
    let script = root
        .join("xtask")
        .join("crosscheck")
        .join("osim_inverse.py");
    let status = Command::new(python)
        .arg(&script)
        .arg("--nmsim")
        .arg(nmsim)
        .args(["--model", model])
        .arg("--osim")
        .arg(&osim)
        .arg("--ik")
        .arg(&ik)
        .arg("--loads")
        .arg(trial.join("subject01_walk1_grf.xml"))
        .arg("--grf")
        .arg(trial.join("subject01_walk1_grf.mot"))
        .arg("--workdir")
        .arg(work.join("inverse"))
        .arg("--summary")
        .arg(work.join(format!("{model}-inverse-osim.json")))
        .status()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    Ok(status.success())
}
