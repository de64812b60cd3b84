//! One walking simulation kept whole in memory: the state and the outputs the files and the
//! analysis need at every output time, with the walking objective's trajectory and terms.
//!
//! The start, the target and the simulation are those `nmsim optimize` scores a candidate
//! with ([`crate::walking::problem`], through `nmsim objective`'s seams
//! [`crate::commands::objective`]): the model at the Gait2392 trial's right toe-off (or
//! standing, as the run's configuration says) with every activation at the floor, the trial's
//! gait cycle as the target, the configuration's simulation settings, the one walking
//! simulation [`crate::commands::objective::simulate_walk_observed`]. A fall (the pelvis below
//! the objective's fall height) ends the simulation, as in the objective, so a record that
//! falls holds the motion up to the fall.

use crate::commands::objective::{
    initial_conditions, model_data, simulate_walk_observed, target_motion, InitialConditions,
    TrialSource,
};
use crate::commands::simulate::read_stimulation;
use anyhow::Context;
use measured_motion::walking::{GaitSettings, GaitTarget, Trial};

use super::analysis::events::ReferenceEvents;
use model_ir::tree::{Tree, Vec3};
use runtime::muscle::ACTIVATION_MIN;
use runtime::musculoskeletal::{initial_state, Outputs, StateLayout};
use runtime::system::System;
use runtime::walking::{evaluate, ObjectiveSettings, ObjectiveTerms, TargetMotion, Trajectory};
use std::path::{Path, PathBuf};

use super::trial_bundle::{bundled_path, TrialBundle};
use super::WalkSettings;

/// What a walk simulates.
#[derive(Clone, Debug)]
pub struct WalkInputs {
    /// The stimulation file (any form [`read_stimulation`] reads).
    pub stimulation: PathBuf,
    /// The model and the stimulation settings.
    pub config: WalkSettings,
    /// Where the configuration came from, for the summary.
    pub config_source: String,
    /// The shared validation data folder (SOURCES.md): the Gait2392 trial (the initial state
    /// and the target) in [`gait2392_folder`], the normative curves and the EMG.
    pub data: PathBuf,
    /// Directory of the model files; the workspace's `models/` when `None`.
    pub models_dir: Option<PathBuf>,
}

/// A walking simulation: one entry per output row in every per-sample vector.
pub struct WalkRecord {
    pub sys: &'static dyn System,
    /// The model file's tree (joint frames, masses; for inverse dynamics and stick figures).
    pub tree: Tree,
    /// Head point of the objective (head frame, m).
    pub head_point: Vec3,
    pub layout: StateLayout,
    pub times: Vec<f64>,
    /// Full states `[q, u, activation, L_CE]`.
    pub states: Vec<Vec<f64>>,
    /// Stimulation as given (before clamping), per muscle.
    pub stim: Vec<Vec<f64>>,
    /// Tendon force per muscle (N).
    pub tensions: Vec<Vec<f64>>,
    /// Ground reaction force on each contact point (N, ground frame).
    pub contact_forces: Vec<Vec<Vec3>>,
    /// Generalised forces other than the muscles' and the contacts': passive joint moments
    /// plus support plus external, per coordinate (the ODE's `tau`).
    pub tau: Vec<Vec<f64>>,
    /// Accelerations `u'` from the equations of motion.
    pub udot: Vec<Vec<f64>>,
    /// The state at each of the objective's energy samples
    /// ([`Trajectory::energy_times`]: the rows and the integrator's accepted steps between
    /// them), for analyses that split the objective's energy.
    pub energy_states: Vec<Vec<f64>>,
    /// The stimulation (as given) at each energy sample, per muscle.
    pub energy_stim: Vec<Vec<f64>>,
    /// The objective's view of the motion.
    pub trajectory: Trajectory,
    pub objective_settings: ObjectiveSettings,
    pub terms: ObjectiveTerms,
    /// Why the integration stopped before the duration (diverged, failed), if it did; a fall
    /// is in `terms.fall`.
    pub stopped: Option<String>,
    /// What the integration cost (evaluations; steps when it ran to the end).
    pub integration: crate::commands::objective::Integration,
    pub config: WalkSettings,
    /// Stimulation, initial state, target and configuration, as text for the summary.
    pub sources: Sources,
    /// Time in the Gait2392 trial of the simulation's start (its right toe-off, s).
    pub trial_start: f64,
    /// The Gait2392 trial's gait cycle on the model and its events, for comparisons.
    pub reference: TrialReference,
}

