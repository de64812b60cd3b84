//! `cargo xtask bench`: benchmarks of the compiler, the generated code and its peers, written
//! into `BENCHMARKS.md`.
//!
//! One run measures, in this order:
//! 1. modelc per model file: `modelc::compile` wall time (best of a few runs) and its stages
//!    (parse + validate + lower, Kane derivation, emission), the generated line count
//!    and operation count;
//! 2. criterion benchmarks of the `nmsim-benches` crate (`benches/benches/dynamics.rs`): mass
//!    matrix, forcing, sparse solve and forward dynamics of every generated model;
//! 3. right after, the peers on the same models exported by `nmsim export`: Pinocchio's ABA,
//!    CRBA and RNEA (C++ against the `pin` wheel's headers and libraries) and MuJoCo's
//!    `mj_forward` (C against the `mujoco` wheel's library), each first checked against our
//!    forward dynamics at our benchmark state;
//! 4. the clean build time of the `generated` crate alone (release and dev profiles), in its
//!    own target directory.
//!
//! The peers' wheels go into a virtual environment `<target>/bench-venv`; everything else the
//! run writes goes under `<target>/bench/`. `BENCHMARKS.md` keeps its prose; the part between
//! the `bench:begin` and `bench:end` markers is replaced.

mod best;

use crate::codegen::{model_files, workspace_root};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// What `cargo xtask bench` runs and where the report goes.
pub struct Options {
    /// Run the Pinocchio and MuJoCo peers.
    pub peers: bool,
    /// Measure the build time of `generated/`.
    pub build_time: bool,
    /// Write the report into `BENCHMARKS.md` (otherwise print it).
    pub write: bool,
    /// Run only the musculoskeletal comparison and rewrite only its section.
    pub only_msk: bool,
    /// Run only the peers' own-joint-type forms (`best.rs`) and rewrite only their section.
    pub only_best_forms: bool,
}

/// The model the targets are about, and the stand-in when it is not generated yet.
const TARGET_MODEL: &str = "kudo_skeleton";
const FALLBACK_MODEL: &str = "chain";

/// The criterion benchmarks of each model, in report order.
const STAGES: [&str; 6] = [
    "mass_matrix",
    "forcing",
    "solve",
    "forward_dynamics",
    "staged_forward_dynamics",
    "direct_forward_dynamics",
];

const BEGIN: &str = "<!-- bench:begin (written by `cargo xtask bench`; edits inside are lost) -->";
const END: &str = "<!-- bench:end -->";
const MSK_BEGIN: &str =
    "<!-- bench-msk:begin (written by `cargo xtask bench [--only-msk]`; edits inside are lost) -->";
const MSK_END: &str = "<!-- bench-msk:end -->";
const BEST_BEGIN: &str =
    "<!-- bench-best:begin (written by `cargo xtask bench [--only-best-forms]`; edits inside are lost) -->";
const BEST_END: &str = "<!-- bench-best:end -->";

/// modelc's timing of one model file.
struct ModelcTiming {
    name: String,
    source_file: String,
    n_q: usize,
    gravity: [f64; 3],
    runs: usize,
    compile_s: f64,
    parse_s: f64,
    derive_s: f64,
    emit_s: f64,
    lines: usize,
    bytes: usize,
    operations: usize,
}

/// Pinocchio's times (ns per call) and its check against our forward dynamics.
struct PinTimes {
    aba: f64,
    crba: f64,
    rnea: f64,
    check: Check,
}

/// MuJoCo's `mj_forward` time (ns per call) and its check.
struct MjTimes {
    forward: f64,
    check: Check,
}

/// A peer's accelerations at our benchmark state against ours.
struct Check {
    max_abs_diff: f64,
    max_abs_udot: f64,
}

impl Check {
    fn agrees(&self) -> bool {
        self.max_abs_diff <= 1e-8 * self.max_abs_udot.max(1.0)
    }

    fn describe(&self) -> String {
        format!(
            "{} (max abs diff {:.1e} of max abs u' {:.1e})",
            if self.agrees() { "agrees" } else { "DISAGREES" },
            self.max_abs_diff,
            self.max_abs_udot
        )
    }
}

/// The peers' results on one model (`Err`: why there are none).
#[derive(Default)]
struct Peers {
    pinocchio: Option<Result<PinTimes, String>>,
    mujoco: Option<Result<MjTimes, String>>,
    /// Ours timed by the probe with the peers' method, between the peers' runs.
    ours: Option<Result<OursTimed, String>>,
}

/// Our times (ns per call) with the peers' method.
struct OursTimed {
    mass_matrix: f64,
    forcing: f64,
    forward_dynamics: f64,
}

/// Number of rounds (ours, Pinocchio, MuJoCo) per model; each time is the best round's.
const ROUNDS: usize = 2;

/// Clean build times of `generated/` (s).
struct BuildTime {
    release_s: f64,
    dev_s: f64,
}

/// Everything one run measured.
struct Report {
    machine: Vec<(String, String)>,
    stale: Option<String>,
    modelc: Vec<ModelcTiming>,
    ours: BTreeMap<(String, String), f64>,
    generated_models: Vec<String>,
    peers: BTreeMap<String, Peers>,
    peer_setup: Option<Result<PeerSetup, String>>,
    build: Option<Result<BuildTime, String>>,
    /// Trunk linked-rigid-body fitting: (model, frames fitted per second).
    trunk_fit: Vec<(String, f64)>,
    /// kudo2seg for 1.68 s: our wall time (s) and OpenSim's run of the exported `.osim`.
    msk: Option<Result<MskTiming, String>>,
    load_after: String,
}

/// The musculoskeletal model of the simulation comparison, its duration and stimulation.
const MSK_MODEL: &str = "kudo2seg";
const MSK_DURATION: f64 = 1.68;
const MSK_STIM: f64 = 0.05;
/// Criterion runs of the musculoskeletal benchmarks; each figure is the best run's median. On
/// the shared virtual machines here a program's speed switches between two modes some 40 %
/// apart within minutes (BENCHMARKS.md, "Speed"), and one run may see only the slow one.
const MSK_ROUNDS: usize = 3;

/// The musculoskeletal rows: criterion medians of `benches/benches/musculoskeletal.rs`, the
/// CLI run with its files, and OpenSim's forward simulation of the exported `.osim`.
#[derive(Clone, Debug)]
pub struct MskTiming {
    /// One full state derivative (ns).
    derivative_ns: f64,
    /// In-memory 1.68 s simulations (s): Rosenbrock-W at the default tolerance, at rtol 1e-3,
    /// and Dormand-Prince at the default tolerance.
    simulation_default_s: f64,
    simulation_1e3_s: f64,
    /// At rtol 1e-3 with one `W` kept for 4 steps (`Settings::jacobian_reuse`).
    simulation_1e3_reuse_s: f64,
    simulation_1e6_s: f64,
    simulation_dopri5_s: f64,
    /// `nmsim simulate` wall time with its .sto, CSV and PNG output (s), and its summary line.
    cli_s: f64,
    cli_summary: String,
    opensim: crate::crosscheck_osim::ForwardTiming,
}

