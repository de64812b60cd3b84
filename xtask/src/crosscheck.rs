//! `cargo xtask crosscheck`: compare every generated model with Pinocchio and MuJoCo, and the
//! muscle models with OpenSim 4.6 (`crosscheck_osim.rs`), and the energy model with OpenSim's
//! Umberger2010MuscleMetabolicsProbe (`crosscheck_energy.rs`; alone with `--energy-only`).
//!
//! Steps: make a Python virtual environment in `target/crosscheck-venv` with `pin`, `mujoco`
//! and `numpy` (once; a stamp file records a finished install), build `nmsim` in release
//! mode, export each generated model to URDF and MJCF into `target/crosscheck/`, and run
//! `xtask/crosscheck/crosscheck.py` on it. The script compares the mass matrix, the forcing,
//! the forward-dynamics accelerations and the inverse dynamics at random states and prints the
//! worst relative difference per peer; any above the tolerance fails the command. Then, for
//! each model, the peers in their own joint types (a FreeFlyer or free base, Spherical,
//! SphericalZYX or composite ball joints, hinges; `peer_forms.rs`) are built through their
//! Python APIs by `xtask/crosscheck/peer_forms_check.py` and compared the same way, our
//! coordinates mapped to theirs (quaternions, angular velocities). Needs
//! `python3` and network access to the Python package index on the first run; not part of
//! `cargo test`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Python packages the script imports.
const PACKAGES: &[&str] = &["pin", "mujoco", "numpy"];

/// Arguments of `cargo xtask crosscheck`.
#[derive(Debug, clap::Args)]
pub struct CrosscheckArgs {
    /// Random states per model.
    #[arg(long, default_value_t = 20)]
    pub samples: usize,
    /// Seed of the random states.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Largest accepted relative difference.
    #[arg(long, default_value_t = 1e-8)]
    pub tolerance: f64,
    /// Only these models (comma-separated); all generated models when absent.
    #[arg(long, value_delimiter = ',')]
    pub models: Option<Vec<String>>,
    /// Only the energy model against OpenSim's Umberger2010MuscleMetabolicsProbe (needs only
    /// the `opensim` package).
    #[arg(long)]
    pub energy_only: bool,
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace")
        .to_path_buf()
}

/// Run `command`, failing with its standard error if it fails.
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

/// The virtual environment's Python, creating the environment if needed (no packages).
fn venv_python(root: &Path) -> Result<PathBuf, String> {
    let venv = root.join("target").join("crosscheck-venv");
    let python = venv.join("bin").join("python");
    if !python.exists() {
        eprintln!("creating {}", venv.display());
        run_checked(
            Command::new("python3").arg("-m").arg("venv").arg(&venv),
            "python3 -m venv",
        )?;
    }
    Ok(python)
}

/// The virtual environment's Python, creating the environment and installing the packages
/// if needed.
fn python(root: &Path) -> Result<PathBuf, String> {
    let python = venv_python(root)?;
    let venv = python
        .parent()
        .and_then(Path::parent)
        .expect("the interpreter sits in <venv>/bin")
        .to_path_buf();
    let stamp = venv.join("nmsim-packages-installed");
    if !stamp.exists() {
        eprintln!("installing {} into {}", PACKAGES.join(", "), venv.display());
        run_checked(
            Command::new(&python)
                .args(["-m", "pip", "install", "--quiet"])
                .args(PACKAGES),
            "pip install",
        )?;
        std::fs::write(&stamp, PACKAGES.join("\n"))
            .map_err(|e| format!("cannot write {}: {e}", stamp.display()))?;
    }
    Ok(python)
}

/// Build `nmsim` in release mode and return the binary's path.
fn build_nmsim(root: &Path) -> Result<PathBuf, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    eprintln!("building nmsim (release)");
    run_checked(
        Command::new(cargo).current_dir(root).args([
            "build",
            "--release",
            "--quiet",
            "-p",
            "nmsim",
        ]),
        "cargo build --release -p nmsim",
    )?;
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map(|t| if t.is_absolute() { t } else { root.join(t) })
        .unwrap_or_else(|| root.join("target"));
    Ok(target.join("release").join("nmsim"))
}

