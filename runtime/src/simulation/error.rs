//! Why a simulation stopped before its end, and what it counted when it did not.

/// Why a simulation stopped before its end. Every variant with a time `t` leaves the state at
/// the last good state, at `t`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimulationError {
    /// The settings, or the state's length, cannot be simulated.
    #[error("invalid simulation settings: {0}")]
    Invalid(String),
    /// Every retry of the step after `t` gave non-finite values in `variables` (state variable
    /// names, [`super::Model::state_name`]). Within a step a NaN spreads through the coupled
    /// equations, so `fastest` also names the variables changing fastest at the last good
    /// state; `cause` is the model's own last complaint about an evaluation, if it made one.
    #[error(
        "simulation of `{model}` diverged after t = {t} s: non-finite {} in the next step{}{}",
        list_variables(.variables),
        fastest_note(.fastest),
        .cause.as_ref().map(|c| format!(" ({c})")).unwrap_or_default()
    )]
    Diverged {
        model: String,
        t: f64,
        variables: Vec<String>,
        fastest: Vec<String>,
        cause: Option<String>,
    },
    /// The integrator gave up at `t` for another reason (step size underflow, too many steps,
    /// a model error). `fastest` names the state variables changing fastest at the last good
    /// state, relative to the tolerances: where a blow-up that has not yet overflowed, or a
    /// stiff component, is.
    #[error(
        "simulation of `{model}` stopped at t = {t} s: {message}{}",
        fastest_note(.fastest)
    )]
    Failed {
        model: String,
        t: f64,
        message: String,
        fastest: Vec<String>,
    },
    /// The sink asked to stop at `t` (for example, it could not write).
    #[error("simulation of `{model}` stopped by its output at t = {t} s")]
    Stopped { model: String, t: f64 },
}

impl SimulationError {
    /// Time of the last good state, when the error has one.
    pub fn time(&self) -> Option<f64> {
        match self {
            SimulationError::Invalid(_) => None,
            SimulationError::Diverged { t, .. }
            | SimulationError::Failed { t, .. }
            | SimulationError::Stopped { t, .. } => Some(*t),
        }
    }
}

/// At most eight names, then how many more.
fn list_variables(names: &[String]) -> String {
    const SHOWN: usize = 8;
    if names.len() <= SHOWN {
        names.join(", ")
    } else {
        format!(
            "{} and {} more state variables",
            names[..SHOWN].join(", "),
            names.len() - SHOWN
        )
    }
}

fn fastest_note(fastest: &[String]) -> String {
    if fastest.is_empty() {
        String::new()
    } else {
        format!("; fastest-changing state variables: {}", fastest.join(", "))
    }
}

/// Counters of a simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimulationStats {
    /// Accepted integration steps.
    pub accepted: usize,
    /// Rejected step attempts (error too large, or non-finite values).
    pub rejected: usize,
    /// Model derivative evaluations: the integrator's and one per row (the rows' outputs;
    /// the adaptive methods start the next interval from that evaluation).
    pub evaluations: usize,
    /// Rows delivered to the sink.
    pub rows: usize,
    /// Time of the last row (s).
    pub t_end: f64,
}

/// One state variable's part in setting a run's step size
/// ([`crate::simulation::Simulator::ranked_step_leaders`]).
#[derive(Clone, Debug, PartialEq)]
pub struct StepLeader {
    /// The state variable ([`crate::simulation::Model::state_name`]).
    pub variable: String,
    /// Step attempts, accepted or rejected, whose largest weighted local error was in it.
    pub attempts: u64,
    /// `attempts` over all the run's step attempts.
    pub share: f64,
}
