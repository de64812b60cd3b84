//! `nmsim objective`: simulate a musculoskeletal model under a stimulation and print the
//! thesis's walking objective (6.1 to 6.4) as JSON: the four terms, the weighted objective,
//! the energy per metre gross and net of the basal rate, the toe-offs found and any fall.
//! The terms are computed by [`runtime::walking`]; this command only gathers the inputs.
//!
//! Three seams, each one function, so that their sources can change in one place:
//! * [`initial_conditions`]: the initial posture. `--initial-state FILE.json` (the format of
//!   `nmsim simulate-msk`), else with `--gait2392 DIR` the trial's right toe-off
//!   (`measured_motion::walking::Trial::start`: filtered IK mapped to the model, speeds from
//!   its derivatives, 1.17 m/s forward, activations at the floor), else the standing posture
//!   ([`runtime::musculoskeletal::standing_posture`]).
//! * [`target_motion`]: the target segment angles. `--target FILE.csv`
//!   ([`TargetMotion::parse_csv`]: phase and 33 angles in degrees), else with `--gait2392` the
//!   trial's gait cycle read from its right toe-off on for as many half cycles as steps
//!   ([`gait_target`]), else the initial posture's angles, mirrored left-right when the window
//!   has an odd number of steps (the thesis's target is its initial posture, and three steps
//!   from right toe-off end at left toe-off).
//! * [`simulate_walk_observed`]: one walking simulation through the simulation driver
//!   ([`runtime::simulation::Simulator`]), recorded for the objective.

use anyhow::Context;
use measured_motion::walking::{GaitSettings, Trial};
use model_ir::tree::Vec3;
use runtime::muscle::energy::EnergyParams;
use runtime::muscle::ACTIVATION_MIN;
use runtime::musculoskeletal::{
    initial_state, standing_posture, ConstantStimulation, MusculoskeletalOde, Outputs, Stimulation,
};
use runtime::simulation::{
    Method, Output, Row, Settings, SimulationError, Simulator, Sink, StepLeader,
};
use runtime::stimulation::THESIS_STRIDE;

use super::simulate::{read_initial, read_stimulation};
use crate::walking::analysis::posture_error;
use runtime::system::System;
use runtime::walking::{
    evaluate, posture_angles, ObjectiveSettings, ObjectiveTerms, SegmentAngles, TargetMotion,
    TrajectoryRecorder, SEGMENTS,
};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Arguments of `nmsim objective`.
#[derive(Debug, clap::Args)]
pub struct ObjectiveArgs {
    /// Generated model name (`nmsim list` shows them).
    #[arg(long, default_value = "kudo2seg")]
    pub model: String,
    /// Stimulation table (CSV: muscle,onset_s,offset_s,amplitude; or muscle,node_0,…,node_{K−1}).
    #[arg(long, conflicts_with = "constant_stim")]
    pub stim: Option<PathBuf>,
    /// One constant stimulation for every muscle, from 0 to 1 (instead of --stim).
    #[arg(long)]
    pub constant_stim: Option<f64>,
    /// Cycle period of the stimulation table (s).
    #[arg(long, default_value_t = THESIS_STRIDE)]
    pub period: f64,
    /// Smooth edges of the stimulation pulses (s); 0 for the thesis's rectangular pulses.
    #[arg(long, default_value_t = 0.0)]
    pub ramp: f64,
    /// Do not drive left muscles with their right counterparts' profiles half a cycle later.
    #[arg(long)]
    pub no_mirror: bool,
    /// Simulated time (s); the thesis's three steps take 1.68 s.
    #[arg(long, default_value_t = 1.68, allow_negative_numbers = true)]
    pub duration: f64,
    /// Steps in the objective's window (each ends at a toe-off).
    #[arg(long, default_value_t = 3)]
    pub steps: usize,
    /// Initial state, JSON {"q": [...], "u": [...], "activation": x or [...]}; the standing
    /// posture when absent.
    #[arg(long)]
    pub initial_state: Option<PathBuf>,
    /// Target segment angles over normalised time (CSV: phase and 33 `<segment>_<axis>`
    /// columns in degrees); the initial posture (mirrored for an odd number of steps) when
    /// absent.
    #[arg(long)]
    pub target: Option<PathBuf>,
    /// Relative tolerance of the integrator.
    #[arg(long, default_value_t = 1e-4)]
    pub rtol: f64,
    /// Absolute tolerance of the integrator.
    #[arg(long, default_value_t = 1e-6)]
    pub atol: f64,
    /// Interval between samples of the objective (s).
    #[arg(long, default_value_t = 0.002)]
    pub output_step: f64,
    /// Start and target from a walking trial's folder (the Gait2392 trial:
    /// `../shared/data/opensim-models/Pipelines/Gait2392_Simbody`): the model at the trial's
    /// right toe-off, and its gait cycle as the target (`measured_motion::walking`).
    /// `--initial-state` and `--target` override either part.
    #[arg(long)]
    pub gait2392: Option<PathBuf>,
    /// Directory of the model files (for the head's centre of mass and the trial mapping).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
}