/// Our kudo2seg benchmarks (criterion, then the CLI at the default tolerance) and OpenSim's
/// forward simulation of the exported `.osim` (same excitation, accuracy 1e-3), in one run.
fn msk_comparison(
    root: &Path,
    nmsim: &Path,
    python: &Path,
    bench_dir: &Path,
) -> Result<MskTiming, String> {
    let names = [
        "state_derivative",
        "simulation_default",
        "simulation_rtol_1e-3",
        "simulation_rtol_1e-3_jacobian_reuse_4",
        "simulation_rtol_1e-6",
        "simulation_dopri5_default",
    ];
    let mut best = BTreeMap::<&str, f64>::new();
    for round in 0..MSK_ROUNDS {
        eprintln!(
            "musculoskeletal benchmarks, round {} of {MSK_ROUNDS}",
            round + 1
        );
        let home = bench_dir.join("criterion-msk");
        criterion_bench(root, &home, "nmsim-benches", "musculoskeletal")?;
        let group = home.join(format!("musculoskeletal_{MSK_MODEL}"));
        for name in names {
            let ns = median_ns(&group.join(name).join("new/estimates.json"))?;
            let b = best.entry(name).or_insert(f64::INFINITY);
            *b = b.min(ns);
        }
    }
    let estimate = |name: &str| -> Result<f64, String> {
        best.get(name)
            .copied()
            .ok_or_else(|| format!("no musculoskeletal benchmark `{name}`"))
    };
    let derivative_ns = estimate("state_derivative")?;
    let simulation_default_s = estimate("simulation_default")? * 1e-9;
    let simulation_1e3_s = estimate("simulation_rtol_1e-3")? * 1e-9;
    let simulation_1e3_reuse_s = estimate("simulation_rtol_1e-3_jacobian_reuse_4")? * 1e-9;
    let simulation_1e6_s = estimate("simulation_rtol_1e-6")? * 1e-9;
    let simulation_dopri5_s = estimate("simulation_dopri5_default")? * 1e-9;

    let out_dir = bench_dir.join(format!("sim-{MSK_MODEL}"));
    let start = std::time::Instant::now();
    let output = Command::new(nmsim)
        .args(["simulate", "--model", MSK_MODEL, "--no-progress"])
        .args(["--constant-stim", &MSK_STIM.to_string()])
        .args(["--duration", &MSK_DURATION.to_string()])
        .arg("--out-dir")
        .arg(&out_dir)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", nmsim.display()))?;
    let cli_s = start.elapsed().as_secs_f64();
    if !output.status.success() {
        return Err(format!(
            "nmsim simulate failed: {}",
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let cli_summary = String::from_utf8_lossy(&output.stdout)
        .lines()
        .find(|l| l.contains("steps"))
        .unwrap_or("")
        .to_string();
    let osim = bench_dir.join(format!("{MSK_MODEL}.osim"));
    crate::crosscheck_osim::export_osim(nmsim, MSK_MODEL, &osim)?;
    let opensim = crate::crosscheck_osim::opensim_forward(python, &osim, MSK_DURATION, 1e-3, 1)?;
    Ok(MskTiming {
        derivative_ns,
        simulation_default_s,
        simulation_1e3_s,
        simulation_1e3_reuse_s,
        simulation_1e6_s,
        simulation_dopri5_s,
        cli_s,
        cli_summary,
        opensim,
    })
}

/// Frames in one iteration of `trunk/benches/fit.rs` (its `n_frame`).
const TRUNK_BENCH_FRAMES: f64 = 100.0;

/// Runs `cargo bench -p PACKAGE --bench BENCH` with its criterion results in a fresh `home`.
fn criterion_bench(root: &Path, home: &Path, package: &str, bench: &str) -> Result<(), String> {
    if home.exists() {
        std::fs::remove_dir_all(home)
            .map_err(|e| format!("cannot remove {}: {e}", home.display()))?;
    }
    cargo(root)
        .args(["bench", "-p", package, "--bench", bench])
        .env("CRITERION_HOME", home)
        .status_ok(&format!("cargo bench -p {package} --bench {bench}"))
}

/// Runs the trunk fitting benchmark and returns frames fitted per second per model.
fn trunk_fit(root: &Path, bench_dir: &Path) -> Result<Vec<(String, f64)>, String> {
    let home = bench_dir.join("criterion-trunk");
    criterion_bench(root, &home, "trunk", "fit")?;
    ["M1", "M2", "M3", "M6"]
        .iter()
        .map(|m| {
            let file = home.join("lrb_fit").join(m).join("new/estimates.json");
            median_ns(&file).map(|ns| (m.to_string(), TRUNK_BENCH_FRAMES / (ns * 1e-9)))
        })
        .collect()
}

/// Runs the benchmarks and writes (or prints) the report.
pub fn run(options: &Options) -> Result<(), String> {
    let root = workspace_root();
    let target = target_dir(&root);
    let bench_dir = target.join("bench");
    std::fs::create_dir_all(&bench_dir)
        .map_err(|e| format!("cannot create {}: {e}", bench_dir.display()))?;

    if options.only_msk {
        eprintln!("== building nmsim");
        cargo(&root)
            .args(["build", "--release", "-p", "nmsim"])
            .status_ok("cargo build --release -p nmsim")?;
        let python = bench_venv(&target)?;
        let machine = machine_info();
        let msk = msk_comparison(
            &root,
            &target.join("release").join("nmsim"),
            &python,
            &bench_dir,
        );
        let section = render_msk(&machine, Some(&msk), &load_average());
        return write_section(&root, options.write, MSK_BEGIN, MSK_END, &section);
    }
    if options.only_best_forms {
        eprintln!("== building the probe and nmsim");
        cargo(&root)
            .args([
                "build",
                "--release",
                "-p",
                "nmsim-benches",
                "-p",
                "nmsim",
                "--bins",
            ])
            .status_ok("cargo build of nmsim-benches and nmsim")?;
        let setup = setup_peers(&root, &target, &bench_dir)?;
        let section = best_forms_section(&root, &target, &bench_dir, &setup)?;
        return write_section(&root, options.write, BEST_BEGIN, BEST_END, &section);
    }
    let machine = machine_info();
    let stale = crate::codegen::run(true).err();
    if let Some(s) = &stale {
        eprintln!("warning: {s}\n(benchmarking the generated code as it is)");
    }

    eprintln!("== modelc");
    let mut modelc = Vec::new();
    for path in model_files(&root)? {
        let t = time_modelc(&root, &path)?;
        eprintln!(
            "{:<20} compile {:>8.3} s (parse {:.3}, derive {:.3}, emit {:.3}), {} lines",
            t.name, t.compile_s, t.parse_s, t.derive_s, t.emit_s, t.lines
        );
        modelc.push(t);
    }

    eprintln!("== building the benchmarks, the probe and nmsim");
    cargo(&root)
        .args([
            "build",
            "--release",
            "-p",
            "nmsim-benches",
            "-p",
            "nmsim",
            "--bins",
        ])
        .status_ok("cargo build of nmsim-benches and nmsim")?;
    let probe = target.join("release").join("nmsim-bench-probe");
    let generated_models: Vec<String> = output_of(Command::new(&probe).arg("--list"), "probe")?
        .lines()
        .map(str::to_string)
        .collect();

    eprintln!("== criterion (ours)");
    let criterion_home = bench_dir.join("criterion");
    criterion_bench(&root, &criterion_home, "nmsim-benches", "dynamics")?;
    let mut ours = BTreeMap::new();
    for model in &generated_models {
        for stage in STAGES {
            let file = criterion_home
                .join(model)
                .join(stage)
                .join("new/estimates.json");
            ours.insert((model.clone(), stage.to_string()), median_ns(&file)?);
        }
    }

    let mut peers = BTreeMap::new();
    let mut peer_setup = None;
    if options.peers {
        eprintln!("== peers");
        let setup = setup_peers(&root, &target, &bench_dir);
        if let Ok(setup) = &setup {
            let nmsim = target.join("release").join("nmsim");
            for model in &generated_models {
                let Some(timing) = modelc.iter().find(|t| &t.name == model) else {
                    continue;
                };
                let result = run_peers(&root, &bench_dir, &nmsim, &probe, setup, timing);
                peers.insert(model.clone(), result);
            }
        } else if let Err(e) = &setup {
            eprintln!("peers unavailable: {e}");
        }
        peer_setup = Some(setup);
    }

    // The peers in their own joint types; a form that disagrees with ours fails the run.
    let best_section = match &peer_setup {
        Some(Ok(setup)) => Some(best_forms_section(&root, &target, &bench_dir, setup)?),
        _ => None,
    };

    let msk = (options.peers && generated_models.iter().any(|m| m == MSK_MODEL)).then(|| {
        eprintln!("== {MSK_MODEL} simulation: ours and OpenSim");
        bench_venv(&target).and_then(|python| {
            msk_comparison(
                &root,
                &target.join("release").join("nmsim"),
                &python,
                &bench_dir,
            )
        })
    });

    eprintln!("== trunk fitting (criterion)");
    let trunk_fit = trunk_fit(&root, &bench_dir).unwrap_or_else(|e| {
        eprintln!("trunk benchmark failed: {e}");
        Vec::new()
    });

    let build = options.build_time.then(|| {
        eprintln!("== build time of generated/");
        build_time(&root, &bench_dir)
    });

    let report = Report {
        machine,
        stale,
        modelc,
        ours,
        generated_models,
        peers,
        peer_setup,
        build,
        trunk_fit,
        msk,
        load_after: load_average(),
    };
    let section = render(&report);
    write_section(&root, options.write, BEGIN, END, &section)?;
    let msk_section = render_msk(&report.machine, report.msk.as_ref(), &report.load_after);
    write_section(&root, options.write, MSK_BEGIN, MSK_END, &msk_section)?;
    match best_section {
        Some(section) => write_section(&root, options.write, BEST_BEGIN, BEST_END, &section),
        None => Ok(()),
    }
}

/// The peers in their own joint types on [`best::MODELS`] (those generated): the section of
/// `BENCHMARKS.md`, or an error naming every form whose accelerations or mass matrix disagree
/// with ours at the benchmark state.
fn best_forms_section(
    root: &Path,
    target: &Path,
    bench_dir: &Path,
    setup: &PeerSetup,
) -> Result<String, String> {
    eprintln!("== peers in their own joint types");
    let probe = target.join("release").join("nmsim-bench-probe");
    let nmsim = target.join("release").join("nmsim");
    let generated: Vec<String> = output_of(Command::new(&probe).arg("--list"), "probe")?
        .lines()
        .map(str::to_string)
        .collect();
    let dir = bench_dir.join("peers");
    let load_start = load_average();
    let mut results = Vec::new();
    let mut failures = Vec::new();
    for model in best::MODELS
        .iter()
        .filter(|m| generated.iter().any(|g| g == *m))
    {
        eprintln!("{model}");
        let result = best::run(root, &dir, &nmsim, &probe, setup, model);
        match &result {
            Ok(r) => failures.extend(r.failures().into_iter().map(|f| format!("{model}: {f}"))),
            Err(e) => failures.push(format!("{model}: {e}")),
        }
        results.push((model.to_string(), result));
    }
    if !failures.is_empty() {
        return Err(format!(
            "the peers' own-joint-type forms disagree with ours (files in {}):\n{}",
            dir.display(),
            failures.join("\n")
        ));
    }
    let load_end = load_average();
    let mut s = format!("{BEST_BEGIN}\n");
    s.push_str(&best::render(&results, (&load_start, &load_end)));
    s.push_str(BEST_END);
    s.push('\n');
    Ok(s)
}

/// Replace the block `begin ... end` of `BENCHMARKS.md` by `section` (or print it).
fn write_section(
    root: &Path,
    write: bool,
    begin: &str,
    end: &str,
    section: &str,
) -> Result<(), String> {
    if !write {
        println!("{section}");
        return Ok(());
    }
    let path = root.join("BENCHMARKS.md");
    let old = std::fs::read_to_string(&path).ok();
    let text = splice_block(old.as_deref(), begin, end, section);
    std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// Cargo's target directory as cargo will use it for the child builds.
fn target_dir(root: &Path) -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) if Path::new(&d).is_absolute() => PathBuf::from(d),
        Some(d) => root.join(d),
        None => root.join("target"),
    }
}

/// `cargo` (the one running us, when known) in the workspace root.
fn cargo(root: &Path) -> Command {
    let mut c = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root);
    c
}

