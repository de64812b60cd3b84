//! Ordinary differential equation integrators: classical fixed-step Runge-Kutta ([`Rk4`]),
//! adaptive Dormand-Prince 5(4) with dense output ([`DormandPrince`]), and, for stiff models,
//! the adaptive Rosenbrock-W method ROS34PW2 ([`RosenbrockW`]) with a model-supplied Jacobian
//! approximation ([`LinearlyImplicitOde`]).
//!
//! All allocate their stage storage once, in `new(dim)`, and never again per step. A model
//! implements [`Ode`]; its `derivative` may fail with an [`OdeError`] (for example a singular
//! mass matrix), which the integrators pass on without losing the last good state.

mod dopri5;
mod rk4;
mod rosenbrock;

pub use dopri5::DormandPrince;
pub use rk4::Rk4;
pub use rosenbrock::{FiniteDifferenceJacobian, LinearlyImplicitOde, RosenbrockW};

/// A first-order system `x' = f(t, x)` of fixed dimension.
pub trait Ode {
    /// Number of state components.
    fn dim(&self) -> usize;
    /// Write `f(t, x)` into `dxdt` (`x.len() == dxdt.len() == self.dim()`).
    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError>;
}

impl<T: Ode + ?Sized> Ode for &mut T {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        (**self).derivative(t, x, dxdt)
    }
}

/// A model's report that it cannot evaluate its derivative at the given state.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct OdeError {
    pub message: String,
}

impl OdeError {
    pub fn new(message: impl Into<String>) -> Self {
        OdeError {
            message: message.into(),
        }
    }
}

/// Why an adaptive integration stopped before its end time. In every case the state passed
/// to the integrator holds the last accepted state, at the time `t` the variant reports.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// The step size the error control asks for fell below `h_min`, or below what the
    /// floating-point resolution of `t` allows.
    #[error("step size underflow at t = {t}: step {h:e} is too small")]
    StepSizeUnderflow { t: f64, h: f64 },
    /// Every trial step from the last good state, down to the minimum step size, produced
    /// non-finite values in these state components (or the state itself, or its derivative,
    /// is not finite at `t`).
    #[error("non-finite state at t = {t} in component(s) {indices:?}")]
    NonFinite { t: f64, indices: Vec<usize> },
    /// The model's derivative failed during a step starting at `t`.
    #[error("model error in the step from t = {t}: {source}")]
    Ode { t: f64, source: OdeError },
    /// `max_steps` step attempts did not reach the end time.
    #[error("more than {max_steps} steps taken, stopped at t = {t}")]
    TooManySteps { t: f64, max_steps: usize },
    /// The request itself is invalid (dimensions, times, tolerances).
    #[error("invalid integration request: {message}")]
    InvalidInput { message: String },
}

/// Counters of one adaptive integration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IntegrationStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected step attempts (error too large or non-finite values).
    pub rejected: usize,
    /// Derivative evaluations.
    pub evaluations: usize,
    /// Time of the returned state.
    pub t_end: f64,
    /// Whether the observer stopped the integration before the end time.
    pub stopped_early: bool,
    /// Size of the last accepted step (0 if none).
    pub last_step: f64,
    /// The step size the controller proposes next (0 if none): the `h_init` for a
    /// continuation. A last step shortened to land on the end time does not shrink it.
    pub next_step: f64,
}

/// Count one step attempt in `counts` at the component whose weighted local error
/// `|error_k| / (atol + rtol·max(|x_old_k|, |x_new_k|))` is largest (a non-finite one wins):
/// the variable that set this step's size. The integrators do it when asked
/// ([`RosenbrockW::step_leaders`], [`DormandPrince::step_leaders`]); their steps do not change.
pub(crate) fn count_step_leader(
    counts: &mut [u64],
    error: &[f64],
    x_old: &[f64],
    x_new: &[f64],
    atol: f64,
    rtol: f64,
) {
    let mut leader = None;
    let mut largest = -1.0;
    for (k, ((&e, &a), &b)) in error.iter().zip(x_old).zip(x_new).enumerate() {
        let weighted = (e / (atol + rtol * a.abs().max(b.abs()))).abs();
        if !weighted.is_finite() || !b.is_finite() {
            leader = Some(k);
            break;
        }
        if weighted > largest {
            largest = weighted;
            leader = Some(k);
        }
    }
    if let Some(count) = leader.and_then(|k| counts.get_mut(k)) {
        *count += 1;
    }
}