/// The Gait2392 trial's right gait cycle mapped onto the model (coordinates and segment
/// angles at 101 phases, heel strike to heel strike) with its toe-offs as cycle fractions.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialReference {
    pub cycle: GaitTarget,
    pub events: ReferenceEvents,
}

/// Where a walk's inputs came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Sources {
    pub stimulation: String,
    pub initial_state: String,
    pub target: String,
    pub config: String,
}

impl WalkRecord {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether the simulation produced no row.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Coordinates `q` of row `i`.
    pub fn q(&self, i: usize) -> &[f64] {
        &self.states[i][self.layout.q()]
    }

    /// Speeds `u` of row `i`.
    pub fn u(&self, i: usize) -> &[f64] {
        &self.states[i][self.layout.u()]
    }

    /// Activations of row `i`.
    pub fn activation(&self, i: usize) -> &[f64] {
        &self.states[i][self.layout.activation()]
    }

    /// Index of coordinate `name`.
    pub fn coordinate(&self, name: &str) -> Option<usize> {
        self.sys.coordinate_names().iter().position(|c| *c == name)
    }

    /// Index of muscle `name`.
    pub fn muscle(&self, name: &str) -> Option<usize> {
        self.sys.muscle_names().iter().position(|c| *c == name)
    }
}

/// Simulate the walk `inputs` describes (see the module docs).
pub fn simulate_walk(inputs: &WalkInputs) -> anyhow::Result<WalkRecord> {
    let config = &inputs.config;
    let sys = crate::models::system(&config.model)?;
    if sys.muscle_names().is_empty() {
        anyhow::bail!(
            "model `{}` (from {}) has no muscles; a walk needs a musculoskeletal model",
            sys.name(),
            inputs.config_source
        );
    }
    let (head_point, tree) = model_data(&config.model, inputs.models_dir.as_deref())?;
    let (stimulation, stim_name) = read_stimulation(
        &inputs.stimulation,
        sys,
        config.period,
        config.ramp,
        config.mirror,
    )?;
    // The optimiser's start: activations at the floor whatever the stimulation at t = 0
    // (`walking::problem`), so that a walk of its best candidate is the simulation it scored.
    let floor = vec![ACTIVATION_MIN; sys.muscle_names().len()];
    let start = walk_start(inputs, sys, &tree)?;
    let initial = InitialConditions {
        q: start.q,
        u: start.u,
        activation: floor,
        source: start.initial_source,
    };
    let (target, target_source) = (start.target, start.target_source);
    let reference = (start.reference, start.trial_start);
    let init = initial_state(sys, &initial.q, &initial.u, &initial.activation)
        .map_err(|e| anyhow::anyhow!("initial state {}: {e}", initial.source))?;
    let settings = config.simulation();
    settings.check()?;
    let objective_settings = config.objective();
    let layout = StateLayout::of(sys);
    let mut rec = Rows::default();
    let samples = std::cell::RefCell::new(EnergySamples::default());
    let walk = simulate_walk_observed(
        sys,
        head_point,
        &init.x,
        Box::new(stimulation),
        &settings,
        &objective_settings,
        config.evaluation_budget,
        &mut |row| {
            rec.push(row.t, row.state, row.outputs);
            samples.borrow_mut().push(row.state, row.outputs);
        },
        &mut |step| samples.borrow_mut().push(step.state, step.outputs),
        true,
    )?;
    let samples = samples.into_inner();
    let trajectory = walk.trajectory;
    let integration = walk.integration;
    let stopped = trajectory.stopped.clone();
    let terms = evaluate(&trajectory, &target, &objective_settings);
    Ok(WalkRecord {
        sys,
        tree,
        head_point,
        layout,
        times: rec.times,
        states: rec.states,
        stim: rec.stim,
        tensions: rec.tensions,
        contact_forces: rec.contact_forces,
        tau: rec.tau,
        udot: rec.udot,
        energy_states: samples.states,
        energy_stim: samples.stim,
        trajectory,
        objective_settings,
        terms,
        stopped,
        integration,
        config: config.clone(),
        sources: Sources {
            stimulation: format!("`{stim_name}`"),
            initial_state: initial.source,
            target: target_source,
            config: inputs.config_source.clone(),
        },
        trial_start: reference.1,
        reference: reference.0,
    })
}