/// Running a command and reporting failures with what it was for.
trait RunExt {
    fn status_ok(&mut self, what: &str) -> Result<(), String>;
}

impl RunExt for Command {
    fn status_ok(&mut self, what: &str) -> Result<(), String> {
        let status = self
            .stdout(Stdio::inherit())
            .stderr(Stdio::inherit())
            .status()
            .map_err(|e| format!("{what}: cannot start: {e}"))?;
        if status.success() {
            Ok(())
        } else {
            Err(format!("{what} failed ({status})"))
        }
    }
}

/// Standard output of a command that must succeed; its standard error is in the error.
fn output_of(cmd: &mut Command, what: &str) -> Result<String, String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start {:?}: {e}", cmd.get_program()))?;
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = stderr.lines().rev().take(15).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(format!(
            "{what} failed ({}):\n{}",
            out.status,
            tail.join("\n")
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Seconds of the fastest of `runs` calls of `f`, and its last result.
fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let value = f();
        best = best.min(start.elapsed().as_secs_f64());
        last = Some(value);
    }
    match last {
        Some(v) => (best, v),
        None => unreachable!("at least one run"),
    }
}

/// modelc's times on one model file.
fn time_modelc(root: &Path, path: &Path) -> Result<ModelcTiming, String> {
    let rel = path
        .strip_prefix(root)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/");
    let source = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    // A first run tells how many the budget allows (a few seconds per model).
    let (first, compiled) = best_of(1, || modelc::compile_in(&source, &rel, root));
    let compiled = compiled.map_err(|d| d.to_string())?;
    let runs = if first > 1.0 { 2 } else { 5 };
    let (again, _) = best_of(runs - 1, || modelc::compile_in(&source, &rel, root));
    let compile_s = first.min(again);

    // The stages of `modelc::compile`, one by one.
    let (parse_s, parsed) = best_of(runs, || {
        modelc::model::parse_in(&source, &rel, root).map(|m| {
            let tree = m.tree();
            let elements = m.force_elements(&tree);
            (m, tree, elements)
        })
    });
    let (model, tree, elements) = parsed.map_err(|d| d.to_string())?;
    let (derive_s, equations) = best_of(runs, || {
        modelc::kane::derive_model(&tree, &elements, modelc::kane::Formulation::Composite)
    });
    let origin = modelc::emit::Origin {
        name: model.name().to_string(),
        source_file: rel.clone(),
        description: model.description().map(str::to_string),
    };
    let (emit_s, _) = best_of(runs, || modelc::emit::emit(&tree, &equations, &origin));
    Ok(ModelcTiming {
        name: compiled.name.clone(),
        source_file: rel,
        n_q: tree.n_q(),
        gravity: tree.gravity,
        runs,
        compile_s,
        parse_s,
        derive_s,
        emit_s,
        lines: compiled.source.lines().count(),
        bytes: compiled.source.len(),
        operations: compiled.stats.operations.iter().map(|(_, n)| n).sum(),
    })
}

