//! `nmsim walk`: simulate a walking result (by default the bundled optimised stimulation,
//! [`crate::walking::bundled::BUNDLED_WALK`]) and write its motion, forces, activations,
//! figures and summary ([`crate::walking`]). Only parsing and formatting here.

use super::simulate::step_leaders_line;
use crate::walking::analysis::emg::{EmgSource, RajagopalEmg};
use crate::walking::analysis::{self, AnalysisWindow, GaitEvents};
use crate::walking::bundled::BUNDLED_WALK;
use crate::walking::record::gait2392_folder;
use crate::walking::{result_files, simulate_walk, summary, WalkInputs, WalkSettings};
use anyhow::Context;
use measured_motion::walking::THESIS_SPEED;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `nmsim walk`.
#[derive(Debug, clap::Args)]
pub struct WalkArgs {
    /// Output directory (created if missing).
    #[arg(long, default_value = "out/walk")]
    pub out: PathBuf,
    #[command(flatten)]
    pub source: WalkSource,
    /// Instead of walking: write what the walk takes from the Gait2392 trial (initial state,
    /// target, reference cycle) to this file, the trial bundle a walk falls back on where
    /// the shared data folder is missing (`optimizations/trial-gait2392-MODEL.json`).
    #[arg(long)]
    pub write_trial_bundle: Option<PathBuf>,
}

/// Which walk to simulate: the flags `nmsim walk` and `nmsim static-opt` share.
#[derive(Debug, Clone, clap::Args)]
pub struct WalkSource {
    /// Stimulation file instead of the bundled optimised one.
    #[arg(long)]
    pub stim: Option<PathBuf>,
    /// An optimisation run's configuration (`docs/optimize.md`): the model, initial state,
    /// simulation and objective settings; with --stim the thesis's settings when absent, else
    /// the bundled run's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The shared validation data folder (the Gait2392 trial, the normative curves, the EMG).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Directory of the model files.
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
}

/// The walk's inputs from the flags.
pub fn inputs(args: &WalkSource) -> anyhow::Result<WalkInputs> {
    let (stimulation, config_path) = match &args.stim {
        Some(stim) => (stim.clone(), args.config.clone()),
        None => {
            let (stim, config) = BUNDLED_WALK.paths()?;
            (stim, Some(args.config.clone().unwrap_or(config)))
        }
    };
    let data = args
        .data
        .clone()
        .unwrap_or_else(crate::models::default_data_dir);
    let data = std::fs::canonicalize(&data).unwrap_or(data);
    let (config, config_source) = match &config_path {
        Some(path) => (WalkSettings::read(path)?, format!("`{}`", path.display())),
        None => (
            WalkSettings::thesis(&gait2392_folder(&data)),
            "defaults (the thesis's: kudo2seg from the Gait2392 trial, 1.68 s, three steps, 1.12 s stride, left mirrors right)"
                .to_string(),
        ),
    };
    Ok(WalkInputs {
        stimulation,
        config,
        config_source,
        data,
        models_dir: args.models_dir.clone(),
    })
}

/// `nmsim walk`, with the Rajagopal trial's EMG for the activation timing figure.
pub fn run(args: &WalkArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    run_with(args, out, Some(&RajagopalEmg))
}