/// Run the cross-check.
pub fn run(args: &CrosscheckArgs) -> Result<(), String> {
    let root = workspace_root();
    let work = root.join("target").join("crosscheck");
    std::fs::create_dir_all(&work).map_err(|e| format!("cannot create {}: {e}", work.display()))?;
    if args.energy_only {
        let python = venv_python(&root)?;
        crate::crosscheck_osim::ensure_opensim(&python)?;
        return if crate::crosscheck_energy::crosscheck(
            &root,
            &python,
            &work,
            args.samples,
            args.seed,
        )? {
            println!("the energy model agrees with OpenSim on every shared term");
            Ok(())
        } else {
            Err("the energy model disagrees with OpenSim (see above)".to_string())
        };
    }
    let python = python(&root)?;
    let nmsim = build_nmsim(&root)?;
    let listed = run_checked(Command::new(&nmsim).args(["list", "--names"]), "nmsim list")?;
    let available: Vec<String> = listed.lines().map(str::to_string).collect();
    let models = match &args.models {
        Some(chosen) => {
            for m in chosen {
                if !available.contains(m) {
                    return Err(format!(
                        "unknown model `{m}`; generated models: {}",
                        available.join(", ")
                    ));
                }
            }
            chosen.clone()
        }
        None => available,
    };
    if models.is_empty() {
        return Err("no generated models: run `cargo xtask codegen`".to_string());
    }
    let script = root.join("xtask").join("crosscheck").join("crosscheck.py");
    let mut failed = Vec::new();
    println!(
        "worst relative difference over {} random states (tolerance {:e})",
        args.samples, args.tolerance
    );
    for model in &models {
        let model_file = root.join("models").join(format!("{model}.toml"));
        let resolved = modelc::model::load(&model_file).map_err(|d| format!("{d}"))?;
        let tree = resolved.tree();
        // The muscle paths as modelc resolved them (a model file may extend another and
        // re-segment it, so its own text need not list its muscles).
        let muscle_paths = work.join(format!("{model}-muscle-paths.json"));
        std::fs::write(&muscle_paths, muscle_paths_json(&resolved).to_string())
            .map_err(|e| format!("cannot write {}: {e}", muscle_paths.display()))?;
        let urdf = work.join(format!("{model}.urdf"));
        let mjcf = work.join(format!("{model}.xml"));
        for (format, path) in [("urdf", &urdf), ("mjcf", &mjcf)] {
            run_checked(
                Command::new(&nmsim)
                    .args(["export", "--model", model, "--format", format, "--out"])
                    .arg(path),
                &format!("nmsim export {model} {format}"),
            )?;
        }
        let [gx, gy, gz] = tree.gravity;
        let status = Command::new(&python)
            .arg(&script)
            .arg("--nmsim")
            .arg(&nmsim)
            .args(["--model", model])
            .arg("--urdf")
            .arg(&urdf)
            .arg("--mjcf")
            .arg(&mjcf)
            .arg("--muscle-paths")
            .arg(&muscle_paths)
            .arg(format!("--gravity={gx:e},{gy:e},{gz:e}"))
            .args(["--samples", &args.samples.to_string()])
            .args(["--seed", &args.seed.to_string()])
            .args(["--tolerance", &format!("{:e}", args.tolerance)])
            .arg("--workdir")
            .arg(&work)
            .arg("--summary")
            .arg(work.join(format!("{model}.json")))
            .status()
            .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
        if !status.success() {
            failed.push(model.clone());
        }
        // The peers in their own joint types.
        let description = work.join(format!("{model}.peer"));
        std::fs::write(&description, crate::peer_forms::describe(&tree)?)
            .map_err(|e| format!("cannot write {}: {e}", description.display()))?;
        let status = Command::new(&python)
            .arg(
                root.join("xtask")
                    .join("crosscheck")
                    .join("peer_forms_check.py"),
            )
            .arg("--nmsim")
            .arg(&nmsim)
            .args(["--model", model])
            .arg("--description")
            .arg(&description)
            .args(["--samples", &args.samples.to_string()])
            .args(["--seed", &args.seed.to_string()])
            .args(["--tolerance", &format!("{:e}", args.tolerance)])
            .arg("--workdir")
            .arg(&work)
            .status()
            .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
        if !status.success() {
            failed.push(format!("{model} (own joint types)"));
        }
    }
    let osim = crate::crosscheck_osim::OsimCheck {
        samples: args.samples,
        seed: args.seed,
        ..Default::default()
    };
    failed.extend(crate::crosscheck_osim::crosscheck(
        &root, &python, &nmsim, &work, &models, &osim,
    )?);
    if models.iter().any(|m| m == "kudo2seg")
        && !crate::crosscheck_osim::crosscheck_inverse_dynamics(
            &root, &python, &nmsim, &work, "kudo2seg",
        )?
    {
        failed.push("kudo2seg (inverse dynamics of the Gait2392 trial)".to_string());
    }
    if models.iter().any(|m| m == "kudo2seg")
        && !crate::crosscheck_energy::crosscheck(&root, &python, &work, args.samples, args.seed)?
    {
        failed.push("kudo2seg (energy model vs OpenSim)".to_string());
    }
    if failed.is_empty() {
        println!(
            "all {} models agree with Pinocchio and MuJoCo (and OpenSim where they have muscles)",
            models.len()
        );
        Ok(())
    } else {
        Err(format!(
            "cross-check failed for {} (summaries in {})",
            failed.join(", "),
            work.display()
        ))
    }
}

/// The muscles of `model` for the peer script: per muscle its name and path points, each with
/// its condition `{ coordinate, range_deg }` if it has one.
fn muscle_paths_json(model: &modelc::model::Model) -> serde_json::Value {
    let coordinates = model.coordinate_names();
    serde_json::Value::Array(
        model
            .muscles
            .iter()
            .map(|m| {
                let path: Vec<serde_json::Value> = m
                    .path
                    .iter()
                    .map(|p| match p.active_when {
                        Some((k, range)) => serde_json::json!({
                            "active_when": { "coordinate": coordinates[k], "range_deg": range }
                        }),
                        None => serde_json::json!({}),
                    })
                    .collect();
                serde_json::json!({ "name": m.name, "path": path })
            })
            .collect(),
    )
}