/// Median time (ns) of a criterion benchmark from its `estimates.json`.
fn median_ns(file: &Path) -> Result<f64, String> {
    let text = std::fs::read_to_string(file).map_err(|e| {
        format!(
            "cannot read {}: {e} (did the benchmark run?)",
            file.display()
        )
    })?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    json["median"]["point_estimate"]
        .as_f64()
        .ok_or_else(|| format!("{}: no median.point_estimate", file.display()))
}

/// Where the peers' headers and libraries are, and the compiled peer programs.
struct PeerSetup {
    pinocchio_bench: PathBuf,
    mujoco_bench: PathBuf,
    /// The own-joint-type forms (`best.rs`).
    pinocchio_best: PathBuf,
    mujoco_best: PathBuf,
    versions: String,
    pinocchio_flags: String,
    pinocchio_best_flags: String,
}

/// The Python of the benchmarks' virtual environment `<target>/bench-venv`, created if missing.
fn bench_venv(target: &Path) -> Result<PathBuf, String> {
    let venv = target.join("bench-venv");
    let python = venv.join("bin").join("python");
    if !python.exists() {
        eprintln!("creating {}", venv.display());
        Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status_ok("python3 -m venv")?;
    }
    Ok(python)
}

/// Creates the virtual environment with the peers' wheels if needed and compiles the peer
/// programs (again only when their source or flags changed).
fn setup_peers(root: &Path, target: &Path, bench_dir: &Path) -> Result<PeerSetup, String> {
    let venv = target.join("bench-venv");
    let python = bench_venv(target)?;
    let script = root.join("xtask/bench/peer_paths.py");
    let paths = match output_of(Command::new(&python).arg(&script), "peer_paths.py") {
        Ok(p) => p,
        Err(_) => {
            eprintln!("installing the peers' wheels into {}", venv.display());
            Command::new(&python)
                .args(["-m", "pip", "install", "--quiet"])
                .args(["pin", "mujoco", "cmeel-eigen", "cmeel-urdfdom-headers"])
                .status_ok("pip install pin mujoco cmeel-eigen cmeel-urdfdom-headers")?;
            output_of(Command::new(&python).arg(&script), "peer_paths.py")?
        }
    };
    let paths: serde_json::Value =
        serde_json::from_str(&paths).map_err(|e| format!("peer_paths.py output: {e}"))?;
    let field = |key: &str| -> Result<String, String> {
        paths[key]
            .as_str()
            .map(str::to_string)
            .ok_or_else(|| format!("peer_paths.py output has no `{key}`"))
    };
    let prefix = PathBuf::from(field("pinocchio_prefix")?);
    let mujoco_include = field("mujoco_include")?;
    let mujoco_lib = PathBuf::from(field("mujoco_lib")?);
    let mujoco_lib_file = field("mujoco_lib_file")?;
    let versions = match paths["versions"].as_object() {
        Some(v) => v
            .iter()
            .map(|(k, v)| format!("{k} {}", v.as_str().unwrap_or("?")))
            .collect::<Vec<_>>()
            .join(", "),
        None => String::from("unknown"),
    };

    let peers_dir = bench_dir.join("peers");
    std::fs::create_dir_all(&peers_dir)
        .map_err(|e| format!("cannot create {}: {e}", peers_dir.display()))?;

    // The wheel's libraries are built for baseline x86-64: code compiled with AVX enabled
    // lays out Eigen's fixed-size types differently and crashes in the URDF parser, so the
    // Pinocchio program gets every native extension except AVX (and so FMA, AVX-512).
    let include = prefix.join("include");
    let lib = prefix.join("lib");
    let mut pin_args: Vec<String> = ["-O3", "-march=native", "-mno-avx", "-std=c++17", "-DNDEBUG"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for d in paths["pinocchio_defines"].as_array().into_iter().flatten() {
        if let Some(d) = d.as_str() {
            pin_args.push(format!("-D{d}"));
        }
    }
    for dir in [
        include.clone(),
        include.join("eigen3"),
        include.join("urdfdom_headers"),
    ] {
        pin_args.push(format!("-I{}", dir.display()));
    }
    let pin_flags = pin_args[..5].join(" ");
    let pin_src = root.join("xtask/bench/pinocchio_bench.cpp");
    let pin_out = peers_dir.join("pinocchio_bench");
    pin_args.push(pin_src.display().to_string());
    pin_args.extend(["-o".to_string(), pin_out.display().to_string()]);
    pin_args.push(format!("-L{}", lib.display()));
    pin_args.push(format!("-Wl,-rpath,{}", lib.display()));
    for l in [
        "pinocchio_parsers",
        "pinocchio_default",
        "urdfdom_model",
        "boost_filesystem",
    ] {
        pin_args.push(format!("-l{l}"));
    }
    compile_cached(&pin_src, &pin_out, &pin_args)?;

    let mj_src = root.join("xtask/bench/mujoco_bench.cpp");
    let mj_out = peers_dir.join("mujoco_bench");
    let mj_args: Vec<String> = vec![
        "-O3".into(),
        "-march=native".into(),
        "-std=c++17".into(),
        format!("-I{mujoco_include}"),
        mj_src.display().to_string(),
        "-o".into(),
        mj_out.display().to_string(),
        mujoco_lib.join(&mujoco_lib_file).display().to_string(),
        format!("-Wl,-rpath,{}", mujoco_lib.display()),
    ];
    compile_cached(&mj_src, &mj_out, &mj_args)?;

    // The own-joint-type forms instantiate everything they use from Pinocchio's headers (no
    // URDF parser, nothing of the library's compiled code is called), so they get every native
    // extension, AVX2, FMA and AVX-512 included, and only the headers' definitions (not the
    // parser's URDFDOM ones).
    let bench_src = root.join("xtask/bench");
    let mut best_args: Vec<String> = ["-O3", "-march=native", "-std=c++17", "-DNDEBUG"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for d in paths["pinocchio_defines"].as_array().into_iter().flatten() {
        if let Some(d) = d.as_str().filter(|d| !d.contains("URDFDOM")) {
            best_args.push(format!("-D{d}"));
        }
    }
    let best_flags = best_args[..4].join(" ");
    best_args.push(format!("-I{}", include.display()));
    best_args.push(format!("-I{}", include.join("eigen3").display()));
    let pin_best_src = bench_src.join("pinocchio_best.cpp");
    let pin_best_out = peers_dir.join("pinocchio_best");
    let mut args = best_args.clone();
    args.push(pin_best_src.display().to_string());
    args.extend(["-o".to_string(), pin_best_out.display().to_string()]);
    args.push(format!("-L{}", lib.display()));
    args.push(format!("-Wl,-rpath,{}", lib.display()));
    args.push("-lpinocchio_default".to_string());
    compile_cached(&pin_best_src, &pin_best_out, &args)?;
    let mj_best_src = bench_src.join("mujoco_best.cpp");
    let mj_best_out = peers_dir.join("mujoco_best");
    let mut args = best_args;
    args.push(format!("-I{mujoco_include}"));
    args.push(mj_best_src.display().to_string());
    args.extend(["-o".to_string(), mj_best_out.display().to_string()]);
    args.push(mujoco_lib.join(&mujoco_lib_file).display().to_string());
    args.push(format!("-Wl,-rpath,{}", mujoco_lib.display()));
    compile_cached(&mj_best_src, &mj_best_out, &args)?;

    Ok(PeerSetup {
        pinocchio_bench: pin_out,
        mujoco_bench: mj_out,
        pinocchio_best: pin_best_out,
        mujoco_best: mj_best_out,
        versions,
        pinocchio_flags: pin_flags,
        pinocchio_best_flags: best_flags,
    })
}

/// `g++ args`, unless `out` was built from the same source with the same arguments.
fn compile_cached(src: &Path, out: &Path, args: &[String]) -> Result<(), String> {
    let stamp = out.with_extension("args");
    let mut source =
        std::fs::read(src).map_err(|e| format!("cannot read {}: {e}", src.display()))?;
    // The headers next to the source (peer_forms.hpp) count as the source too.
    let mut headers: Vec<PathBuf> = src
        .parent()
        .and_then(|d| std::fs::read_dir(d).ok())
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "hpp"))
        .collect();
    headers.sort();
    for h in headers {
        source.extend(std::fs::read(&h).map_err(|e| format!("cannot read {}: {e}", h.display()))?);
    }
    let key = format!("{}\n{}", args.join(" "), fnv1a(&source));
    if out.exists() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(key.as_str()) {
        return Ok(());
    }
    eprintln!(
        "compiling {} (minutes for the Pinocchio program)",
        src.display()
    );
    output_of(
        Command::new("g++").args(args),
        &format!("g++ {}", src.display()),
    )?;
    std::fs::write(&stamp, key).map_err(|e| format!("cannot write {}: {e}", stamp.display()))
}

