//! Walking (thesis chapter 6, issue 9) as a library, so that `nmsim optimize` and `nmsim walk`
//! only parse and format.
//!
//! The optimisation:
//! * [`parametrisation`]: the stimulation parametrisations (the thesis's onset/offset/amplitude
//!   and the periodic piecewise-linear one).
//! * [`config`]: the run configuration file.
//! * [`start_guess`]: the starting guess from the Rajagopal trial's EMG.
//! * [`problem`]: the optimisation problem (one candidate = one simulation and its objective).
//! * [`convergence_plot`]: the convergence figure of a run.
//!
//! The result and its analysis:
//! * [`bundled`]: [`BundledWalk`], the files of the committed optimisation result that
//!   `nmsim walk` simulates by default.
//! * [`walk_settings`]: the keys `nmsim walk` reads from an optimisation run's configuration file.
//! * [`record`]: one walking simulation from the Gait2392 trial's right toe-off, kept in
//!   memory whole ([`WalkRecord`]: states, muscle and contact forces, passive moments,
//!   accelerations) with the objective's terms.
//! * [`result_files`]: `motion.mot`, `states.sto`, `forces.sto`, `activations.sto`.
//! * [`summary`]: the walk's `summary.json`.
//! * [`analysis`]: gait events and the analysis window (the second step), and one module per
//!   figure family.

pub mod analysis;
pub mod bundled;
pub mod config;
pub mod convergence_plot;
pub mod parametrisation;
pub mod problem;
pub mod record;
pub mod result_files;
pub mod start_guess;
pub mod summary;
pub mod trial_bundle;
pub mod walk_settings;

pub use bundled::BundledWalk;
pub use record::{simulate_walk, WalkInputs, WalkRecord};
pub use walk_settings::WalkSettings;