/// What a walk takes from the trial: the start and the target (the trial's when the
/// configuration starts from it, else the standing posture's) and the reference cycle.
struct WalkStart {
    q: Vec<f64>,
    u: Vec<f64>,
    initial_source: String,
    target: TargetMotion,
    target_source: String,
    reference: TrialReference,
    trial_start: f64,
}

/// The [`WalkStart`] of `inputs`: from the Gait2392 trial's folder when it is there, else from
/// the committed [`TrialBundle`] of the model (the same numbers, bit for bit), else the error
/// of the missing trial.
fn walk_start(inputs: &WalkInputs, sys: &dyn System, tree: &Tree) -> anyhow::Result<WalkStart> {
    let config = &inputs.config;
    let folder = config
        .gait2392
        .clone()
        .unwrap_or_else(|| gait2392_folder(&inputs.data));
    let bundle_path = bundled_path(&config.model);
    if !folder.is_dir() && bundle_path.is_file() {
        let b = TrialBundle::read(&bundle_path)?;
        let from = format!(
            "the trial bundle `{}` (derived from `{}`; the trial is not on this machine)",
            bundle_path.display(),
            b.trial
        );
        if b.model != config.model || (config.gait2392.is_some() && b.steps != config.steps) {
            anyhow::bail!(
                "the walking trial `{}` is not there, and {from} is for model `{}` and {} steps, not `{}` and {}: give the shared data folder (--data or NMSIM_SHARED_DATA)",
                folder.display(),
                b.model,
                b.steps,
                config.model,
                config.steps
            );
        }
        let (q, u, initial_source, target, target_source) = if config.gait2392.is_some() {
            (
                b.q,
                b.u,
                format!("{} from {from}", b.initial_source),
                b.target,
                format!("{} from {from}", b.target_source),
            )
        } else {
            let floor = vec![ACTIVATION_MIN; sys.muscle_names().len()];
            let initial = initial_conditions(None, None, sys, &floor)?;
            let (target, source) = target_motion(None, None, sys, &initial, config.steps)?;
            (initial.q, initial.u, initial.source, target, source)
        };
        return Ok(WalkStart {
            q,
            u,
            initial_source,
            target,
            target_source,
            reference: b.reference,
            trial_start: b.trial_start,
        });
    }
    start_from_trial(config, &folder, sys, tree)
}

/// The [`WalkStart`] of `config` from the Gait2392 trial in `folder`.
fn start_from_trial(
    config: &WalkSettings,
    folder: &Path,
    sys: &dyn System,
    tree: &Tree,
) -> anyhow::Result<WalkStart> {
    let trial = TrialSource {
        trial: Trial::gait2392(folder).with_context(|| {
            format!(
                "walking trial `{}` (the shared data folder: --data or NMSIM_SHARED_DATA)",
                folder.display()
            )
        })?,
        folder: folder.to_path_buf(),
        tree: tree.clone(),
    };
    let start_trial = config.gait2392.is_some().then_some(&trial);
    let floor = vec![ACTIVATION_MIN; sys.muscle_names().len()];
    let initial = initial_conditions(None, start_trial, sys, &floor)?;
    let (target, target_source) = target_motion(None, start_trial, sys, &initial, config.steps)?;
    let (reference, trial_start) = trial_reference(sys, &trial)?;
    Ok(WalkStart {
        q: initial.q,
        u: initial.u,
        initial_source: initial.source,
        target,
        target_source,
        reference,
        trial_start,
    })
}