/// FNV-1a hash of a file's bytes (to notice an edited source).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Exports one model, writes its benchmark state and runs both peers on it.
fn run_peers(
    root: &Path,
    bench_dir: &Path,
    nmsim: &Path,
    probe: &Path,
    setup: &PeerSetup,
    timing: &ModelcTiming,
) -> Peers {
    let dir = bench_dir.join("peers");
    let name = &timing.name;
    let state = dir.join(format!("{name}.state"));
    let prepared = output_of(Command::new(probe).arg(name).arg(&state), "probe").and_then(|_| {
        let mut files = Vec::new();
        for (format, ext) in [("urdf", "urdf"), ("mjcf", "xml")] {
            let file = dir.join(format!("{name}.{ext}"));
            output_of(
                Command::new(nmsim)
                    .args(["export", "--model", name, "--format", format, "--out"])
                    .arg(&file)
                    .arg("--models-dir")
                    .arg(root.join("models")),
                &format!("nmsim export --format {format}"),
            )?;
            files.push(file);
        }
        Ok(files)
    });
    let files = match prepared {
        Ok(f) => f,
        Err(e) => {
            return Peers {
                pinocchio: Some(Err(e.clone())),
                mujoco: Some(Err(e.clone())),
                ours: Some(Err(e)),
            }
        }
    };
    let g = timing.gravity;
    let run_pinocchio = || {
        output_of(
            Command::new(&setup.pinocchio_bench)
                .arg(&files[0])
                .args([g[0], g[1], g[2]].map(|x| format!("{x:e}")))
                .arg(&state),
            "pinocchio_bench",
        )
        .and_then(|out| {
            let kv = key_values(&out);
            Ok(PinTimes {
                aba: number(&kv, "aba_ns")?,
                crba: number(&kv, "crba_ns")?,
                rnea: number(&kv, "rnea_ns")?,
                check: check(&kv)?,
            })
        })
    };
    let run_mujoco = || {
        output_of(
            Command::new(&setup.mujoco_bench).arg(&files[1]).arg(&state),
            "mujoco_bench",
        )
        .and_then(|out| {
            let kv = key_values(&out);
            Ok(MjTimes {
                forward: number(&kv, "forward_ns")?,
                check: check(&kv)?,
            })
        })
    };
    let run_ours = || {
        output_of(Command::new(probe).args(["--time", name]), "probe --time").and_then(|out| {
            let kv = key_values(&out);
            Ok(OursTimed {
                mass_matrix: number(&kv, "mass_matrix_ns")?,
                forcing: number(&kv, "forcing_ns")?,
                forward_dynamics: number(&kv, "forward_dynamics_ns")?,
            })
        })
    };
    // Interleaved rounds, so that all three see the same load; keep each one's best round.
    let mut peers = Peers::default();
    for _ in 0..ROUNDS {
        let ours = run_ours();
        peers.ours = Some(match (peers.ours.take(), ours) {
            (Some(Ok(a)), Ok(b)) => Ok(OursTimed {
                mass_matrix: a.mass_matrix.min(b.mass_matrix),
                forcing: a.forcing.min(b.forcing),
                forward_dynamics: a.forward_dynamics.min(b.forward_dynamics),
            }),
            (Some(Err(e)), _) | (_, Err(e)) => Err(e),
            (None, b) => b,
        });
        let pin = run_pinocchio();
        peers.pinocchio = Some(match (peers.pinocchio.take(), pin) {
            (Some(Ok(a)), Ok(b)) => Ok(PinTimes {
                aba: a.aba.min(b.aba),
                crba: a.crba.min(b.crba),
                rnea: a.rnea.min(b.rnea),
                check: b.check,
            }),
            (Some(Err(e)), _) | (_, Err(e)) => Err(e),
            (None, b) => b,
        });
        let mj = run_mujoco();
        peers.mujoco = Some(match (peers.mujoco.take(), mj) {
            (Some(Ok(a)), Ok(b)) => Ok(MjTimes {
                forward: a.forward.min(b.forward),
                check: b.check,
            }),
            (Some(Err(e)), _) | (_, Err(e)) => Err(e),
            (None, b) => b,
        });
    }
    for (what, e) in [
        (
            "pinocchio",
            peers.pinocchio.as_ref().and_then(|r| r.as_ref().err()),
        ),
        (
            "mujoco",
            peers.mujoco.as_ref().and_then(|r| r.as_ref().err()),
        ),
        ("ours", peers.ours.as_ref().and_then(|r| r.as_ref().err())),
    ] {
        if let Some(e) = e {
            eprintln!("{name}: {what}: {e}");
        }
    }
    peers
}