/// The state the simulation starts from, and where it came from.
pub struct InitialConditions {
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    pub activation: Vec<f64>,
    pub source: String,
}

/// Seam 1: the initial posture, speeds and activations (see the module docs). `stim0` is the
/// stimulation at t = 0, the default activation.
pub fn initial_conditions(
    path: Option<&Path>,
    trial: Option<&TrialSource>,
    sys: &dyn System,
    stim0: &[f64],
) -> anyhow::Result<InitialConditions> {
    let n = sys.n_q();
    if let (None, Some(trial)) = (path, trial) {
        let start = trial
            .trial
            .start(sys, &trial.tree, &GaitSettings::default())?;
        return Ok(InitialConditions {
            q: start.q,
            u: start.u,
            activation: vec![ACTIVATION_MIN; sys.muscle_names().len()],
            source: format!(
                "`{}` at right toe-off t = {:.3} s",
                trial.folder.display(),
                start.time
            ),
        });
    }
    let Some(path) = path else {
        return Ok(InitialConditions {
            q: standing_posture(sys),
            u: vec![0.0; n],
            activation: stim0.to_vec(),
            source: "standing posture (every coordinate 0, pelvis lowered onto the contacts)"
                .to_string(),
        });
    };
    let (q, u, activation) = read_initial(path, sys, stim0)?;
    Ok(InitialConditions {
        q,
        u,
        activation,
        source: format!("`{}`", path.display()),
    })
}

/// Seam 2: the target motion (see the module docs) and where it came from.
pub fn target_motion(
    path: Option<&Path>,
    trial: Option<&TrialSource>,
    sys: &dyn System,
    initial: &InitialConditions,
    steps: usize,
) -> anyhow::Result<(TargetMotion, String)> {
    if let Some(path) = path {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read target motion `{}`", path.display()))?;
        let target = TargetMotion::parse_csv(&text, &path.display().to_string())?;
        return Ok((target, format!("`{}`", path.display())));
    }
    if let Some(trial) = trial {
        return gait_target(sys, trial, steps);
    }
    let angles = posture_angles(sys, &initial.q)?;
    let target = TargetMotion::constant(angles);
    if steps % 2 == 1 {
        Ok((
            target.mirrored(),
            "the initial posture mirrored left-right (odd number of steps)".to_string(),
        ))
    } else {
        Ok((target, "the initial posture".to_string()))
    }
}

/// A walking trial with the model's tree, for [`initial_conditions`] and [`target_motion`].
pub struct TrialSource {
    pub folder: PathBuf,
    pub trial: Trial,
    pub tree: model_ir::tree::Tree,
}

/// Rows of the target over the window's normalised time.
const TARGET_ROWS: usize = 101;

