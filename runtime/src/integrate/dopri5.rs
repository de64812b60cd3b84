//! Dormand-Prince 5(4) with FSAL, PI step-size control and free fourth-order dense output,
//! after Hairer, Nørsett and Wanner, *Solving Ordinary Differential Equations I*, §II.4-II.6
//! (the coefficients and controller of their `DOPRI5` code).

use std::ops::ControlFlow;

use super::{
    count_step_leader, invalid, non_finite_indices, AdaptiveSettings, IntegrateError,
    IntegrationStats, Ode,
};

// Butcher tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Difference of the fifth- and fourth-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size controller (Hairer's defaults).
const SAFETY: f64 = 0.9;
/// Hairer's `facc1 = 1/fac1`: shrink by at most 5.
const FACC1: f64 = 1.0 / 0.2;
/// Hairer's `facc2 = 1/fac2`: growth by at most 10.
const FACC2: f64 = 1.0 / 10.0;
/// PI (Lund) stabilisation exponent.
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;
/// Shrink factor after a trial step produced non-finite values.
const NON_FINITE_SHRINK: f64 = 0.25;

/// Adaptive Dormand-Prince 5(4) integrator with preallocated stages.
///
/// The settings are plain public fields; change them between calls. The local error of each
/// step, `h Σ eᵢ kᵢ`, is kept below 1 in the RMS norm weighted by
/// `atol + rtol · max(|x_old|, |x_new|)` per component.
#[derive(Clone, Debug)]
pub struct DormandPrince {
    /// Relative tolerance (default 1e-6).
    pub rtol: f64,
    /// Absolute tolerance (default 1e-9).
    pub atol: f64,
    /// First step size; `None` chooses it from the derivative (Hairer's `HINIT`).
    pub h_init: Option<f64>,
    /// Smallest step size before [`IntegrateError::StepSizeUnderflow`] (default 1e-14).
    pub h_min: f64,
    /// Largest step size; `None` means the whole interval.
    pub h_max: Option<f64>,
    /// Most step attempts (accepted plus rejected) per call (default 1,000,000).
    pub max_steps: usize,
    /// When `Some` (of the system's dimension), each step attempt, accepted or rejected, adds
    /// one at the state variable with the largest weighted local error: the variables that
    /// set the step size (`None` by default; counting does not change the steps).
    pub step_leaders: Option<Vec<u64>>,
    dim: usize,
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    k5: Vec<f64>,
    k6: Vec<f64>,
    k7: Vec<f64>,
    y_new: Vec<f64>,
    stage: Vec<f64>,
    error: Vec<f64>,
    dense: Dense,
    interpolated: Vec<f64>,
    /// `k1` holds `f(t0, x0)` for the next call, given by [`DormandPrince::set_initial_rate`].
    start_rate_given: bool,
    /// The PI controller's memory (the last accepted step's error norm), continued by a call
    /// with [`DormandPrince::h_init`] set (a continuation of the last call's trajectory, as
    /// the simulation driver's calls between rows are) and reset by one without.
    fac_old: f64,
}

/// The PI controller's memory at the start of a trajectory.
const FAC_OLD_START: f64 = 1e-4;

/// Coefficients of the dense output over the last accepted step.
#[derive(Clone, Debug)]
struct Dense {
    t_old: f64,
    h: f64,
    r1: Vec<f64>,
    r2: Vec<f64>,
    r3: Vec<f64>,
    r4: Vec<f64>,
    r5: Vec<f64>,
}

impl Dense {
    /// Fourth-order interpolant at `t` within the last step, into `out`.
    fn eval(&self, t: f64, out: &mut [f64]) {
        let s = (t - self.t_old) / self.h;
        let s1 = 1.0 - s;
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.r1[i]
                + s * (self.r2[i] + s1 * (self.r3[i] + s * (self.r4[i] + s1 * self.r5[i])));
        }
    }
}

/// The settings checked once per call.
#[derive(Clone, Copy)]
struct Settings {
    rtol: f64,
    atol: f64,
    h_init: Option<f64>,
    h_min: f64,
    h_max: f64,
    max_steps: usize,
    /// `k1` already holds `f(t0, x0)` ([`DormandPrince::set_initial_rate`]).
    rate_given: bool,
}