/// `key value` lines of a peer program's output.
fn key_values(out: &str) -> BTreeMap<String, String> {
    out.lines()
        .filter_map(|l| l.split_once(' '))
        .map(|(k, v)| (k.to_string(), v.trim().to_string()))
        .collect()
}

fn number(kv: &BTreeMap<String, String>, key: &str) -> Result<f64, String> {
    kv.get(key)
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| format!("peer output has no number `{key}`"))
}

fn check(kv: &BTreeMap<String, String>) -> Result<Check, String> {
    Ok(Check {
        max_abs_diff: number(kv, "check_max_abs_diff")?,
        max_abs_udot: number(kv, "check_max_abs_udot")?,
    })
}

/// Clean build time of the `generated` crate alone, release then dev, in its own target
/// directory (dependencies built beforehand and kept).
fn build_time(root: &Path, bench_dir: &Path) -> Result<BuildTime, String> {
    let dir = bench_dir.join("build-target");
    let timed = |profile: &[&str]| -> Result<f64, String> {
        let build = |package: &str| {
            cargo(root)
                .args(["build", "-p", package, "--target-dir"])
                .arg(&dir)
                .args(profile)
                .status_ok(&format!("cargo build -p {package}"))
        };
        build("runtime")?;
        cargo(root)
            .args(["clean", "-p", "generated", "--target-dir"])
            .arg(&dir)
            .args(profile)
            .status_ok("cargo clean -p generated")?;
        let start = Instant::now();
        build("generated")?;
        Ok(start.elapsed().as_secs_f64())
    };
    let release_s = timed(&["--release"])?;
    let dev_s = timed(&[])?;
    Ok(BuildTime { release_s, dev_s })
}

/// CPU, cores, date, toolchains and load.
fn machine_info() -> Vec<(String, String)> {
    let run = |program: &str, args: &[&str]| -> String {
        Command::new(program)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_else(|| "unknown".to_string())
    };
    let lscpu = run("lscpu", &[]);
    let cpu_field = |key: &str| {
        lscpu
            .lines()
            .find_map(|l| l.strip_prefix(key).map(|v| v.trim().to_string()))
            .unwrap_or_else(|| "unknown".to_string())
    };
    let gxx = run("g++", &["--version"]);
    vec![
        ("date (UTC)".into(), run("date", &["-u", "+%Y-%m-%d %H:%M"])),
        ("CPU".into(), cpu_field("Model name:")),
        ("cores (nproc)".into(), run("nproc", &[])),
        ("kernel".into(), run("uname", &["-sr"])),
        ("rustc".into(), run("rustc", &["-V"])),
        (
            "g++".into(),
            gxx.lines().next().unwrap_or("unknown").to_string(),
        ),
        ("load average at start".into(), load_average()),
    ]
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".to_string())
}

/// A time in ns, with a precision that suits its size.
fn ns(x: f64) -> String {
    if x >= 100.0 {
        format!("{x:.0}")
    } else {
        format!("{x:.1}")
    }
}

fn ratio(a: f64, b: f64) -> String {
    format!("{:.2}", a / b)
}

