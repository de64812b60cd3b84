//! The one simulation driver, for every model: passive ([`crate::dynamics::PassiveOde`]) and
//! musculoskeletal ([`crate::musculoskeletal::MusculoskeletalOde`]) alike, and any other
//! [`Model`].
//!
//! * [`Settings`]: duration, output grid ([`Output`]: an interval, [`OutputGrid`], or every
//!   accepted step), integration method ([`Method`]: Rosenbrock-W, Dormand-Prince, RK4) and
//!   tolerances; [`Settings::musculoskeletal`] and [`Settings::passive`] are the defaults.
//! * [`Model`]: an [`crate::integrate::Ode`] that names its state variables
//!   ([`state_variable_name`]: one naming for every file and message, OpenSim's state labels)
//!   and computes a row's outputs at each output time.
//! * [`Simulator`]: the integrator's stages and scratch, allocated once; [`Simulator::run`]
//!   delivers each [`Row`] (time, state, outputs) to a [`Sink`] as it is produced, behind one
//!   finiteness guard (a failed or non-finite evaluation makes the adaptive methods retry
//!   with smaller steps; a blow-up that cannot be stepped around is
//!   [`SimulationError::Diverged`], naming the variables), and returns [`SimulationStats`].
//!   [`simulate`] is the one-shot form.
//!
//! A run is a pure function of the model, the initial state and the settings: nothing of one
//! run is carried into the next (the first step size is estimated afresh, no rate or Jacobian
//! is reused across runs), so an optimiser can reuse one `Simulator` per thread for thousands
//! of candidates. `Simulator` is `Send`; so is a [`crate::musculoskeletal::MusculoskeletalOde`]
//! (its stimulation source must be `Send`). Build the model per candidate (its stimulation is
//! the candidate's parameters), or keep it and replace its stimulation
//! ([`crate::musculoskeletal::MusculoskeletalOde::set_stimulation`]): the model holds no
//! state between evaluations beyond caches recomputed at each one.
//!
//! # Example
//!
//! A model of one's own: the harmonic oscillator `x'' = −x`, whose rows carry its energy.
//!
//! ```
//! use std::ops::ControlFlow;
//! use runtime::integrate::{Ode, OdeError};
//! use runtime::simulation::{Method, Model, Output, Row, Settings, Simulator};
//!
//! struct Oscillator {
//!     energy: f64,
//! }
//!
//! impl Ode for Oscillator {
//!     fn dim(&self) -> usize {
//!         2
//!     }
//!     fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), OdeError> {
//!         dx[0] = x[1];
//!         dx[1] = -x[0];
//!         Ok(())
//!     }
//! }
//!
//! impl Model for Oscillator {
//!     type Outputs = f64;
//!     fn model_name(&self) -> &str {
//!         "oscillator"
//!     }
//!     fn state_name(&self, i: usize) -> String {
//!         ["x", "x_u"][i].to_string()
//!     }
//!     fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&f64, OdeError> {
//!         self.derivative(t, x, rate)?;
//!         self.energy = 0.5 * (x[0] * x[0] + x[1] * x[1]);
//!         Ok(&self.energy)
//!     }
//! }
//!
//! let settings = Settings {
//!     duration: std::f64::consts::PI,
//!     output: Output::Interval(0.1),
//!     method: Method::DormandPrince,
//!     rtol: 1e-10,
//!     atol: 1e-12,
//!     max_step: None,
//!     jacobian_reuse: 1,
//!     stop_at_breakpoints: false,
//! };
//! let mut simulator = Simulator::new(2, settings)?;
//! let mut rows = Vec::new();
//! let mut x = [1.0, 0.0];
//! let stats = simulator.run(&mut Oscillator { energy: 0.0 }, &mut x, &mut |row: Row<f64>| {
//!     rows.push((row.t, row.state[0], *row.outputs));
//!     ControlFlow::Continue(())
//! })?;
//! // Half a period: x = cos t ends at −1, the energy stays 1/2, 33 rows (0, 0.1, ..., 3.1, π).
//! assert!((x[0] + 1.0).abs() < 1e-8);
//! assert!(rows.iter().all(|r| (r.2 - 0.5).abs() < 1e-9));
//! assert_eq!(stats.rows, 33);
//! assert_eq!(rows.last().unwrap().0, std::f64::consts::PI);
//! # Ok::<(), runtime::simulation::SimulationError>(())
//! ```
//!
//! A musculoskeletal model is run the same way, with the thesis's settings:
//!
//! ```ignore
//! let mut ode = MusculoskeletalOde::new(sys, Box::new(ProfileStimulation::from_named(...)?));
//! let mut x = initial_state(sys, &q, &u, &activation)?.x;
//! let mut simulator = Simulator::new(ode.dim(), Settings::default())?; // Rosenbrock-W, 1.68 s
//! let mut recording = Recording::new(&ode);
//! simulator.run(&mut ode, &mut x, &mut recording)?; // or a closure over Row<Outputs>
//! ```

mod driver;
mod error;
mod grid;
mod guard;
mod model;
mod settings;

pub use driver::{fastest_variables, simulate, Row, Simulator, Sink};
pub use error::{SimulationError, SimulationStats, StepLeader};
pub use grid::OutputGrid;
pub use model::{state_variable_name, state_variable_names, Model};
pub use settings::{Method, Output, Settings};