/// The trial's gait cycle as a target over the window: the window starts at the trial's
/// right toe-off and spans `steps` half cycles, so normalised time `τ` is the cycle phase
/// `(t_RTO − t_HS)/T_cycle + τ·steps/2` (mod 1), at [`TARGET_ROWS`] values of `τ`.
pub fn gait_target(
    sys: &dyn System,
    source: &TrialSource,
    steps: usize,
) -> anyhow::Result<(TargetMotion, String)> {
    let settings = GaitSettings::default();
    let start = source.trial.start(sys, &source.tree, &settings)?;
    let cycle = source.trial.target(&source.tree, &settings, TARGET_ROWS)?;
    let slot: Vec<usize> = SEGMENTS
        .iter()
        .map(|name| {
            cycle
                .segments
                .iter()
                .position(|s| s == name)
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "the trial's target has no segment `{name}` (it has {})",
                        cycle.segments.join(", ")
                    )
                })
        })
        .collect::<anyhow::Result<_>>()?;
    let (hs0, hs1) = cycle.cycle;
    let phase0 = (start.time - hs0) / (hs1 - hs0);
    let mut phases = Vec::with_capacity(TARGET_ROWS);
    let mut rows = Vec::with_capacity(TARGET_ROWS);
    for i in 0..TARGET_ROWS {
        let tau = i as f64 / (TARGET_ROWS - 1) as f64;
        let phase = (phase0 + tau * steps as f64 / 2.0).rem_euclid(1.0);
        let angles = cycle.segment_angles_at(phase);
        let mut row: SegmentAngles = [[0.0; 3]; 11];
        for (r, &k) in row.iter_mut().zip(&slot) {
            *r = angles[k];
        }
        phases.push(tau);
        rows.push(row);
    }
    let target = TargetMotion::new(phases, rows).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((
        target,
        format!(
            "`{}`: gait cycle {hs0:.3}–{hs1:.3} s from right toe-off at {:.3} s (phase {phase0:.3}) over {steps} half cycles",
            source.folder.display(),
            start.time
        ),
    ))
}

/// A walking simulation's trajectory, as [`simulate_walk`] returns it.
pub struct Walk {
    pub trajectory: runtime::walking::Trajectory,
    /// The lowest pelvis height over the samples (m); the start's if there are none.
    pub min_pelvis_height: f64,
    /// What the integration cost: derivative evaluations, and the accepted and rejected
    /// steps when it ran to the end (a fall or the budget stops it without them).
    pub integration: Integration,
}

/// What one walking simulation's integration cost.
#[derive(Clone, Debug, PartialEq)]
pub struct Integration {
    pub evaluations: u64,
    pub steps: Option<(usize, usize)>,
    /// When counted ([`simulate_walk_observed`]'s `count_step_leaders`): the state variables
    /// that set the step size, most step attempts first ([`Simulator::ranked_step_leaders`]).
    pub step_leaders: Vec<StepLeader>,
}

/// The sink of [`simulate_walk_observed`]: the objective's recorder, given the rows and the
/// integrator's steps (the energy samples), ending the simulation at the first row past the
/// evaluation budget or below the fall height (the objective's fraction of the first row's
/// pelvis height).
struct WalkSink<'a, 'b> {
    recorder: TrajectoryRecorder<'a>,
    fall_fraction: f64,
    /// The fall height: the fraction of the first row's pelvis height.
    fall_height: Option<f64>,
    min_height: f64,
    budget: Option<u64>,
    count: &'b AtomicU64,
    over_budget: bool,
    observe: &'b mut dyn FnMut(&Row<'_, Outputs>),
    observe_step: &'b mut dyn FnMut(&Row<'_, Outputs>),
}

impl Sink<Outputs> for WalkSink<'_, '_> {
    fn row(&mut self, row: Row<'_, Outputs>) -> ControlFlow<()> {
        (self.observe)(&row);
        self.recorder.record(row.t, row.state, row.outputs);
        let height = self
            .recorder
            .trajectory
            .pelvis_height
            .last()
            .copied()
            .unwrap_or(0.0);
        self.min_height = self.min_height.min(height);
        let limit = *self.fall_height.get_or_insert(self.fall_fraction * height);
        // The budget is looked at on the rows only, as the fall.
        if self
            .budget
            .is_some_and(|b| self.count.load(Ordering::Relaxed) > b)
        {
            self.over_budget = true;
            return ControlFlow::Break(());
        }
        if height < limit {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    fn wants_steps(&self) -> bool {
        true
    }

    fn step(&mut self, step: Row<'_, Outputs>) -> ControlFlow<()> {
        (self.observe_step)(&step);
        self.recorder.record_step(step.t, step.state, step.outputs);
        ControlFlow::Continue(())
    }
}

/// Counts the derivative evaluations of a simulation (its stimulation is asked once per
/// evaluation), for [`simulate_walk`]'s budget.
struct Counted<'a> {
    inner: Box<dyn Stimulation + Send + 'a>,
    count: Arc<AtomicU64>,
}

impl Stimulation for Counted<'_> {
    fn fill(&mut self, t: f64, stim: &mut [f64]) {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.fill(t, stim)
    }

    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        self.inner.breakpoints(t0, t1, out)
    }
}