/// The [`TrialBundle`] of a walk configured as `config` from the Gait2392 trial in `folder`
/// (what `nmsim walk --write-trial-bundle` writes).
pub fn derive_trial_bundle(
    config: &WalkSettings,
    folder: &Path,
    models_dir: Option<&Path>,
) -> anyhow::Result<TrialBundle> {
    let sys = crate::models::system(&config.model)?;
    let (_, tree) = model_data(&config.model, models_dir)?;
    let config = WalkSettings {
        gait2392: Some(folder.to_path_buf()),
        ..config.clone()
    };
    let start = start_from_trial(&config, folder, sys, &tree)?;
    // The trial's folder named as the shared data's, not as this machine's path.
    let full = folder.display().to_string();
    const IN_DATA: &str = "opensim-models/Pipelines/Gait2392_Simbody";
    let named = if full.ends_with(IN_DATA) {
        format!("shared/data/{IN_DATA}")
    } else {
        full.clone()
    };
    Ok(TrialBundle {
        model: config.model.clone(),
        steps: config.steps,
        trial: named.clone(),
        q: start.q,
        u: start.u,
        initial_source: start.initial_source.replace(&full, &named),
        target: start.target,
        target_source: start.target_source.replace(&full, &named),
        reference: start.reference,
        trial_start: start.trial_start,
    })
}

/// The trial's reference cycle and the time of its right toe-off (s).
fn trial_reference(sys: &dyn System, trial: &TrialSource) -> anyhow::Result<(TrialReference, f64)> {
    let gait = GaitSettings::default();
    let start = trial.trial.start(sys, &trial.tree, &gait)?;
    let cycle = trial.trial.target(&trial.tree, &gait, 101)?;
    let (hs0, hs1) = cycle.cycle;
    let period = hs1 - hs0;
    let left_toe_off = start
        .events
        .left_toe_offs
        .iter()
        .find(|&&t| t > hs0 && t < hs1)
        .copied()
        .with_context(|| {
            format!(
                "walking trial `{}`: no left toe-off inside the right gait cycle {hs0:.3}–{hs1:.3} s",
                trial.folder.display()
            )
        })?;
    Ok((
        TrialReference {
            events: ReferenceEvents {
                left_toe_off: (left_toe_off - hs0) / period,
                right_toe_off: (start.time - hs0) / period,
                period,
            },
            cycle,
        },
        start.time,
    ))
}

#[derive(Default)]
struct Rows {
    times: Vec<f64>,
    states: Vec<Vec<f64>>,
    stim: Vec<Vec<f64>>,
    tensions: Vec<Vec<f64>>,
    contact_forces: Vec<Vec<Vec3>>,
    tau: Vec<Vec<f64>>,
    udot: Vec<Vec<f64>>,
}

impl Rows {
    fn push(&mut self, t: f64, x: &[f64], o: &Outputs) {
        self.times.push(t);
        self.states.push(x.to_vec());
        self.stim.push(o.stim.clone());
        self.tensions.push(o.tensions.clone());
        self.contact_forces.push(o.contact_forces.clone());
        self.tau.push(o.tau.clone());
        self.udot.push(o.udot.clone());
    }
}

/// The state and stimulation at each energy sample, in time order.
#[derive(Default)]
struct EnergySamples {
    states: Vec<Vec<f64>>,
    stim: Vec<Vec<f64>>,
}

impl EnergySamples {
    fn push(&mut self, x: &[f64], o: &Outputs) {
        self.states.push(x.to_vec());
        self.stim.push(o.stim.clone());
    }
}

/// The Gait2392 trial folder under a data directory (`shared/data`).
pub fn gait2392_folder(data: &Path) -> PathBuf {
    data.join("opensim-models/Pipelines/Gait2392_Simbody")
}