/// The generated section of `BENCHMARKS.md`.
fn render(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{BEGIN}\n");
    let _ = writeln!(s, "## Run\n\n| | |\n|---|---|");
    for (k, v) in &r.machine {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    let _ = writeln!(s, "| load average at end | {} |", r.load_after);
    if let Some(Ok(p)) = &r.peer_setup {
        let _ = writeln!(s, "| peer wheels | {} |", p.versions);
        let _ = writeln!(s, "| Pinocchio program flags | `{}` |", p.pinocchio_flags);
        let _ = writeln!(
            s,
            "| own-joint-type programs' flags | `{}` |",
            p.pinocchio_best_flags
        );
    }
    s.push('\n');
    if let Some(stale) = &r.stale {
        let _ = writeln!(
            s,
            "**Generated code was stale relative to `models/` during this run** (benchmarked as \
             it was): {}\n",
            stale.lines().next().unwrap_or("")
        );
    }

    render_targets(&mut s, r);

    let _ = writeln!(
        s,
        "## Forward dynamics per model\n\n\
         ns per call. *criterion*: our criterion median at one fixed random state. *peer \
         method*: ours timed like the peers (median of 15 runs of about 50 ms, cycling over 32 \
         random states: q, u in [-1, 1], tau in [-10, 10]), in {ROUNDS} rounds interleaved with \
         the peers' programs, best round of each; the ratios use these, so that both sides of a \
         ratio ran within seconds of each other. `fd` = the generated fused `accelerations` through the `System` trait (M, F and the \
         unrolled tree-sparse LTDL solve in one pass, what the integrators call); `staged fd` = \
         `runtime::dynamics::forward_dynamics` (M and F kept, generic solve); `direct fd` = the \
         staged path from the module's fixed-array functions on the stack; `solve` = factor + solve \
         alone (from a copy of M). RNEA is at zero acceleration (the bias forces).\n"
    );
    for model in &r.generated_models {
        let get = |stage: &str| r.ours.get(&(model.clone(), stage.to_string())).copied();
        let n_q = r
            .modelc
            .iter()
            .find(|t| &t.name == model)
            .map_or(String::from("?"), |t| t.n_q.to_string());
        let _ = writeln!(s, "### {model} ({n_q} DOF)\n");
        let peers = r.peers.get(model);
        let ours = peers
            .and_then(|p| p.ours.as_ref())
            .and_then(|o| o.as_ref().ok());
        let pin = peers
            .and_then(|p| p.pinocchio.as_ref())
            .and_then(|o| o.as_ref().ok());
        let mj = peers
            .and_then(|p| p.mujoco.as_ref())
            .and_then(|o| o.as_ref().ok());
        let _ = writeln!(
            s,
            "| ours | criterion | peer method | peer | peer ns | ours / peer |\n\
             |---|---:|---:|---|---:|---:|"
        );
        let opt = |x: Option<f64>| x.map_or(String::from("—"), ns);
        let mut row = |label: &str, stage: &str, timed: Option<f64>, peer: Option<(&str, f64)>| {
            let (peer_name, peer_ns, r) = match (peer, timed) {
                (Some((p, x)), Some(t)) => (p.to_string(), ns(x), ratio(t, x)),
                (Some((p, x)), None) => (p.to_string(), ns(x), String::from("—")),
                _ => (String::new(), String::new(), String::new()),
            };
            let _ = writeln!(
                s,
                "| {label} | {} | {} | {peer_name} | {peer_ns} | {r} |",
                opt(get(stage)),
                opt(timed)
            );
        };
        row(
            "mass matrix M",
            "mass_matrix",
            ours.map(|o| o.mass_matrix),
            pin.map(|p| ("Pinocchio CRBA", p.crba)),
        );
        row(
            "forcing F",
            "forcing",
            ours.map(|o| o.forcing),
            pin.map(|p| ("Pinocchio RNEA", p.rnea)),
        );
        row(
            "fd",
            "forward_dynamics",
            ours.map(|o| o.forward_dynamics),
            pin.map(|p| ("Pinocchio ABA", p.aba)),
        );
        row(
            "fd",
            "forward_dynamics",
            ours.map(|o| o.forward_dynamics),
            mj.map(|m| ("MuJoCo mj_forward", m.forward)),
        );
        row("staged fd", "staged_forward_dynamics", None, None);
        row("direct fd", "direct_forward_dynamics", None, None);
        row("solve", "solve", None, None);
        s.push('\n');
        let mut notes = Vec::new();
        if let Some(p) = pin {
            notes.push(format!(
                "Pinocchio's ABA at our state: {}.",
                p.check.describe()
            ));
        }
        if let Some(m) = mj {
            notes.push(format!(
                "MuJoCo's qacc at our state: {}.",
                m.check.describe()
            ));
        }
        let errors = [
            (
                "Pinocchio",
                peers.and_then(|p| p.pinocchio.as_ref()?.as_ref().err()),
            ),
            (
                "MuJoCo",
                peers.and_then(|p| p.mujoco.as_ref()?.as_ref().err()),
            ),
            (
                "Ours with the peer method",
                peers.and_then(|p| p.ours.as_ref()?.as_ref().err()),
            ),
        ];
        for (peer, e) in errors {
            if let Some(e) = e {
                notes.push(format!("{peer} failed: `{}`", first_line(e)));
            }
        }
        if !notes.is_empty() {
            let _ = writeln!(s, "{}\n", notes.join(" "));
        }
    }
    if let Some(Err(e)) = &r.peer_setup {
        let _ = writeln!(s, "Peers not run: `{}`\n", first_line(e));
    }

    let _ = writeln!(
        s,
        "## modelc per model\n\n\
         Release build of `modelc`, wall time, best of the runs shown. `compile` is \
         `modelc::compile` (everything); the stages are timed separately: parse (TOML, \
         validation, lowering to the tree and the force elements), Kane derivation (with the \
         force elements), emission (prettyplease formatting included); their sum should be close to `compile`. Lines, \
         bytes and operations of the generated module.\n\n\
         | model | DOF | compile (s) | parse | derive | emit | sum | runs | lines | bytes | operations |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for t in &r.modelc {
        let _ = writeln!(
            s,
            "| {} (`{}`) | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} |",
            t.name,
            t.source_file,
            t.n_q,
            t.compile_s,
            t.parse_s,
            t.derive_s,
            t.emit_s,
            t.parse_s + t.derive_s + t.emit_s,
            t.runs,
            t.lines,
            t.bytes,
            t.operations
        );
    }
    s.push('\n');

    let _ = writeln!(
        s,
        "## Trunk kinematics: frames fitted per second\n\n\
         Warm-started per-frame Levenberg–Marquardt on 100 frames of the deformable synthetic \
         trunk (70 markers, 1 mm noise), criterion median (`trunk/benches/fit.rs`).\n\n\
         | model | frames/s |\n|---|---:|"
    );
    for (model, rate) in &r.trunk_fit {
        let _ = writeln!(s, "| {model} | {rate:.0} |");
    }
    if r.trunk_fit.is_empty() {
        let _ = writeln!(s, "| (not measured) | |");
    }
    s.push('\n');

    let _ = writeln!(s, "## Build time of `generated/`\n");
    match &r.build {
        Some(Ok(b)) => {
            let _ = writeln!(
                s,
                "Clean build of the `generated` crate alone (its dependency `runtime` already \
                 built), own target directory: release {:.1} s, dev (the test profile: \
                 opt-level 1, no debug info) {:.1} s.\n",
                b.release_s, b.dev_s
            );
        }
        Some(Err(e)) => {
            let _ = writeln!(s, "Failed: `{}`\n", first_line(e));
        }
        None => {
            let _ = writeln!(s, "Not measured in this run (`--no-build-time`).\n");
        }
    }
    let _ = writeln!(s, "{END}");
    s
}

/// The targets, judged on the skeleton (or the chain while it is not generated).
fn render_targets(s: &mut String, r: &Report) {
    let model = if r.generated_models.iter().any(|m| m == TARGET_MODEL) {
        TARGET_MODEL
    } else {
        FALLBACK_MODEL
    };
    let _ = writeln!(s, "## Targets\n");
    if model != TARGET_MODEL {
        let _ = writeln!(
            s,
            "`{TARGET_MODEL}` is not among the generated models in this run: judged on \
             `{FALLBACK_MODEL}` instead.\n"
        );
    }
    let _ = writeln!(s, "| target | measured | result |\n|---|---|---|");
    let pass = |ok: bool| if ok { "PASS" } else { "FAIL" };
    match r.modelc.iter().find(|t| t.name == model) {
        Some(t) => {
            let _ = writeln!(
                s,
                "| modelc compiles `{model}` in under 1 s | {:.3} s | {} |",
                t.compile_s,
                pass(t.compile_s < 1.0)
            );
        }
        None => {
            let _ = writeln!(
                s,
                "| modelc compiles `{model}` in under 1 s | not measured | — |"
            );
        }
    }
    let peers = r.peers.get(model);
    let ours = peers
        .and_then(|p| p.ours.as_ref())
        .and_then(|o| o.as_ref().ok());
    let aba = peers
        .and_then(|p| p.pinocchio.as_ref())
        .and_then(|p| p.as_ref().ok());
    let criterion = r
        .ours
        .get(&(model.to_string(), "forward_dynamics".to_string()));
    match (ours, aba) {
        (Some(o), Some(p)) => {
            let fd = o.forward_dynamics;
            let also = criterion.map_or(String::new(), |c| {
                format!(" (criterion's {} ns: {})", ns(*c), ratio(*c, p.aba))
            });
            let _ = writeln!(
                s,
                "| generated `{model}` forward dynamics ≤ 0.5 × Pinocchio ABA | \
                 {} ns / {} ns = {}{also} | {} |",
                ns(fd),
                ns(p.aba),
                ratio(fd, p.aba),
                pass(fd / p.aba <= 0.5)
            );
        }
        _ => {
            let _ = writeln!(
                s,
                "| generated `{model}` forward dynamics ≤ 0.5 × Pinocchio ABA | not measured | — |"
            );
        }
    }
    s.push('\n');
}

fn first_line(e: &str) -> String {
    e.lines()
        .next()
        .unwrap_or("")
        .replace('`', "'")
        .chars()
        .take(300)
        .collect()
}

/// `old` with its generated section replaced by `section` (appended when it has none).
/// The musculoskeletal section, with its own markers (so `--only-msk` can rewrite it alone).
fn render_msk(
    machine: &[(String, String)],
    msk: Option<&Result<MskTiming, String>>,
    load_after: &str,
) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "{MSK_BEGIN}");
    let load = machine
        .iter()
        .find(|(k, _)| k.starts_with("load"))
        .map(|(_, v)| v.as_str())
        .unwrap_or("?");
    let _ = writeln!(s, "Load average at start {load}, after {load_after}.\n");
    let _ = writeln!(
        s,
        "## Musculoskeletal model: {MSK_MODEL}, {MSK_DURATION} s simulation\n\n\
         Ours (criterion, `benches/benches/musculoskeletal.rs`; each figure the best median of \
         {MSK_ROUNDS} runs): the full state derivative \
         `[q, u, activation, L_CE]` (24 + 24 + 90 + 90) at a state 0.1 s into the simulation, \
         and the 1.68 s simulation of `nmsim simulate --model {MSK_MODEL} --constant-stim \
         {MSK_STIM}` from standing (ground contact, passive moments), outputs every 2 ms kept \
         in memory. OpenSim 4.6: the exported `.osim` (Millard muscles, no contact, excitation \
         {MSK_STIM}, Runge-Kutta-Merson at accuracy 1e-3), integration wall time, recording \
         every step.\n"
    );
    match msk {
        Some(Ok(m)) => {
            let o = &m.opensim;
            let ratio = |ours: f64| o.seconds / ours;
            let real_time = |ours: f64| MSK_DURATION / ours;
            let _ = writeln!(
                s,
                "Full state derivative: {:.2} µs (target: under 10 µs).\n\n\
                 | 1.68 s simulation | wall time (s) | OpenSim / ours |\n|---|---:|---:|\n\
                 | ours, Rosenbrock-W, default tolerance (rtol 1e-4, atol 1e-6) | {:.3} | {:.0} |\n\
                 | ours, Rosenbrock-W, rtol 1e-3, atol 1e-5 (OpenSim's accuracy) | {:.3} | {:.0} |\n\
                 | ours, the same with one W for 4 steps (`jacobian_reuse = 4`) | {:.4} | {:.0} |\n\
                 | ours, Rosenbrock-W, rtol 1e-6, atol 1e-8 | {:.3} | {:.0} |\n\
                 | ours, Dormand-Prince, default tolerance | {:.3} | {:.1} |\n\
                 | ours, `nmsim simulate` with its .sto/CSV/PNG output | {:.3} | {:.0} |\n\
                 | OpenSim 4.6, accuracy 1e-3 ({} steps) | {:.2} | 1 |\n\n\
                 Real time over wall time: {:.1}× at the default tolerance, {:.1}× at rtol 1e-3, \
                 {:.1}× with the kept W (target ≥ 50×). \
                 CLI run: `{}`. Target: at least 100 times faster than OpenSim.\n",
                m.derivative_ns * 1e-3,
                m.simulation_default_s,
                ratio(m.simulation_default_s),
                m.simulation_1e3_s,
                ratio(m.simulation_1e3_s),
                m.simulation_1e3_reuse_s,
                ratio(m.simulation_1e3_reuse_s),
                m.simulation_1e6_s,
                ratio(m.simulation_1e6_s),
                m.simulation_dopri5_s,
                ratio(m.simulation_dopri5_s),
                m.cli_s,
                ratio(m.cli_s),
                o.steps,
                o.seconds,
                real_time(m.simulation_default_s),
                real_time(m.simulation_1e3_s),
                real_time(m.simulation_1e3_reuse_s),
                m.cli_summary.trim()
            );
        }
        Some(Err(e)) => {
            let _ = writeln!(s, "Failed: `{}`\n", first_line(e));
        }
        None => {
            let _ = writeln!(
                s,
                "Not measured in this run (no peers or no `{MSK_MODEL}`).\n"
            );
        }
    }

    let _ = writeln!(s, "{MSK_END}");
    s
}