impl DormandPrince {
    /// Stages for a system of `dim` components, with the default settings.
    pub fn new(dim: usize) -> Self {
        let v = || vec![0.0; dim];
        DormandPrince {
            rtol: 1e-6,
            atol: 1e-9,
            h_init: None,
            h_min: 1e-14,
            h_max: None,
            max_steps: 1_000_000,
            step_leaders: None,
            dim,
            k1: v(),
            k2: v(),
            k3: v(),
            k4: v(),
            k5: v(),
            k6: v(),
            k7: v(),
            y_new: v(),
            stage: v(),
            error: v(),
            dense: Dense {
                t_old: 0.0,
                h: 1.0,
                r1: v(),
                r2: v(),
                r3: v(),
                r4: v(),
                r5: v(),
            },
            interpolated: v(),
            start_rate_given: false,
            fac_old: FAC_OLD_START,
        }
    }

    /// Dimension the stages were made for.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Use `rate` as `f(t0, x0)` in the next [`integrate`](DormandPrince::integrate) or
    /// [`integrate_to_grid`](DormandPrince::integrate_to_grid) call instead of evaluating it,
    /// when the caller has just evaluated the model at the start (for outputs, say). Only that
    /// next call uses it.
    pub fn set_initial_rate(&mut self, rate: &[f64]) {
        self.k1.copy_from_slice(rate);
        self.start_rate_given = true;
    }

    /// Integrate `x` from `t0` to `t1 ≥ t0`. The observer sees `(t0, x0)` and then every
    /// accepted step `(t, x)`; returning `ControlFlow::Break(())` stops the integration with
    /// `x` at that step and `stopped_early` set. On error `x` holds the last accepted state.
    pub fn integrate<O: Ode + ?Sized>(
        &mut self,
        ode: &mut O,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        observer: &mut dyn FnMut(f64, &[f64]) -> ControlFlow<()>,
    ) -> Result<IntegrationStats, IntegrateError> {
        let rate_given = std::mem::replace(&mut self.start_rate_given, false);
        let settings = self.settings(ode, t0, t1, x)?;
        if observer(t0, x).is_break() {
            return Ok(IntegrationStats {
                t_end: t0,
                stopped_early: true,
                ..Default::default()
            });
        }
        let settings = Settings {
            rate_given,
            ..settings
        };
        self.drive(ode, settings, t0, t1, x, &mut |_, t, x| observer(t, x))
    }

    /// Integrate `x` from `t0` to the last of `times` (sorted, none before `t0`), calling the
    /// observer with `(index, times[index], state)` for every output time, the state from the
    /// dense output (exact at step ends). Break stops the integration after that output, with
    /// `x` at the end of the step that contains it. On error `x` holds the last accepted
    /// state; the outputs up to it have been delivered.
    #[allow(clippy::type_complexity)]
    pub fn integrate_to_grid<O: Ode + ?Sized>(
        &mut self,
        ode: &mut O,
        t0: f64,
        times: &[f64],
        x: &mut [f64],
        observer: &mut dyn FnMut(usize, f64, &[f64]) -> ControlFlow<()>,
    ) -> Result<IntegrationStats, IntegrateError> {
        let rate_given = std::mem::replace(&mut self.start_rate_given, false);
        let Some(&t1) = times.last() else {
            return Ok(IntegrationStats {
                t_end: t0,
                ..Default::default()
            });
        };
        for (i, &t) in times.iter().enumerate() {
            if !t.is_finite() || t < t0 || (i > 0 && t < times[i - 1]) {
                return Err(invalid(format!(
                    "output time {i} ({t}) is not finite, before t0 = {t0} or before the previous one"
                )));
            }
        }
        let settings = self.settings(ode, t0, t1, x)?;
        let mut next = 0;
        while next < times.len() && times[next] <= t0 {
            if observer(next, times[next], x).is_break() {
                return Ok(IntegrationStats {
                    t_end: t0,
                    stopped_early: true,
                    ..Default::default()
                });
            }
            next += 1;
        }
        let mut interpolated = std::mem::take(&mut self.interpolated);
        let settings = Settings {
            rate_given,
            ..settings
        };
        let result = self.drive(ode, settings, t0, t1, x, &mut |dense, t, x| {
            while next < times.len() && times[next] <= t {
                let state = if times[next] == t {
                    x
                } else {
                    dense.eval(times[next], &mut interpolated);
                    &interpolated[..]
                };
                if observer(next, times[next], state).is_break() {
                    return ControlFlow::Break(());
                }
                next += 1;
            }
            ControlFlow::Continue(())
        });
        self.interpolated = interpolated;
        result
    }

