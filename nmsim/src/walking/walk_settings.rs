//! What `nmsim walk` takes from an optimisation run's configuration file
//! ([`super::config::RunConfig`], `docs/optimize.md`): the model, the initial state's source,
//! the simulation settings, the objective's steps and weights, and the stimulation's period,
//! so that a walk of the run's best stimulation is the simulation the optimiser scored. The
//! configuration's errors name the file, the line and column and what was expected.

use runtime::simulation::{Output, Settings};
use runtime::stimulation::THESIS_STRIDE;
use runtime::walking::{ObjectiveSettings, Penalties, StepRule, Weights};
use std::path::{Path, PathBuf};

use super::config::{read_config, walking_objective, walking_simulation, InitialSource, RunConfig};

/// What `nmsim walk` simulates, besides the stimulation.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkSettings {
    pub model: String,
    /// Simulated time (s).
    pub duration: f64,
    /// Steps of the objective's window.
    pub steps: usize,
    /// The stimulation's cycle (s).
    pub period: f64,
    /// Smooth pulse edges of an onset/offset table (s; 0: rectangular, as the optimiser).
    pub ramp: f64,
    /// Left muscles repeat the right half a cycle later.
    pub mirror: bool,
    pub rtol: f64,
    pub atol: f64,
    /// Steps one Rosenbrock-W Jacobian approximation serves (1: renewed every step).
    pub jacobian_reuse: usize,
    /// Stop the integrator at the stimulation's pulse edges.
    pub stop_at_stimulation_edges: bool,
    /// Interval of the output rows (s).
    pub output_step: f64,
    /// Derivative evaluations allowed (the run's budget; beyond it the walk counts as
    /// failed, as the optimiser counts it), or `None`.
    pub evaluation_budget: Option<u64>,
    /// C1..C4 of equation 6.4.
    pub weights: [f64; 4],
    /// Weight of RMS_ang over the whole motion (0: the thesis's objective).
    pub rms_motion_weight: f64,
    /// What counts as a step, and the penalties beside the four terms.
    pub step_rule: StepRule,
    pub penalties: Penalties,
    /// The Gait2392 trial's folder to start from (its right toe-off; the target is its gait
    /// cycle), or `None` for the standing posture (the target is the posture). The analysis
    /// compares with the trial in either case.
    pub gait2392: Option<PathBuf>,
    /// The optimisation's output folder (where its `best_stimulation.csv` is).
    pub run_dir: Option<PathBuf>,
}

impl WalkSettings {
    /// The thesis's settings from the Gait2392 trial in `trial`: kudo2seg, 1.68 s, three
    /// steps, a 1.12 s stride, left mirrors right, the objective's printed weights,
    /// Rosenbrock-W at rtol 1e-4, atol 1e-6, rows every 2 ms.
    pub fn thesis(trial: &Path) -> WalkSettings {
        let w = Weights::default();
        let s = Settings::musculoskeletal(1.68);
        let output_step = match s.output {
            Output::Interval(dt) => dt,
            Output::EveryStep => 0.002,
        };
        WalkSettings {
            model: "kudo2seg".to_string(),
            duration: s.duration,
            steps: 3,
            period: THESIS_STRIDE,
            ramp: 0.0,
            mirror: true,
            rtol: s.rtol,
            atol: s.atol,
            jacobian_reuse: s.jacobian_reuse,
            stop_at_stimulation_edges: s.stop_at_breakpoints,
            output_step,
            evaluation_budget: None,
            weights: [w.rms_ang, w.energy, w.head_acceleration, w.head_excursion],
            rms_motion_weight: w.rms_ang_motion,
            step_rule: StepRule::default(),
            penalties: Penalties::default(),
            gait2392: Some(trial.to_path_buf()),
            run_dir: None,
        }
    }

    /// The settings of the run configured by `c`.
    pub fn from_run_config(c: &RunConfig) -> WalkSettings {
        WalkSettings {
            model: c.model.clone(),
            duration: c.duration,
            steps: c.steps,
            period: c.period,
            ramp: 0.0,
            mirror: true,
            rtol: c.rtol,
            atol: c.atol,
            jacobian_reuse: c.jacobian_reuse,
            stop_at_stimulation_edges: c.stop_at_stimulation_edges,
            output_step: c.output_step,
            evaluation_budget: Some(c.evaluation_budget),
            weights: c.weights,
            rms_motion_weight: c.rms_motion_weight,
            step_rule: c.step_rule,
            penalties: c.penalties,
            gait2392: match &c.initial {
                InitialSource::Gait2392(folder) => Some(folder.clone()),
                InitialSource::Standing => None,
            },
            run_dir: Some(c.out_dir.clone()),
        }
    }

    /// Read the run configuration at `path`.
    pub fn read(path: &Path) -> anyhow::Result<WalkSettings> {
        Ok(WalkSettings::from_run_config(&read_config(path)?))
    }

    /// The simulation driver's settings.
    pub fn simulation(&self) -> Settings {
        walking_simulation(
            self.duration,
            self.output_step,
            self.rtol,
            self.atol,
            self.jacobian_reuse,
            self.stop_at_stimulation_edges,
        )
    }

    /// The objective's settings.
    pub fn objective(&self) -> ObjectiveSettings {
        walking_objective(
            self.steps,
            self.weights,
            self.rms_motion_weight,
            self.step_rule,
            self.penalties,
        )
    }
}