/// `nmsim walk` with the measured EMG envelopes of `emg` for the activation timing figure
/// (`emg_timing.png`; without a source, or when the source fails, the figure is skipped and
/// the output says why).
pub fn run_with(
    args: &WalkArgs,
    out: &mut dyn Write,
    emg: Option<&dyn EmgSource>,
) -> anyhow::Result<()> {
    let inputs = inputs(&args.source)?;
    if let Some(path) = &args.write_trial_bundle {
        let folder = inputs
            .config
            .gait2392
            .clone()
            .unwrap_or_else(|| gait2392_folder(&inputs.data));
        let bundle = crate::walking::record::derive_trial_bundle(
            &inputs.config,
            &folder,
            inputs.models_dir.as_deref(),
        )?;
        std::fs::write(path, bundle.to_json())
            .with_context(|| format!("cannot write `{}`", path.display()))?;
        writeln!(
            out,
            "wrote the trial bundle of `{}` ({} steps) from `{}` to {}",
            bundle.model,
            bundle.steps,
            folder.display(),
            path.display()
        )?;
        return Ok(());
    }
    let started = std::time::Instant::now();
    let rec = simulate_walk(&inputs)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the directory `{}`", args.out.display()))?;
    result_files::write_row_files(&rec, &args.out)?;
    let events = GaitEvents::of(&rec);
    let window = AnalysisWindow::of(&rec);
    let trunk = analysis::trunk_joints::analyse(&rec, &window)?;
    let trial_trunk = analysis::trunk_joints::trial_reference(&rec, &window)?;
    analysis::trunk_joints::draw(&trunk, Some(&trial_trunk), &window, &args.out)?;
    let normative = analysis::joint_angles::Normative::read(&inputs.data, &rec, THESIS_SPEED);
    if let Err(e) = &normative {
        writeln!(out, "normative data not used: {e:#}")?;
    }
    let normative = normative.ok();
    let angles = analysis::joint_angles::compare(&rec, &window, normative.as_ref())?;
    analysis::joint_angles::draw(&angles, normative.as_ref(), &window, &args.out)?;
    let emg_source = match emg.map(|source| source.envelopes(&inputs.data)) {
        Some(Ok(measured)) => {
            let curves = analysis::emg::compare(&rec, &window, &measured)?;
            analysis::emg::draw(&curves, &measured, &window, &args.out)?;
            measured.source
        }
        Some(Err(e)) => {
            writeln!(out, "EMG timing figure not drawn: {e:#}")?;
            format!("not drawn: {e:#}")
        }
        None => {
            writeln!(out, "EMG timing figure not drawn: no measured EMG given")?;
            "not drawn: no measured EMG given".to_string()
        }
    };
    let muscles = analysis::trunk_muscles::curves(&rec, &window);
    analysis::trunk_muscles::draw(&muscles, &window, &args.out)?;
    let ending = match &rec.terms.fall {
        Some(f) => format!(
            "{} steps completed; FELL at {:.3} s ({})",
            rec.terms.steps_completed, f.t, f.reason
        ),
        None => format!(
            "{} steps completed, no fall, to {:.3} s",
            rec.terms.steps_completed,
            rec.times.last().copied().unwrap_or(0.0)
        ),
    };
    analysis::stick_figure::draw(&rec, &ending, &args.out)?;
    if let Some(e) = &rec.terms.final_angle_error_deg {
        let note = format!(
            "posture at the window's end, t = {:.3} s ({} steps completed), against the target at its end",
            rec.terms.t_end, rec.terms.steps_completed
        );
        analysis::posture_error::draw(&analysis::posture_error::angle_errors(e), &note, &args.out)?;
    }
    let energy = analysis::muscle_energy::breakdown(&rec);
    if let Some(b) = &energy {
        analysis::muscle_energy::draw(b, 30, &args.out)?;
    }
    let mut summary = summary::summary(&rec, &events, &window);
    if let Some(b) = &energy {
        summary["energy_by_muscle"] = b.to_json();
    }
    summary["analysis"] = summary::analysis_summary(&trunk, normative.as_ref(), Some(&emg_source));
    let path = args.out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    let opt = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.3}"));
    writeln!(
        out,
        "{}: {} steps, RMS_ang {} deg, energy {} J/(kg m) gross ({} net), objective {:.3}{}",
        rec.sys.name(),
        rec.terms.steps_completed,
        opt(rec.terms.rms_ang_deg),
        opt(rec.terms.energy_gross_per_metre),
        opt(rec.terms.energy_net_per_metre),
        rec.terms.objective,
        match &rec.terms.fall {
            Some(f) => format!("; FELL at {:.3} s ({})", f.t, f.reason),
            None => String::new(),
        }
    )?;
    writeln!(out, "analysis window: {}", window.label)?;
    writeln!(out, "{}", integration_line(&rec.integration))?;
    writeln!(
        out,
        "wrote {} rows and the figures to {} in {:.2} s",
        rec.len(),
        args.out.display(),
        started.elapsed().as_secs_f64()
    )?;
    Ok(())
}

/// `integration: A accepted + R rejected steps, E evaluations; steps set by …`: the cost and
/// the three state variables that most often had a step attempt's largest error.
fn integration_line(integration: &crate::commands::objective::Integration) -> String {
    let steps = match integration.steps {
        Some((accepted, rejected)) => format!("{accepted} accepted + {rejected} rejected steps, "),
        None => String::new(),
    };
    let set_by = step_leaders_line(&integration.step_leaders, 3)
        .map_or(String::new(), |line| format!("; {line}"));
    format!(
        "integration: {steps}{} derivative evaluations{set_by}",
        integration.evaluations
    )
}