/// One walking simulation from the full state `x0` under `stimulation`, recorded for the
/// objective. A fall (the pelvis below `objective.fall_fraction` of its starting height)
/// ends it: nothing after a fall changes the objective. A simulation that fails is recorded
/// as stopped (the objective's fall penalty); only invalid settings are an error. With
/// `budget`, a simulation that has used more derivative evaluations than that at an output
/// time is stopped there and counts as failed (a deterministic guard against candidates
/// that make the integrator crawl; the thesis's 1.68 s normally takes about 8k).
pub fn simulate_walk(
    sys: &dyn System,
    head_point: Vec3,
    x0: &[f64],
    stimulation: Box<dyn Stimulation + Send + '_>,
    settings: &Settings,
    objective: &ObjectiveSettings,
    budget: Option<u64>,
) -> anyhow::Result<Walk> {
    simulate_walk_observed(
        sys,
        head_point,
        x0,
        stimulation,
        settings,
        objective,
        budget,
        &mut |_| {},
        &mut |_| {},
        false,
    )
}

/// [`simulate_walk`], handing every row to `observe` as well (`nmsim walk` keeps them all), and
/// every accepted integrator step between rows to `observe_step` (the objective's energy
/// samples, [`runtime::walking::Trajectory::energy_times`]). With `count_step_leaders` the
/// integration's [`Integration::step_leaders`] says which state variables set the step size
/// (the steps are the same either way).
#[allow(clippy::too_many_arguments)]
pub fn simulate_walk_observed(
    sys: &dyn System,
    head_point: Vec3,
    x0: &[f64],
    stimulation: Box<dyn Stimulation + Send + '_>,
    settings: &Settings,
    objective: &ObjectiveSettings,
    budget: Option<u64>,
    observe: &mut dyn FnMut(&Row<'_, Outputs>),
    observe_step: &mut dyn FnMut(&Row<'_, Outputs>),
    count_step_leaders: bool,
) -> anyhow::Result<Walk> {
    let count = Arc::new(AtomicU64::new(0));
    let stimulation = Box::new(Counted {
        inner: stimulation,
        count: count.clone(),
    });
    let mut ode = MusculoskeletalOde::new(sys, stimulation);
    let mut sink = WalkSink {
        recorder: TrajectoryRecorder::new(
            sys,
            head_point,
            EnergyParams::default(),
            settings.duration,
        )?,
        fall_fraction: objective.fall_fraction,
        fall_height: None,
        min_height: f64::INFINITY,
        budget,
        count: &count,
        over_budget: false,
        observe,
        observe_step,
    };
    let mut x = x0.to_vec();
    // `runtime::simulation::simulate`, with the simulator kept for its step leaders.
    let mut simulator = match Simulator::new(runtime::integrate::Ode::dim(&ode), *settings) {
        Ok(simulator) => simulator,
        Err(e) => anyhow::bail!("invalid simulation settings: {e}"),
    };
    simulator.count_step_leaders(count_step_leaders);
    let result = simulator.run(&mut ode, &mut x, &mut sink);
    let step_leaders = simulator.ranked_step_leaders(&ode);
    let WalkSink {
        mut recorder,
        mut min_height,
        over_budget,
        ..
    } = sink;
    let steps = result.as_ref().ok().map(|s| (s.accepted, s.rejected));
    match result {
        Ok(_) | Err(SimulationError::Stopped { .. }) => {
            if over_budget {
                recorder.stopped(format!(
                    "more than {} derivative evaluations",
                    budget.unwrap_or(0)
                ));
            }
        }
        Err(SimulationError::Invalid(message)) => {
            anyhow::bail!("invalid simulation settings: {message}")
        }
        Err(e) => recorder.stopped(e.to_string()),
    }
    let trajectory = recorder.finish();
    if !min_height.is_finite() {
        min_height = trajectory
            .pelvis_height
            .first()
            .copied()
            .unwrap_or(f64::NAN);
    }
    Ok(Walk {
        trajectory,
        min_pelvis_height: min_height,
        integration: Integration {
            evaluations: count.load(Ordering::Relaxed),
            steps,
            step_leaders,
        },
    })
}

fn build_stimulation(
    args: &ObjectiveArgs,
    sys: &dyn System,
) -> anyhow::Result<(Box<dyn Stimulation + Send>, String)> {
    if let Some(path) = &args.stim {
        let (stimulation, name) =
            read_stimulation(path, sys, args.period, args.ramp, !args.no_mirror)?;
        return Ok((Box::new(stimulation), format!("`{name}`")));
    }
    let value = args.constant_stim.ok_or_else(|| {
        anyhow::anyhow!("give a stimulation table (--stim FILE) or --constant-stim X")
    })?;
    if !(0.0..=1.0).contains(&value) {
        anyhow::bail!("--constant-stim must be from 0 to 1, got {value}");
    }
    Ok((
        Box::new(ConstantStimulation(value)),
        format!("constant {value}"),
    ))
}

/// The model file's head centre of mass (head frame) and tree, from `models_dir` (the
/// workspace's `models/` when `None`).
pub fn model_data(
    model: &str,
    models_dir: Option<&Path>,
) -> anyhow::Result<(Vec3, model_ir::tree::Tree)> {
    let dir = models_dir
        .map(Path::to_path_buf)
        .unwrap_or_else(crate::models::default_models_dir);
    let file = crate::models::model_file(model, &dir)?;
    let model = modelc::model::load(&file).map_err(|d| anyhow::anyhow!("{d}"))?;
    let head = model
        .bodies
        .iter()
        .find(|b| b.name == "head")
        .map(|b| b.com)
        .ok_or_else(|| anyhow::anyhow!("`{}` has no body `head`", file.display()))?;
    Ok((head, model.tree()))
}

/// The objective's JSON.
pub fn report(
    sys: &dyn System,
    terms: &ObjectiveTerms,
    settings: &ObjectiveSettings,
    sources: [&str; 3],
    head_point: Vec3,
    duration: f64,
) -> serde_json::Value {
    let w = &settings.weights;
    let weighted = |c: f64, v: Option<f64>| v.map(|v| c * v);
    serde_json::json!({
        "model": sys.name(),
        "stimulation": sources[0],
        "initial_state": sources[1],
        "target": sources[2],
        "duration_s": duration,
        "steps": settings.steps,
        "steps_completed": terms.steps_completed,
        "toe_offs": terms.toe_offs.iter().map(|(f, t)| serde_json::json!({"foot": f.name(), "t": t})).collect::<Vec<_>>(),
        "window_end_s": terms.t_end,
        "distance_m": terms.distance,
        "terms": {
            "rms_ang_deg": terms.rms_ang_deg,
            "energy_per_metre_j_per_kg_m": terms.energy_gross_per_metre,
            "rss_head_acceleration_m_per_s2": terms.rss_head_acceleration,
            "head_angular_displacement_deg": terms.head_angular_displacement_deg,
        },
        "weights": crate::walking::summary::weights_json(w),
        "weighted_terms": {
            "rms_ang": weighted(w.rms_ang, terms.rms_ang_deg),
            "energy": weighted(w.energy, terms.energy_gross_per_metre),
            "head_acceleration": weighted(w.head_acceleration, terms.rss_head_acceleration),
            "head_angular_displacement": weighted(w.head_excursion, terms.head_angular_displacement_deg),
        },
        "terms_value": terms.terms_value,
        "penalties": {
            "missing_steps": terms.missing_step_penalty,
            "fall": terms.fall_penalty,
            "low_pelvis": terms.low_pelvis_penalty,
        },
        "min_pelvis_height_m": terms.min_pelvis_height,
        "objective": terms.objective,
        "energy": {
            "gross_j_per_kg_m": terms.energy_gross_per_metre,
            "net_j_per_kg_m": terms.energy_net_per_metre,
            "activation_maintenance_j": terms.energy.activation_maintenance,
            "shortening_lengthening_j": terms.energy.shortening_lengthening,
            "heat_floor_j": terms.energy.heat_floor,
            "work_j": terms.energy.work,
            "basal_j": terms.energy.basal,
            "gross_j": terms.energy.gross(),
        },
        "details": {
            "rms_ang_over_motion_deg": terms.rms_ang_over_motion_deg,
            "final_angle_error_deg": terms.final_angle_error_deg.map(|e| posture_error::to_json(&posture_error::angle_errors(&e))),
            "head_acceleration_max_m_per_s2": terms.head_acceleration_max,
            "head_acceleration_min_m_per_s2": terms.head_acceleration_min,
            "head_excursion_deg_xyz": terms.head_excursion_deg,
            "head_point_in_head_frame_m": head_point,
        },
        "fall": terms.fall.as_ref().map(|f| serde_json::json!({"t": f.t, "reason": f.reason.to_string()})),
    })
}

/// `nmsim objective`.
pub fn run(args: &ObjectiveArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let sys = crate::models::system(&args.model)?;
    if sys.muscle_names().is_empty() {
        anyhow::bail!(
            "model `{}` has no muscles; the walking objective needs a musculoskeletal model",
            sys.name()
        );
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        anyhow::bail!("--duration must be positive, got {}", args.duration);
    }
    if args.steps == 0 {
        anyhow::bail!("--steps must be at least 1");
    }
    let (head_point, tree) = model_data(&args.model, args.models_dir.as_deref())?;
    let trial = match &args.gait2392 {
        Some(folder) => Some(TrialSource {
            folder: folder.clone(),
            trial: Trial::gait2392(folder)
                .with_context(|| format!("walking trial `{}`", folder.display()))?,
            tree,
        }),
        None => None,
    };
    let (mut stimulation, stim_source) = build_stimulation(args, sys)?;
    let mut stim0 = vec![0.0; sys.muscle_names().len()];
    stimulation.fill(0.0, &mut stim0);
    let stim0: Vec<f64> = stim0.iter().map(|s| s.clamp(ACTIVATION_MIN, 1.0)).collect();
    let initial = initial_conditions(args.initial_state.as_deref(), trial.as_ref(), sys, &stim0)?;
    let (target, target_source) = target_motion(
        args.target.as_deref(),
        trial.as_ref(),
        sys,
        &initial,
        args.steps,
    )?;
    let init = initial_state(sys, &initial.q, &initial.u, &initial.activation)
        .map_err(|e| anyhow::anyhow!("initial state {}: {e}", initial.source))?;
    let settings = Settings {
        duration: args.duration,
        output: Output::Interval(args.output_step),
        method: Method::RosenbrockW,
        rtol: args.rtol,
        atol: args.atol,
        max_step: None,
        jacobian_reuse: 1,
        stop_at_breakpoints: false,
    };
    let objective = ObjectiveSettings {
        steps: args.steps,
        ..Default::default()
    };
    let walk = simulate_walk(
        sys,
        head_point,
        &init.x,
        stimulation,
        &settings,
        &objective,
        None,
    )?;
    let terms = evaluate(&walk.trajectory, &target, &objective);
    let mut json = report(
        sys,
        &terms,
        &objective,
        [&stim_source, &initial.source, &target_source],
        head_point,
        args.duration,
    );
    json["min_pelvis_height_m"] = walk.min_pelvis_height.into();
    writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The evaluation budget stops a simulation deterministically and marks it as stopped
    /// (the objective's fall); without it the same run goes to its end.
    #[test]
    fn the_evaluation_budget_stops_a_simulation() {
        let Some(sys) = generated::find("kudo2seg") else {
            return;
        };
        let (head, _) = model_data("kudo2seg", None).unwrap();
        let q = standing_posture(sys);
        let n_m = sys.muscle_names().len();
        let x0 = initial_state(sys, &q, &vec![0.0; q.len()], &vec![0.05; n_m])
            .unwrap()
            .x;
        let settings = Settings {
            duration: 0.02,
            output: Output::Interval(0.002),
            method: Method::RosenbrockW,
            rtol: 1e-4,
            atol: 1e-6,
            max_step: None,
            jacobian_reuse: 1,
            stop_at_breakpoints: false,
        };
        let objective = ObjectiveSettings::default();
        let run = |budget| {
            let stim = Box::new(ConstantStimulation(0.05));
            simulate_walk(sys, head, &x0, stim, &settings, &objective, budget).unwrap()
        };
        let full = run(None);
        assert!(full.trajectory.stopped.is_none());
        let cut = run(Some(20));
        let why = cut.trajectory.stopped.as_deref().unwrap_or("");
        assert_eq!(why, "more than 20 derivative evaluations");
        assert!(cut.trajectory.len() < full.trajectory.len());
        let again = run(Some(20));
        assert_eq!(again.trajectory.len(), cut.trajectory.len());
    }
}
