//! The walking optimisation as an [`optimize::Problem`]: a candidate `x` is decoded into the
//! muscles' stimulation ([`Parametrisation::decode`]), simulated from the run's fixed initial
//! state ([`crate::commands::objective::simulate_walk`], the same simulation as `nmsim
//! objective`) and scored by the thesis's objective ([`runtime::walking::evaluate`]).
//!
//! Purity: everything an evaluation reads is fixed when the problem is built (model, initial
//! state, target, settings); each evaluation builds its own model and stimulation, so results
//! do not depend on the order, thread or machine of evaluation. The initial activations are
//! the floor [`ACTIVATION_MIN`] for every candidate (as `nmsim objective` starts from the
//! trial), so the initial state does not depend on the candidate either.
//!
//! Robustness: the value is always finite. A simulation that diverges or fails is a fall
//! (the objective's penalties, at most about 1100 in all, `runtime::walking::objective`); a
//! non-finite objective or a panic anywhere in an evaluation gets [`FAILED_PENALTY`], above
//! every fall.

use std::panic::{catch_unwind, AssertUnwindSafe};

use measured_motion::walking::Trial;
use model_ir::tree::Vec3;
use optimize::{Bounds, Evaluation, Problem};
use runtime::muscle::ACTIVATION_MIN;
use runtime::musculoskeletal::initial_state;
use runtime::simulation::Settings;
use runtime::system::System;
use runtime::walking::{evaluate, ObjectiveSettings, ObjectiveTerms, TargetMotion};

use super::config::{InitialSource, RunConfig};
use super::parametrisation::Parametrisation;
use crate::commands::objective::{
    initial_conditions, model_data, simulate_walk, target_motion, TrialSource,
};

/// The value of an evaluation that failed outside the simulation (a non-finite objective or
/// a panic): above every fall's objective (at most about 1100).
pub const FAILED_PENALTY: f64 = 3000.0;

/// Names of [`Evaluation::terms`], in order.
pub const TERM_NAMES: [&str; 13] = [
    "rms_ang_deg",
    "energy_gross_j_per_kg_m",
    "energy_net_j_per_kg_m",
    "rss_head_acc_m_s2",
    "head_ang_disp_deg",
    "fall_time_s",
    "n_steps",
    "min_pelvis_height_m",
    "distance_m",
    "missing_step_penalty",
    "fall_penalty",
    "low_pelvis_penalty",
    "rms_ang_over_motion_deg",
];

/// One candidate's result in full (for reports), beside its [`Evaluation`].
pub struct Scored {
    pub terms: ObjectiveTerms,
    pub min_pelvis_height: f64,
}

/// The walking optimisation problem.
pub struct WalkingProblem {
    sys: &'static dyn System,
    pub param: Parametrisation,
    bounds: Bounds,
    head_point: Vec3,
    /// The full initial state `[q, u, activation, L_CE]`.
    x0: Vec<f64>,
    target: TargetMotion,
    settings: Settings,
    objective: ObjectiveSettings,
    /// Derivative evaluations allowed per simulation ([`simulate_walk`]'s budget).
    evaluation_budget: u64,
    /// Where the initial state and the target came from.
    pub sources: [String; 2],
}

impl WalkingProblem {
    /// The problem a run configuration describes.
    pub fn new(config: &RunConfig) -> anyhow::Result<Self> {
        let sys = crate::models::system(&config.model)?;
        if sys.muscle_names().is_empty() {
            anyhow::bail!(
                "{}: model `{}` has no muscles; the walking optimisation needs a musculoskeletal model",
                config.file.display(),
                sys.name()
            );
        }
        let param = Parametrisation::new(config.form, config.period, sys.muscle_names())
            .map_err(|e| anyhow::anyhow!("{}: {e}", config.file.display()))?;
        let (lower, upper) = param.bounds();
        let bounds = Bounds::new(lower.to_vec(), upper.to_vec()).map_err(anyhow::Error::msg)?;
        let (head_point, tree) = model_data(&config.model, None)?;
        let trial = match &config.initial {
            InitialSource::Gait2392(folder) => Some(TrialSource {
                folder: folder.clone(),
                trial: Trial::gait2392(folder).map_err(|e| {
                    anyhow::anyhow!(
                        "{}: walking trial `{}`: {e}",
                        config.file.display(),
                        folder.display()
                    )
                })?,
                tree,
            }),
            InitialSource::Standing => None,
        };
        let floor = vec![ACTIVATION_MIN; sys.muscle_names().len()];
        let mut initial = initial_conditions(None, trial.as_ref(), sys, &floor)?;
        initial.activation = floor;
        let (target, target_source) =
            target_motion(None, trial.as_ref(), sys, &initial, config.steps)?;
        let x0 = initial_state(sys, &initial.q, &initial.u, &initial.activation)
            .map_err(|e| anyhow::anyhow!("initial state {}: {e}", initial.source))?
            .x;
        let settings = config.simulation_settings();
        let objective = config.objective_settings();
        Ok(WalkingProblem {
            sys,
            param,
            bounds,
            head_point,
            x0,
            target,
            settings,
            objective,
            evaluation_budget: config.evaluation_budget,
            sources: [initial.source, target_source],
        })
    }

    pub fn system(&self) -> &'static dyn System {
        self.sys
    }

    pub fn duration(&self) -> f64 {
        self.settings.duration
    }

    /// Simulate and score `x` (not guarded against panics; [`Problem::evaluate`] is).
    pub fn score(&self, x: &[f64]) -> anyhow::Result<Scored> {
        let stimulation = Box::new(self.param.decode(x));
        let walk = simulate_walk(
            self.sys,
            self.head_point,
            &self.x0,
            stimulation,
            &self.settings,
            &self.objective,
            Some(self.evaluation_budget),
        )?;
        let terms = evaluate(&walk.trajectory, &self.target, &self.objective);
        Ok(Scored {
            terms,
            min_pelvis_height: walk.min_pelvis_height,
        })
    }

    /// The [`Evaluation`] of a scored candidate: the objective and [`TERM_NAMES`] (a term the
    /// trajectory does not define is NaN).
    pub fn evaluation(&self, s: &Scored) -> Evaluation {
        let t = &s.terms;
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let value = if t.objective.is_finite() {
            t.objective
        } else {
            FAILED_PENALTY
        };
        Evaluation {
            value,
            terms: vec![
                nan(t.rms_ang_deg),
                nan(t.energy_gross_per_metre),
                nan(t.energy_net_per_metre),
                nan(t.rss_head_acceleration),
                nan(t.head_angular_displacement_deg),
                t.fall.as_ref().map_or(self.settings.duration, |f| f.t),
                t.steps_completed as f64,
                s.min_pelvis_height,
                t.distance,
                t.missing_step_penalty,
                t.fall_penalty,
                t.low_pelvis_penalty,
                nan(t.rms_ang_over_motion_deg),
            ],
        }
    }
}

impl Problem for WalkingProblem {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    fn term_names(&self) -> Vec<String> {
        TERM_NAMES.iter().map(|s| s.to_string()).collect()
    }

    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let failed = || Evaluation {
            value: FAILED_PENALTY,
            terms: vec![f64::NAN; TERM_NAMES.len()],
        };
        match catch_unwind(AssertUnwindSafe(|| self.score(x))) {
            Ok(Ok(s)) => self.evaluation(&s),
            Ok(Err(_)) | Err(_) => failed(),
        }
    }
}