/// `old` with the block from the marker starting like `begin` (up to its first space) to
/// `end` replaced by `section`, or `section` appended.
fn splice_block(old: Option<&str>, begin: &str, end: &str, section: &str) -> String {
    let old = old.unwrap_or(
        "# Benchmarks\n\nWritten by `cargo xtask bench` (see `xtask/src/bench.rs`).\n\n",
    );
    let begin_prefix = begin.split(' ').take(2).collect::<Vec<_>>().join(" ");
    match (old.find(&begin_prefix), old.find(end)) {
        (Some(b), Some(e)) if e > b => {
            format!(
                "{}{}{}",
                &old[..b],
                section,
                // The section ends with its own newline: drop the marker's, keep what follows
                // (a blank line before the next heading stays).
                {
                    let rest = &old[e + end.len()..];
                    rest.strip_prefix('\n').unwrap_or(rest)
                }
            )
        }
        _ => format!("{}\n\n{}", old.trim_end(), section),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splice_replaces_only_the_generated_section() {
        let old = format!("# B\n\nprose\n\n{BEGIN}\nold table\n{END}\n\nafter\n");
        let new = splice_block(Some(&old), BEGIN, END, &format!("{BEGIN}\nnew\n{END}\n"));
        assert_eq!(
            new,
            format!("# B\n\nprose\n\n{BEGIN}\nnew\n{END}\n\nafter\n")
        );
        let fresh = splice_block(None, BEGIN, END, &format!("{BEGIN}\nx\n{END}\n"));
        assert!(fresh.starts_with("# Benchmarks"));
        assert!(fresh.contains("\nx\n"));
        // The musculoskeletal block is appended once, then replaced in place, and leaves the
        // main block alone.
        let msk = |body: &str| format!("{MSK_BEGIN}\n{body}\n{MSK_END}\n");
        let with_msk = splice_block(Some(&new), MSK_BEGIN, MSK_END, &msk("m1"));
        let again = splice_block(Some(&with_msk), MSK_BEGIN, MSK_END, &msk("m2"));
        assert!(again.contains("\nnew\n") && again.contains("\nm2\n") && !again.contains("m1"));
        assert_eq!(again.matches("bench-msk:begin").count(), 1);
    }

    #[test]
    fn peer_output_parsing() {
        let kv =
            key_values("nq 24\naba_ns 3400.5\ncheck_max_abs_diff 1e-12\ncheck_max_abs_udot 3\n");
        assert_eq!(number(&kv, "aba_ns").unwrap(), 3400.5);
        assert!(number(&kv, "crba_ns").is_err());
        assert!(check(&kv).unwrap().agrees());
        let bad = key_values("check_max_abs_diff 0.1\ncheck_max_abs_udot 3\n");
        assert!(!check(&bad).unwrap().agrees());
    }
}
