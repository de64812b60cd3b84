//! What a simulation is asked to do: its duration, output grid, integration method and
//! tolerances ([`Settings`]), checked once by [`Settings::check`].

use super::error::SimulationError;

/// The integration method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Adaptive Rosenbrock-W ROS34PW2 (order 3), for stiff models: the model supplies the stiff
    /// part of its Jacobian ([`crate::integrate::LinearlyImplicitOde`], returned by
    /// [`super::Model::linearly_implicit`]). The default.
    RosenbrockW,
    /// Adaptive explicit Dormand-Prince 5(4).
    DormandPrince,
    /// Classical Runge-Kutta with a fixed step (s). Within an output interval the steps are
    /// equal and at most `step`; with [`Output::EveryStep`] they are `step`, the last one
    /// shortened to end at the duration.
    Rk4 { step: f64 },
}

impl Method {
    /// A short name for messages: `rosenbrock`, `dopri5`, `rk4`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::RosenbrockW => "rosenbrock",
            Method::DormandPrince => "dopri5",
            Method::Rk4 { .. } => "rk4",
        }
    }
}

/// When rows are delivered to the sink.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Output {
    /// At `0, dt, 2 dt, ...` and at the duration ([`super::OutputGrid`]). The integration
    /// restarts at every output time (keeping its step size), so every row is an integrated
    /// state, not an interpolant.
    Interval(f64),
    /// After every accepted step (and at t = 0).
    EveryStep,
}

/// Settings of one simulation from t = 0 to `duration`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// End time (s).
    pub duration: f64,
    /// The output grid.
    pub output: Output,
    /// The integration method.
    pub method: Method,
    /// Relative tolerance of the adaptive methods.
    pub rtol: f64,
    /// Absolute tolerance of the adaptive methods.
    pub atol: f64,
    /// Largest step of the adaptive methods (s); `None`: the output interval (or the whole
    /// duration with [`Output::EveryStep`]).
    pub max_step: Option<f64>,
    /// Rosenbrock-W: accepted steps one Jacobian approximation `W` serves (1: renewed every
    /// step, the default). Above 1 the factorisation of `I − hγW` is also kept while the
    /// step changes by less than [`REUSED_SHIFT_TOLERANCE`] ([`crate::integrate::RosenbrockW`]).
    pub jacobian_reuse: usize,
    /// Stop the integrator at the model's breakpoints ([`super::Model::breakpoints`]: the
    /// times its right-hand side jumps, such as the edges of rectangular stimulation pulses)
    /// and start again from a fresh evaluation there, instead of letting a step straddle the
    /// jump (which the error control rejects until a step ends near it). Applies to an output
    /// grid ([`Output::Interval`]; [`Output::EveryStep`] ignores it). Off by default: it
    /// changes the trajectory against a run without it.
    pub stop_at_breakpoints: bool,
}

/// The relative change of the Rosenbrock-W step within which a kept `W`'s factorisation is
/// reused when [`Settings::jacobian_reuse`] is above 1.
pub const REUSED_SHIFT_TOLERANCE: f64 = 0.2;

impl Default for Settings {
    /// The thesis's walking simulation: 1.68 s, rows every 2 ms, Rosenbrock-W at rtol 1e-4,
    /// atol 1e-6 ([`Settings::musculoskeletal`]).
    fn default() -> Self {
        Settings::musculoskeletal(1.68)
    }
}

impl Settings {
    /// The settings for a musculoskeletal model: rows every 2 ms, Rosenbrock-W at rtol 1e-4,
    /// atol 1e-6, a new Jacobian approximation every step. On kudo2seg falling from standing
    /// at constant stimulation 0.05 that tolerance keeps every coordinate within 1.6e-4 rad
    /// (0.009°) or m of a Dormand-Prince reference at rtol 1e-9 at all 841 rows of the 1.68 s
    /// (rtol 1e-3: 5.0e-4, with `jacobian_reuse` 4: 7.8e-4; rtol 1e-5: 2.0e-5; rtol 1e-6:
    /// 3.8e-6; `profile_msk accuracy` in `benches/examples`, since the lumbar erectors'
    /// `tendon_reference_length`: before it 2.0e-3 at rtol 1e-4).
    pub fn musculoskeletal(duration: f64) -> Self {
        Settings {
            duration,
            output: Output::Interval(0.002),
            method: Method::RosenbrockW,
            rtol: 1e-4,
            atol: 1e-6,
            max_step: None,
            jacobian_reuse: 1,
            stop_at_breakpoints: false,
        }
    }

    /// The settings for a passive model (no muscles): rows every 2 ms, Dormand-Prince at rtol
    /// 1e-8, atol 1e-10, tight enough to check energy conservation.
    pub fn passive(duration: f64) -> Self {
        Settings {
            duration,
            output: Output::Interval(0.002),
            method: Method::DormandPrince,
            rtol: 1e-8,
            atol: 1e-10,
            max_step: None,
            jacobian_reuse: 1,
            stop_at_breakpoints: false,
        }
    }

    /// Refuse settings no simulation can run with, naming the setting and its value.
    pub fn check(&self) -> Result<(), SimulationError> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let bad = |m: String| Err(SimulationError::Invalid(m));
        if !positive(self.duration) {
            return bad(format!(
                "the duration must be a positive number of seconds, got {}",
                self.duration
            ));
        }
        if let Output::Interval(dt) = self.output {
            if !positive(dt) {
                return bad(format!(
                    "the output interval must be a positive number of seconds, got {dt}"
                ));
            }
            if self.duration / dt > 1e8 {
                return bad(format!(
                    "the output interval {dt} s would give more than 1e8 rows over {} s",
                    self.duration
                ));
            }
        }
        match self.method {
            Method::Rk4 { step } => {
                if !positive(step) {
                    return bad(format!(
                        "the rk4 step must be a positive number of seconds, got {step}"
                    ));
                }
                if self.duration / step > 1e9 {
                    return bad(format!(
                        "the rk4 step {step} s would take more than 1e9 steps over {} s",
                        self.duration
                    ));
                }
            }
            Method::RosenbrockW | Method::DormandPrince => {
                if !positive(self.rtol) || !positive(self.atol) {
                    return bad(format!(
                        "the tolerances must be positive, got rtol {} and atol {}",
                        self.rtol, self.atol
                    ));
                }
            }
        }
        if self.jacobian_reuse == 0 {
            return bad(
                "the Jacobian reuse must be at least 1 step (1: a new W at every step)".into(),
            );
        }
        if let Some(h) = self.max_step {
            if !positive(h) {
                return bad(format!(
                    "the largest step must be a positive number of seconds, got {h}"
                ));
            }
        }
        Ok(())
    }
}