    fn settings<O: Ode + ?Sized>(
        &self,
        ode: &O,
        t0: f64,
        t1: f64,
        x: &[f64],
    ) -> Result<Settings, IntegrateError> {
        let h_max = AdaptiveSettings {
            rtol: self.rtol,
            atol: self.atol,
            h_init: self.h_init,
            h_min: self.h_min,
            h_max: self.h_max,
        }
        .check(self.dim, ode.dim(), x.len(), t0, t1)?;
        Ok(Settings {
            rtol: self.rtol,
            atol: self.atol,
            h_init: self.h_init,
            h_min: self.h_min,
            h_max,
            max_steps: self.max_steps,
            rate_given: false,
        })
    }

    /// The stepping loop; `on_accept(dense, t, x)` after every accepted step.
    #[allow(clippy::type_complexity)]
    fn drive<O: Ode + ?Sized>(
        &mut self,
        ode: &mut O,
        settings: Settings,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        on_accept: &mut dyn FnMut(&Dense, f64, &[f64]) -> ControlFlow<()>,
    ) -> Result<IntegrationStats, IntegrateError> {
        let mut stats = IntegrationStats {
            t_end: t0,
            ..Default::default()
        };
        let bad = non_finite_indices(x);
        if !bad.is_empty() {
            return Err(IntegrateError::NonFinite {
                t: t0,
                indices: bad,
            });
        }
        if t1 == t0 {
            return Ok(stats);
        }
        let mut t = t0;
        let ode_error = |t: f64| move |source| IntegrateError::Ode { t, source };
        if !settings.rate_given {
            ode.derivative(t, x, &mut self.k1).map_err(ode_error(t))?;
            stats.evaluations += 1;
        }
        let bad = non_finite_indices(&self.k1);
        if !bad.is_empty() {
            return Err(IntegrateError::NonFinite { t, indices: bad });
        }
        // A call with a first step given continues the last one's controller: integrating
        // one step per call then takes the same steps as one call over them all.
        let mut fac_old = if settings.h_init.is_some() {
            self.fac_old
        } else {
            FAC_OLD_START
        };
        let mut h = match settings.h_init {
            Some(h) => h,
            None => self.initial_step(ode, &settings, t, x, &mut stats)?,
        }
        .min(settings.h_max);
        let mut last_rejected = false;
        let mut attempts = 0;
        loop {
            if attempts >= settings.max_steps {
                return Err(IntegrateError::TooManySteps {
                    t,
                    max_steps: settings.max_steps,
                });
            }
            if h < settings.h_min || 0.1 * h <= t.abs() * f64::EPSILON {
                return Err(IntegrateError::StepSizeUnderflow { t, h });
            }
            let last = t + 1.01 * h >= t1;
            let wanted = h;
            if last {
                h = t1 - t;
            }
            attempts += 1;
            self.trial_step(ode, t, h, x).map_err(ode_error(t))?;
            stats.evaluations += 6;
            let err = self.error_norm(&settings, x);
            if let Some(counts) = &mut self.step_leaders {
                count_step_leader(
                    counts,
                    &self.error,
                    x,
                    &self.y_new,
                    settings.atol,
                    settings.rtol,
                );
            }
            if !err.is_finite() {
                // Overflow or NaN somewhere in the stages: shrink hard and retry.
                stats.rejected += 1;
                last_rejected = true;
                let h_new = h * NON_FINITE_SHRINK;
                if h_new < settings.h_min || 0.1 * h_new <= t.abs() * f64::EPSILON {
                    let mut indices = non_finite_indices(&self.y_new);
                    if indices.is_empty() {
                        indices = non_finite_indices(&self.error);
                    }
                    return Err(IntegrateError::NonFinite { t, indices });
                }
                h = h_new;
                continue;
            }
            let fac11 = err.powf(EXPO1);
            if err <= 1.0 {
                // Accept, with the PI controller's proposal for the next step.
                let fac = (fac11 / fac_old.powf(BETA) / SAFETY).clamp(FACC2, FACC1);
                let mut h_new = h / fac;
                fac_old = err.max(1e-4);
                self.fac_old = fac_old;
                self.fill_dense(t, h, x);
                std::mem::swap(&mut self.k1, &mut self.k7);
                x.copy_from_slice(&self.y_new);
                t = if last { t1 } else { t + h };
                stats.accepted += 1;
                stats.t_end = t;
                stats.last_step = h;
                h_new = h_new.min(settings.h_max);
                if last_rejected {
                    h_new = h_new.min(h);
                }
                last_rejected = false;
                // The proposal for a continuation (also after an observer's break); a last
                // step shortened to land on t1 keeps the step it would have taken.
                stats.next_step = if last { wanted } else { h_new };
                if on_accept(&self.dense, t, x).is_break() {
                    stats.stopped_early = t < t1;
                    return Ok(stats);
                }
                if last {
                    return Ok(stats);
                }
                h = h_new;
            } else {
                stats.rejected += 1;
                last_rejected = true;
                h /= (fac11 / SAFETY).min(FACC1);
            }
        }
    }