pub(crate) fn invalid(message: String) -> IntegrateError {
    IntegrateError::InvalidInput { message }
}

/// Whether every component of `values` is finite. `v · 0` is ±0 for a finite `v` and NaN for
/// an infinite or NaN one, so the sums stay 0 exactly when all are finite; four independent
/// partial sums without early exit let the compiler vectorise the loop (this check runs on
/// the state at every derivative evaluation).
pub fn all_finite(values: &[f64]) -> bool {
    let chunks = values.chunks_exact(4);
    let mut acc = [0.0; 4];
    for v in chunks.remainder() {
        acc[0] += v * 0.0;
    }
    for c in chunks {
        for i in 0..4 {
            acc[i] += c[i] * 0.0;
        }
    }
    (acc[0] + acc[1] + acc[2] + acc[3]) == 0.0
}

/// Indices of the non-finite components of `values`.
pub(crate) fn non_finite_indices(values: &[f64]) -> Vec<usize> {
    // The common case (checked at every step) without the index loop.
    if all_finite(values) {
        return Vec::new();
    }
    (0..values.len())
        .filter(|&i| !values[i].is_finite())
        .collect()
}

/// The settings of an adaptive integration, as the integrators' public fields hold them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AdaptiveSettings {
    pub rtol: f64,
    pub atol: f64,
    pub h_init: Option<f64>,
    pub h_min: f64,
    pub h_max: Option<f64>,
}

impl AdaptiveSettings {
    /// Checks a request to integrate a model of dimension `ode_dim` from state length `x_len`
    /// over `[t0, t1]` with stages made for `dim`; returns the largest step (`h_max`, or the
    /// whole interval).
    pub(crate) fn check(
        &self,
        dim: usize,
        ode_dim: usize,
        x_len: usize,
        t0: f64,
        t1: f64,
    ) -> Result<f64, IntegrateError> {
        if ode_dim != dim || x_len != dim {
            return Err(invalid(format!(
                "integrator made for dimension {dim}, model has {ode_dim} and state {x_len}"
            )));
        }
        if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
            return Err(invalid(format!(
                "need finite t0 <= t1, got t0 = {t0}, t1 = {t1}"
            )));
        }
        let tolerance_ok = self.rtol.is_finite()
            && self.atol.is_finite()
            && self.rtol >= 0.0
            && self.atol >= 0.0
            && self.rtol + self.atol > 0.0;
        if !tolerance_ok {
            return Err(invalid(format!(
                "tolerances must be finite, non-negative and not both zero: rtol = {}, atol = {}",
                self.rtol, self.atol
            )));
        }
        let h_max = self.h_max.unwrap_or(t1 - t0);
        if (h_max.is_nan() || h_max <= 0.0) && t1 > t0 {
            return Err(invalid(format!("h_max must be positive, got {h_max}")));
        }
        if let Some(h) = self.h_init {
            if !h.is_finite() || h <= 0.0 {
                return Err(invalid(format!("h_init must be positive, got {h}")));
            }
        }
        if self.h_min.is_nan() || self.h_min < 0.0 {
            return Err(invalid(format!(
                "h_min must be non-negative, got {}",
                self.h_min
            )));
        }
        Ok(h_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_finds_any_infinite_or_nan_component() {
        for len in 0..11 {
            let finite: Vec<f64> = (0..len).map(|i| (i as f64 - 4.0) * 1e300).collect();
            assert!(all_finite(&finite), "{finite:?}");
            for at in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut v = finite.clone();
                    v[at] = bad;
                    assert!(!all_finite(&v), "{v:?}");
                }
            }
        }
        // Large finite values whose differences would overflow are still finite.
        assert!(all_finite(&[
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE,
            0.0,
            -0.0
        ]));
    }
}
