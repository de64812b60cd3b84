//! `nmsim optimize CONFIG [--resume]`: the walking optimisation (thesis chapter 6). The run
//! configuration ([`crate::walking::config`], `docs/optimize.md`) names the model, the
//! stimulation parametrisation, the optimiser and its seed; the problem is
//! [`crate::walking::problem::WalkingProblem`]; the generation loop, checkpoints and resume are
//! [`optimize::driver`].
//!
//! Files in the run folder, all rewritten after every batch (so a killed run leaves them
//! whole and `--resume` continues it exactly): `checkpoint.json`, `history.csv`, `best.json`
//! (the driver's), `best_stimulation.csv` (the best candidate as a stimulation file that
//! `nmsim simulate --stim` and `nmsim objective --stim` read), `convergence.png`; once, at the
//! start: `config.toml` (a copy; resume refuses a changed configuration) and
//! `start_stimulation.csv` (the starting guess).
//!
//! The evaluator is chosen in one place, [`batch_evaluator`]: the rest of the command sees
//! only [`BatchEvaluator`].

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use optimize::driver::{write_atomically, GenerationReport, RunSettings};
use optimize::{BatchEvaluator, Bremermann, Cmaes, Compass, Optimizer, Problem, RayonEvaluator};

use crate::walking::config::{read_config, OptimizerConfig, RunConfig, StartGuess};
use crate::walking::convergence_plot;
use crate::walking::parametrisation::Parametrisation;
use crate::walking::problem::{WalkingProblem, TERM_NAMES};
use crate::walking::start_guess::{emg_guess, EmgGuessSettings};