    /// Stages 2 to 7 from `x` at `t` with step `h` (stage 1 in `k1`), the new state in
    /// `y_new` and the local error estimate in `error`.
    fn trial_step<O: Ode + ?Sized>(
        &mut self,
        ode: &mut O,
        t: f64,
        h: f64,
        x: &[f64],
    ) -> Result<(), super::OdeError> {
        let n = self.dim;
        let DormandPrince {
            k1,
            k2,
            k3,
            k4,
            k5,
            k6,
            k7,
            y_new,
            stage,
            error,
            ..
        } = self;
        for i in 0..n {
            stage[i] = x[i] + h * A21 * k1[i];
        }
        ode.derivative(t + C2 * h, stage, k2)?;
        for i in 0..n {
            stage[i] = x[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        ode.derivative(t + C3 * h, stage, k3)?;
        for i in 0..n {
            stage[i] = x[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        ode.derivative(t + C4 * h, stage, k4)?;
        for i in 0..n {
            stage[i] = x[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        ode.derivative(t + C5 * h, stage, k5)?;
        for i in 0..n {
            stage[i] =
                x[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        ode.derivative(t + h, stage, k6)?;
        for i in 0..n {
            y_new[i] =
                x[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        ode.derivative(t + h, y_new, k7)?;
        for i in 0..n {
            error[i] =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        Ok(())
    }

    /// Weighted RMS norm of the error estimate; non-finite if any value is.
    fn error_norm(&self, settings: &Settings, x: &[f64]) -> f64 {
        let mut sum = 0.0;
        for ((&x_old, &x_new), &error) in x.iter().zip(&self.y_new).zip(&self.error) {
            let scale = settings.atol + settings.rtol * x_old.abs().max(x_new.abs());
            let e = error / scale;
            sum += e * e;
            if !x_new.is_finite() {
                return f64::NAN;
            }
        }
        (sum / self.dim.max(1) as f64).sqrt()
    }

    /// Dense-output coefficients of the accepted step from `(t, x)` to `(t + h, y_new)`.
    fn fill_dense(&mut self, t: f64, h: f64, x: &[f64]) {
        let DormandPrince {
            k1,
            k3,
            k4,
            k5,
            k6,
            k7,
            y_new,
            dense,
            ..
        } = self;
        dense.t_old = t;
        dense.h = h;
        for i in 0..x.len() {
            let difference = y_new[i] - x[i];
            let b_spline = h * k1[i] - difference;
            dense.r1[i] = x[i];
            dense.r2[i] = difference;
            dense.r3[i] = b_spline;
            dense.r4[i] = difference - h * k7[i] - b_spline;
            dense.r5[i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
    }

    /// Hairer's starting step: an explicit Euler step of size `h₀` probes the second
    /// derivative, and the step makes the local error of order 5 about `0.01`.
    fn initial_step<O: Ode + ?Sized>(
        &mut self,
        ode: &mut O,
        settings: &Settings,
        t: f64,
        x: &[f64],
        stats: &mut IntegrationStats,
    ) -> Result<f64, IntegrateError> {
        let scale = |y: f64| settings.atol + settings.rtol * y.abs();
        let mut dnf = 0.0;
        let mut dny = 0.0;
        for (&xi, &fi) in x.iter().zip(&self.k1) {
            let sk = scale(xi);
            dnf += (fi / sk).powi(2);
            dny += (xi / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(settings.h_max);
        for ((stage, &xi), &fi) in self.stage.iter_mut().zip(x).zip(&self.k1) {
            *stage = xi + h * fi;
        }
        ode.derivative(t + h, &self.stage, &mut self.k2)
            .map_err(|source| IntegrateError::Ode { t, source })?;
        stats.evaluations += 1;
        let mut der2 = 0.0;
        for ((&xi, &f0), &f1) in x.iter().zip(&self.k1).zip(&self.k2) {
            der2 += ((f1 - f0) / scale(xi)).powi(2);
        }
        let der2 = der2.sqrt() / h;
        if !der2.is_finite() {
            // The probe left the region where the model is finite; start small and let the
            // step control take over.
            return Ok(h * 1e-3);
        }
        let der12 = der2.max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(0.2)
        };
        Ok((100.0 * h).min(h1).min(settings.h_max))
    }
}
