//! What the driver needs of a model besides its derivative ([`Model`]), the one naming of
//! state variables ([`state_variable_name`]), and the two models of this crate:
//! [`PassiveOde`] (rows carry the [`Energy`]) and [`MusculoskeletalOde`] (rows carry its
//! [`Outputs`]).

use crate::dynamics::PassiveOde;
use crate::integrate::{LinearlyImplicitOde, Ode, OdeError};
use crate::musculoskeletal::{MusculoskeletalOde, Outputs};
use crate::system::{Energy, System};

/// A model the driver ([`super::Simulator`]) can run: an [`Ode`] that names its state
/// variables and computes, at each output time, the outputs a row carries.
pub trait Model: Ode {
    /// What a row carries besides the time and the state (energies, forces, ...).
    type Outputs: ?Sized;

    /// The model's name, for messages.
    fn model_name(&self) -> &str;

    /// The name of state variable `index` (called only to report a failure).
    fn state_name(&self, index: usize) -> String;

    /// Evaluate the model at an output time `(t, x)`: write its rate `x'` into `rate` (the
    /// adaptive integrators start the next interval from it) and return the row's outputs.
    /// The model's last evaluation must then be this one (as
    /// [`LinearlyImplicitOde::update_jacobian`] expects).
    fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&Self::Outputs, OdeError>;

    /// The model as a [`LinearlyImplicitOde`], if it supplies the stiff part of its Jacobian
    /// (needed by [`super::Method::RosenbrockW`]); `None` by default.
    fn linearly_implicit(&mut self) -> Option<&mut (dyn LinearlyImplicitOde + '_)> {
        None
    }

    /// Append to `out` the times in `(t0, t1)` where the model's right-hand side jumps (none
    /// by default); with [`super::Settings::stop_at_breakpoints`] the integrator stops there.
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        let _ = (t0, t1, out);
    }
}

/// The name of state variable `index` of `sys`'s state `[q, u, activation, L_CE]` (a passive
/// model's state `[q, u]` is its beginning). One naming for every output file and message,
/// OpenSim's state labels (before version 4.0), which OpenSim 4.6's `updateStateLabels40`
/// turns into the state variables of the model `nmsim export --format osim` writes:
///
/// | part | name | OpenSim 4 state variable |
/// |---|---|---|
/// | coordinate `q_k` | `<coordinate>` | `/jointset/<joint>/<coordinate>/value` |
/// | speed `u_k` | `<coordinate>_u` | `/jointset/<joint>/<coordinate>/speed` |
/// | active state | `<muscle>.activation` | `/forceset/<muscle>/activation` |
/// | CE (fibre) length | `<muscle>.fiber_length` | `/forceset/<muscle>/fiber_length` |
///
/// An index past the state is named `#<index>`.
pub fn state_variable_name(sys: &dyn System, index: usize) -> String {
    let coordinates = sys.coordinate_names();
    let muscles = sys.muscle_names();
    let (n, m) = (coordinates.len(), muscles.len());
    if index < n {
        coordinates[index].to_string()
    } else if index < 2 * n {
        format!("{}_u", coordinates[index - n])
    } else if index < 2 * n + m {
        format!("{}.activation", muscles[index - 2 * n])
    } else if index < 2 * n + 2 * m {
        format!("{}.fiber_length", muscles[index - 2 * n - m])
    } else {
        format!("#{index}")
    }
}

/// The names of the first `dim` state variables of `sys` ([`state_variable_name`]): `2 n_q`
/// for a passive model, `2 n_q + 2 n_muscles` for a musculoskeletal one.
pub fn state_variable_names(sys: &dyn System, dim: usize) -> Vec<String> {
    (0..dim).map(|i| state_variable_name(sys, i)).collect()
}

/// Rows of a passive simulation carry the energy at the row's state.
impl Model for PassiveOde<'_> {
    type Outputs = Energy;

    fn model_name(&self) -> &str {
        self.sys.name()
    }

    fn state_name(&self, index: usize) -> String {
        state_variable_name(self.sys, index)
    }

    fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&Energy, OdeError> {
        self.derivative(t, x, rate)?;
        let n = self.data.n_q;
        self.data.energy = self.sys.energy(&x[..n], &x[n..]);
        Ok(&self.data.energy)
    }
}

/// Rows of a musculoskeletal simulation carry the [`Outputs`] at the row's state; Rosenbrock-W
/// uses its stiff Jacobian part ([`crate::musculoskeletal::jacobian`]).
impl Model for MusculoskeletalOde<'_> {
    type Outputs = Outputs;

    fn model_name(&self) -> &str {
        self.system().name()
    }

    fn state_name(&self, index: usize) -> String {
        state_variable_name(self.system(), index)
    }

    fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&Outputs, OdeError> {
        self.derivative(t, x, rate)?;
        Ok(self.outputs())
    }

    fn linearly_implicit(&mut self) -> Option<&mut (dyn LinearlyImplicitOde + '_)> {
        Some(self)
    }

    /// The stimulation's jumps ([`crate::musculoskeletal::Stimulation::breakpoints`]).
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        self.stimulation_breakpoints(t0, t1, out);
    }
}