/// Arguments of `nmsim optimize`.
#[derive(Debug, clap::Args)]
pub struct OptimizeArgs {
    /// Run configuration (TOML; docs/optimize.md).
    pub config: PathBuf,
    /// Continue the run in the run folder from its checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Evaluator threads (0: one per core) [default: the configuration's `threads`].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Stop after this many evaluations in total [default: the configuration's].
    #[arg(long)]
    pub max_evaluations: Option<u64>,
    /// Stop after this many optimiser iterations in total (CMA-ES generations, Bremermann line
    /// searches) [default: the configuration's].
    #[arg(long)]
    pub max_iterations: Option<u64>,
    /// Stop after this many seconds of wall time (resume to continue).
    #[arg(long)]
    pub max_time: Option<f64>,
    /// Run folder [default: the configuration's `out_dir`].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

/// The MPI job this process is a rank of (feature `mpi`; docs/cluster.md).
#[cfg(feature = "mpi")]
pub use optimize::mpi::Cluster;
/// Without the `mpi` feature there is no MPI job (this type has no values).
#[cfg(not(feature = "mpi"))]
pub enum Cluster {}

/// The one place the evaluator is chosen: a rayon pool of `threads` workers (0: one per
/// core), or, in an MPI job, rank 0's evaluator over every rank (each with `threads`), whose
/// workers must have read a configuration with the same `fingerprint`.
pub fn batch_evaluator<'p, P: Problem>(
    problem: &'p P,
    threads: usize,
    cluster: Option<(&'p Cluster, u64)>,
) -> anyhow::Result<(Box<dyn BatchEvaluator + 'p>, String)> {
    if let Some((cluster, fingerprint)) = cluster {
        #[cfg(feature = "mpi")]
        {
            let mpi = cluster.evaluator(problem, threads, fingerprint)?;
            let ranks = mpi.ranks();
            let all: usize = ranks.iter().map(|r| r.threads).sum();
            for r in &ranks {
                eprintln!(
                    "rank {}: pid {} on {}, {} threads",
                    r.rank, r.pid, r.host, r.threads
                );
            }
            let name = format!("MPI, {} ranks, {all} threads", ranks.len());
            return Ok((Box::new(mpi), name));
        }
        #[cfg(not(feature = "mpi"))]
        {
            let _ = fingerprint;
            match *cluster {}
        }
    }
    let rayon =
        RayonEvaluator::new(problem, threads).context("cannot start the evaluator threads")?;
    let name = format!("rayon, {} threads", rayon.threads());
    Ok((Box::new(rayon), name))
}

/// The starting point of a new run.
pub fn start_point(
    config: &RunConfig,
    param: &Parametrisation,
) -> anyhow::Result<(Vec<f64>, Vec<String>)> {
    let missing = [0.0, param.period, 0.0];
    match &config.start {
        StartGuess::Middle => {
            let (lo, hi) = param.bounds();
            let x: Vec<f64> = lo.iter().zip(hi).map(|(a, b)| 0.5 * (a + b)).collect();
            Ok((
                param.rounded(&x),
                vec!["start: the middle of every range".into()],
            ))
        }
        StartGuess::File(path) => {
            let text = std::fs::read_to_string(path).with_context(|| {
                format!("cannot read the start stimulation `{}`", path.display())
            })?;
            let name = path.display().to_string();
            let table = runtime::stimulation::parse_table(&text, &name, param.period, 0.0)?;
            let x = param
                .encode(&table, missing, &name)
                .map_err(anyhow::Error::msg)?;
            Ok((
                x,
                vec![format!("start: `{name}` (muscles it does not list: none)")],
            ))
        }
        StartGuess::Emg {
            data_dir,
            scale,
            threshold,
            default_amplitude,
        } => {
            let settings = EmgGuessSettings {
                scale: *scale,
                threshold: *threshold,
                default_amplitude: *default_amplitude,
            };
            let (table, notes) = emg_guess(param, data_dir, &settings)?;
            let x = param
                .encode(&table, missing, "EMG start guess")
                .map_err(anyhow::Error::msg)?;
            Ok((x, notes))
        }
    }
}

/// `nmsim optimize`. Started by an MPI launcher (feature `mpi`), rank 0 runs the optimisation
/// below and the other ranks serve it ([`serve`]); an error on any rank ends the whole job.
pub fn run(args: &OptimizeArgs, out: &mut dyn std::io::Write) -> anyhow::Result<()> {
    #[cfg(feature = "mpi")]
    if optimize::mpi::supervisor::launcher_rank().is_some() {
        let cluster = Cluster::init()?;
        let result = if cluster.is_root() {
            run_on(args, out, Some(&cluster))
        } else {
            serve(args, &cluster)
        };
        if let Err(e) = result {
            cluster.abort(&format!("error: {e:#}"), 1);
        }
        return Ok(());
    }
    run_on(args, out, None)
}

/// A worker rank: the same problem from the same configuration, evaluating what rank 0 hands
/// out until it is done. Writes nothing.
#[cfg(feature = "mpi")]
fn serve(args: &OptimizeArgs, cluster: &Cluster) -> anyhow::Result<()> {
    let config = read_config(&args.config)?;
    let config_text = std::fs::read_to_string(&args.config)
        .with_context(|| format!("cannot read `{}`", args.config.display()))?;
    let problem = WalkingProblem::new(&config)?;
    let threads = args.threads.unwrap_or(config.threads);
    let fingerprint = optimize::fingerprint(config_text.as_bytes());
    cluster.serve(&problem, threads, fingerprint)?;
    Ok(())
}

/// The optimisation on this process's threads, or as rank 0 of `cluster`.
fn run_on(
    args: &OptimizeArgs,
    out: &mut dyn std::io::Write,
    cluster: Option<&Cluster>,
) -> anyhow::Result<()> {
    let config = read_config(&args.config)?;
    let dir = args.out.clone().unwrap_or_else(|| config.out_dir.clone());
    let config_text = std::fs::read_to_string(&args.config)
        .with_context(|| format!("cannot read `{}`", args.config.display()))?;
    let copy = dir.join("config.toml");
    if args.resume {
        let kept = std::fs::read_to_string(&copy).with_context(|| {
            format!(
                "cannot resume: no `{}` (is this a run folder?)",
                copy.display()
            )
        })?;
        if kept != config_text {
            anyhow::bail!(
                "cannot resume: `{}` differs from the configuration the run started with (`{}`); a resumed run must use the same one",
                args.config.display(),
                copy.display()
            );
        }
    } else if dir.join("checkpoint.json").exists() {
        anyhow::bail!(
            "`{}` already holds a run; resume it with --resume, or choose another folder (--out or `out_dir`)",
            dir.display()
        );
    }
    let problem = WalkingProblem::new(&config)?;
    let threads = args.threads.unwrap_or(config.threads);
    let fingerprint = optimize::fingerprint(config_text.as_bytes());
    let (evaluator, evaluator_name) =
        batch_evaluator(&problem, threads, cluster.map(|c| (c, fingerprint)))?;
    let settings = RunSettings {
        max_iterations: args.max_iterations.or(config.max_iterations),
        max_evaluations: args.max_evaluations.or(config.max_evaluations),
        max_wall_time: args.max_time.map(Duration::from_secs_f64),
        skip_fsync: false,
    };
    writeln!(
        out,
        "nmsim optimize: {} ({} parameters, {:?}), {}, seed {}, evaluator {evaluator_name}\n  initial state: {}\n  target: {}\n  run folder: {}",
        config.model,
        problem.param.dimension(),
        config.form,
        match &config.optimizer {
            OptimizerConfig::Cmaes(_) => "CMA-ES",
            OptimizerConfig::Bremermann(_) => "Bremermann",
            OptimizerConfig::Compass(_) => "compass search",
        },
        config.seed,
        problem.sources[0],
        problem.sources[1],
        dir.display()
    )?;
    let x0 = if args.resume {
        None
    } else {
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create the run folder `{}`", dir.display()))?;
        write_atomically(&copy, config_text.as_bytes())?;
        let (x0, notes) = start_point(&config, &problem.param)?;
        let text = problem.param.file_text(&x0, &notes);
        write_atomically(&dir.join("start_stimulation.csv"), text.as_bytes())?;
        Some(x0)
    };
    let bounds = problem.bounds().clone();
    let summary = match &config.optimizer {
        OptimizerConfig::Cmaes(s) => {
            let make = |x0: &[f64]| {
                Cmaes::new(s.clone(), bounds.clone(), x0, config.seed).map_err(anyhow::Error::msg)
            };
            drive(
                x0.as_deref().map(make).transpose()?,
                &*evaluator,
                &problem,
                &config,
                &dir,
                &settings,
                args.no_progress,
            )?
        }
        OptimizerConfig::Bremermann(s) => {
            let make = |x0: &[f64]| {
                Bremermann::new(s.clone(), bounds.clone(), x0, config.seed)
                    .map_err(anyhow::Error::msg)
            };
            drive(
                x0.as_deref().map(make).transpose()?,
                &*evaluator,
                &problem,
                &config,
                &dir,
                &settings,
                args.no_progress,
            )?
        }
        OptimizerConfig::Compass(s) => {
            let make = |x0: &[f64]| {
                Compass::new(s.clone(), bounds.clone(), x0).map_err(anyhow::Error::msg)
            };
            drive(
                x0.as_deref().map(make).transpose()?,
                &*evaluator,
                &problem,
                &config,
                &dir,
                &settings,
                args.no_progress,
            )?
        }
    };
    let rate = summary.evaluations_here as f64 / summary.wall_time.as_secs_f64().max(1e-9);
    writeln!(
        out,
        "stopped: {}\n  {} iterations, {} evaluations ({} here in {:.1} s, {rate:.2} simulations/s)",
        summary.stop,
        summary.iterations,
        summary.evaluations,
        summary.evaluations_here,
        summary.wall_time.as_secs_f64()
    )?;
    if let Some(b) = &summary.best {
        writeln!(
            out,
            "  best objective {:.4} (evaluation {})",
            b.value, b.evaluation
        )?;
        for (n, v) in b.term_names.iter().zip(&b.terms) {
            writeln!(out, "    {n} = {v:.4}")?;
        }
    }
    writeln!(
        out,
        "  files: {}/{{history.csv, checkpoint.json, best.json, best_stimulation.csv, convergence.png}}",
        dir.display()
    )?;
    if let Some(line) = evaluator.statistics() {
        writeln!(out, "  {line}")?;
    }
    Ok(())
}

/// Runs (or with `fresh = None` resumes) the optimiser, writing the best stimulation file and
/// the plot after every batch.
fn drive<O: Optimizer>(
    fresh: Option<O>,
    evaluator: &dyn BatchEvaluator,
    problem: &WalkingProblem,
    config: &RunConfig,
    dir: &Path,
    settings: &RunSettings,
    no_progress: bool,
) -> anyhow::Result<optimize::RunSummary> {
    let evaluations_before = if fresh.is_none() {
        optimize::read_checkpoint::<O>(dir)?.evaluations
    } else {
        0
    };
    let bar = if no_progress {
        indicatif::ProgressBar::hidden()
    } else {
        match settings.max_evaluations {
            Some(n) => indicatif::ProgressBar::new(n),
            None => indicatif::ProgressBar::new_spinner(),
        }
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "[{elapsed_precise}] {bar:30} {pos}/{len} evaluations  {msg}",
        )
        .expect("valid template"),
    );
    bar.set_position(evaluations_before);
    let started = Instant::now();
    let mut last_best = None;
    let mut failure: Option<anyhow::Error> = None;
    let best_file = dir.join("best_stimulation.csv");
    let plot = dir.join("convergence.png");
    let history = dir.join("history.csv");
    let mut observer = |r: &GenerationReport| {
        let here = r.evaluations - evaluations_before;
        let rate = here as f64 / started.elapsed().as_secs_f64().max(1e-9);
        let mut msg = format!("gen {} | {rate:.1} sims/s", r.iteration);
        if let Some(b) = r.best {
            let t = |name: &str| {
                TERM_NAMES
                    .iter()
                    .position(|n| *n == name)
                    .and_then(|i| b.terms.get(i).copied())
                    .unwrap_or(f64::NAN)
            };
            msg.push_str(&format!(
                " | best J {:.3}: RMS_ang {:.2}°, WBE {:.2} J/(kg·m), head acc {:.2} m/s², head ang {:.2}°, steps {}, fall {:.2} s",
                b.value,
                t("rms_ang_deg"),
                t("energy_gross_j_per_kg_m"),
                t("rss_head_acc_m_s2"),
                t("head_ang_disp_deg"),
                t("n_steps"),
                t("fall_time_s"),
            ));
            if last_best != Some(b.evaluation) {
                last_best = Some(b.evaluation);
                let text = problem.param.file_text(
                    &b.x,
                    &[format!(
                        "best of `{}` after {} evaluations: objective {} (evaluation {})",
                        config.file.display(),
                        r.evaluations,
                        b.value,
                        b.evaluation
                    )],
                );
                if let Err(e) = write_atomically(&best_file, text.as_bytes()) {
                    failure.get_or_insert(e.into());
                }
            }
        }
        if let Err(e) = convergence_plot::draw(&history, &plot, config.weights) {
            failure.get_or_insert(e);
        }
        bar.set_position(r.evaluations);
        bar.set_message(msg);
    };
    let summary = match fresh {
        Some(o) => optimize::run(
            o,
            problem.term_names(),
            evaluator,
            dir,
            settings,
            &mut observer,
        )?,
        None => optimize::resume::<O, _>(evaluator, dir, settings, &mut observer)?,
    };
    bar.finish_and_clear();
    if let Some(e) = failure {
        return Err(e);
    }
    convergence_plot::draw(&history, &plot, config.weights)?;
    Ok(summary)
}
