//! Adaptive linearly implicit Runge-Kutta integration: the Rosenbrock-W method ROS34PW2 of
//! Rang and Angermann (2005), order 3 with an embedded order-2 solution, for stiff systems.
//!
//! A Rosenbrock method replaces the Newton iterations of an implicit Runge-Kutta method by one
//! linear solve per stage with the matrix `I − hγ·W`, `W ≈ ∂f/∂x`. A *W-method* keeps its
//! order for **any** matrix `W`: `W` only decides which stiff components are damped
//! implicitly. That is what makes it fit structured models: a musculoskeletal model supplies
//! the cheap, structured part of its Jacobian that holds the stiffness (contact damping and
//! stiffness through the mass matrix, the tendons' coupling of CE lengths and joints, the
//! muscle states' diagonals) and solves with it in its own way ([`LinearlyImplicitOde`]);
//! everything it leaves out is integrated explicitly, to third order. With `W = 0` the method
//! is an explicit third-order Runge-Kutta method.
//!
//! The stages are computed in the transformed form of Hairer and Wanner (*Solving Ordinary
//! Differential Equations II*, §IV.7, eq. 7.25), which needs no products with `W`:
//!
//! ```text
//! (I − hγW) U_i = hγ · ( f(t + c_i h, x + Σ_{j<i} a_ij U_j) + Σ_{j<i} (c_ij / h) U_j )
//! x_new = x + Σ m_i U_i,      error = Σ (m_i − m̂_i) U_i
//! ```
//!
//! with `a = α Γ⁻¹`, `C = diag(1/γ) − Γ⁻¹`, `m = b Γ⁻¹` from the published `(α, Γ, b, b̂)`.
//! Time enters only through the stage times (the time derivative of `f` is approximated by
//! zero, which a W-method allows). The method is stiffly accurate (`x_new` is the last stage's
//! argument plus its own correction) and L-stable for the exact Jacobian. Four derivative
//! evaluations and one [`LinearlyImplicitOde::update_jacobian`] per step; a retry after a
//! rejection reuses `f(t, x)` and `W` (three evaluations), a caller that has just evaluated
//! the model at the start can pass that rate ([`RosenbrockW::set_initial_rate`]).
//! [`RosenbrockW::jacobian_reuse`] keeps one `W` for several steps, and
//! [`RosenbrockW::shift_tolerance`] keeps the model's factorisation across steps of nearly
//! equal size (a W-method stays exact with the scaled `W`): on kudo2seg at rtol 1e-3, where
//! the 2 ms output grid caps most steps, 4 steps and 20 % save 14 % of the instructions of
//! the 1.68 s simulation for 6 % more steps; at the default rtol 1e-4 at most 4 %, so the
//! default renews `W` at every step (BENCHMARKS.md, "Speed"). The
//! step-size control is the classical `h·0.9·err^(−1/3)` (a PI controller took more steps on the musculoskeletal model).
//!
//! [`FiniteDifferenceJacobian`] makes any small [`Ode`] usable with a dense forward-difference
//! Jacobian and an LU solve.

// The coefficients as published; index loops mirror the formulas.
#![allow(clippy::excessive_precision, clippy::needless_range_loop)]

use std::ops::ControlFlow;

use super::{
    count_step_leader, non_finite_indices, AdaptiveSettings, IntegrateError, IntegrationStats, Ode,
    OdeError,
};

/// An [`Ode`] that can solve linear systems with an approximation `W ≈ ∂f/∂x` of its Jacobian.
pub trait LinearlyImplicitOde: Ode {
    /// Prepare `W` at `(t, x)`. The integrator calls this when it needs a new `W` (by default
    /// once per accepted step), immediately after `derivative(t, x)` returned `fx`, so the
    /// model's last evaluation is at `(t, x)`.
    fn update_jacobian(&mut self, t: f64, x: &[f64], fx: &[f64]) -> Result<(), OdeError>;
    /// Overwrite `v` with the solution `z` of `(I − c·W) z = v`, for the `W` of the last
    /// [`update_jacobian`](LinearlyImplicitOde::update_jacobian) and a shift `c = hγ > 0`
    /// (the same for every stage of a step, so a factorisation can be kept until it changes).
    fn solve_shifted(&mut self, c: f64, v: &mut [f64]) -> Result<(), OdeError>;
}

impl<T: LinearlyImplicitOde + ?Sized> LinearlyImplicitOde for &mut T {
    fn update_jacobian(&mut self, t: f64, x: &[f64], fx: &[f64]) -> Result<(), OdeError> {
        (**self).update_jacobian(t, x, fx)
    }
    fn solve_shifted(&mut self, c: f64, v: &mut [f64]) -> Result<(), OdeError> {
        (**self).solve_shifted(c, v)
    }
}

/// `γ` of ROS34PW2.
const GAMMA: f64 = 0.435_866_521_508_459;
/// Published coefficients (Rang and Angermann 2005, table of ROS34PW2): `α_ij`, `γ_ij`
/// (`i > j`), the weights `b` and the embedded weights `b̂`.
const ALPHA: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.871_733_043_016_918_01, 0.0, 0.0, 0.0],
    [
        0.844_570_600_153_694_23,
        -0.112_990_642_364_841_85,
        0.0,
        0.0,
    ],
    [0.0, 0.0, 1.0, 0.0],
];
const GAMMA_IJ: [[f64; 4]; 4] = [
    [GAMMA, 0.0, 0.0, 0.0],
    [-0.871_733_043_016_918_01, GAMMA, 0.0, 0.0],
    [
        -0.903_380_570_130_440_82,
        0.054_180_672_388_095_326,
        GAMMA,
        0.0,
    ],
    [
        0.242_123_807_060_953_46,
        -1.223_250_583_904_514_7,
        0.545_260_255_335_102_14,
        GAMMA,
    ],
];
const B: [f64; 4] = [
    0.242_123_807_060_953_46,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102_0,
    GAMMA,
];
const B_HAT: [f64; 4] = [
    0.378_109_031_458_193_69,
    -0.096_042_292_212_423_178,
    0.5,
    0.217_933_260_754_229_5,
];

/// Step-size controller: safety factor, and the largest shrink and growth per step.
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 5.0;
/// Shrink factor after a trial step produced non-finite values.
const NON_FINITE_SHRINK: f64 = 0.25;

/// The transformed coefficients `a`, `C`, `m`, `m − m̂` and the stage times.
#[derive(Clone, Copy, Debug)]
struct Tableau {
    a: [[f64; 4]; 4],
    c: [[f64; 4]; 4],
    m: [f64; 4],
    e: [f64; 4],
    times: [f64; 4],
}

impl Tableau {
    fn ros34pw2() -> Self {
        // Γ is lower triangular: invert by forward substitution.
        let mut inv = [[0.0; 4]; 4];
        for col in 0..4 {
            for i in 0..4 {
                let mut s = if i == col { 1.0 } else { 0.0 };
                for (k, row) in inv.iter().enumerate().take(i) {
                    s -= GAMMA_IJ[i][k] * row[col];
                }
                inv[i][col] = s / GAMMA_IJ[i][i];
            }
        }
        let mut t = Tableau {
            a: [[0.0; 4]; 4],
            c: [[0.0; 4]; 4],
            m: [0.0; 4],
            e: [0.0; 4],
            times: [0.0; 4],
        };
        for i in 0..4 {
            for j in 0..4 {
                t.a[i][j] = (0..4).map(|k| ALPHA[i][k] * inv[k][j]).sum();
                let diag = if i == j { 1.0 / GAMMA_IJ[i][i] } else { 0.0 };
                t.c[i][j] = diag - inv[i][j];
            }
            t.m[i] = (0..4).map(|k| B[k] * inv[k][i]).sum();
            let m_hat: f64 = (0..4).map(|k| B_HAT[k] * inv[k][i]).sum();
            t.e[i] = t.m[i] - m_hat;
            t.times[i] = ALPHA[i].iter().sum();
        }
        t
    }
}

/// Adaptive Rosenbrock-W integrator (ROS34PW2) with preallocated stages.
///
/// Settings are public fields, as in [`super::DormandPrince`]. The local error estimate is
/// kept below 1 in the RMS norm weighted by `atol + rtol · max(|x_old|, |x_new|)`.
#[derive(Clone, Debug)]
pub struct RosenbrockW {
    /// Relative tolerance (default 1e-6).
    pub rtol: f64,
    /// Absolute tolerance (default 1e-9).
    pub atol: f64,
    /// First step size; `None` estimates it from `|x| / |f(x)|`.
    pub h_init: Option<f64>,
    /// Smallest step size before [`IntegrateError::StepSizeUnderflow`] (default 1e-14).
    pub h_min: f64,
    /// Largest step size; `None` means the whole interval.
    pub h_max: Option<f64>,
    /// Most step attempts (accepted plus rejected) per call (default 1,000,000).
    pub max_steps: usize,
    /// Accepted steps one `W` serves (default 1: renewed at every step's start). With more, a
    /// step that starts from a `W` of an earlier step and is rejected renews `W` at its own
    /// start before the retry (one derivative evaluation more).
    pub jacobian_reuse: usize,
    /// While `W` is kept, a step whose shift `hγ` differs from the last one by at most this
    /// fraction solves with the last shift, so the model keeps its factorisation of
    /// `I − c·W` (default 0: only an identical shift). Exact for a W-method: the step then
    /// uses `W' = (c / hγ)·W`, which is as valid a `W` as any.
    pub shift_tolerance: f64,
    /// When `Some` (of the system's dimension), each step attempt, accepted or rejected, adds
    /// one at the state variable with the largest weighted local error: the variables that
    /// set the step size (`None` by default; counting does not change the steps).
    pub step_leaders: Option<Vec<u64>>,
    /// Accepted steps since `W` was renewed (`usize::MAX`: renew at the next step).
    w_age: usize,
    /// The shift of the last factorisation the model made with the current `W`.
    last_shift: Option<f64>,
    dim: usize,
    tableau: Tableau,
    /// `f0` holds `f(t, x)` at the current step's start and `W` is prepared there.
    start_ready: bool,
    /// `f0` was given by the caller ([`RosenbrockW::set_initial_rate`]).
    start_rate_given: bool,
    f0: Vec<f64>,
    stages: [Vec<f64>; 4],
    stage_x: Vec<f64>,
    rhs: Vec<f64>,
    x_new: Vec<f64>,
    error: Vec<f64>,
}

impl RosenbrockW {
    /// Stages for a system of `dim` components, with the default settings.
    pub fn new(dim: usize) -> Self {
        let v = || vec![0.0; dim];
        RosenbrockW {
            rtol: 1e-6,
            atol: 1e-9,
            h_init: None,
            h_min: 1e-14,
            h_max: None,
            max_steps: 1_000_000,
            jacobian_reuse: 1,
            shift_tolerance: 0.0,
            step_leaders: None,
            w_age: usize::MAX,
            last_shift: None,
            dim,
            tableau: Tableau::ros34pw2(),
            start_ready: false,
            start_rate_given: false,
            f0: v(),
            stages: [v(), v(), v(), v()],
            stage_x: v(),
            rhs: v(),
            x_new: v(),
            error: v(),
        }
    }

    /// Renew `W` at the next step even if [`RosenbrockW::jacobian_reuse`] would keep it: for a
    /// new trajectory (a `W` kept from another is still valid for a W-method, but the result
    /// would then depend on what was integrated before).
    pub fn forget_jacobian(&mut self) {
        self.w_age = usize::MAX;
        self.last_shift = None;
    }

    /// Dimension the stages were made for.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Use `rate` as `f(t0, x0)` in the next [`integrate`](RosenbrockW::integrate) call
    /// instead of evaluating it, when the caller has just evaluated the model at the start
    /// (for outputs, say). The model's last evaluation must then be that one, at `(t0, x0)`,
    /// as [`LinearlyImplicitOde::update_jacobian`] expects.
    pub fn set_initial_rate(&mut self, rate: &[f64]) {
        self.f0.copy_from_slice(rate);
        self.start_rate_given = true;
    }

    /// Integrate `x` from `t0` to `t1 ≥ t0`. The observer sees `(t0, x0)` and then every
    /// accepted step `(t, x)`; `ControlFlow::Break(())` stops the integration there with
    /// `stopped_early` set. On error `x` holds the last accepted state.
    pub fn integrate<O: LinearlyImplicitOde + ?Sized>(
        &mut self,
        ode: &mut O,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        observer: &mut dyn FnMut(f64, &[f64]) -> ControlFlow<()>,
    ) -> Result<IntegrationStats, IntegrateError> {
        let h_max = AdaptiveSettings {
            rtol: self.rtol,
            atol: self.atol,
            h_init: self.h_init,
            h_min: self.h_min,
            h_max: self.h_max,
        }
        .check(self.dim, ode.dim(), x.len(), t0, t1)?;
        self.start_ready = false;
        // A W from an earlier call may be kept (the caller continues the same trajectory).
        let rate_given = std::mem::replace(&mut self.start_rate_given, false);
        let mut stats = IntegrationStats {
            t_end: t0,
            ..Default::default()
        };
        if observer(t0, x).is_break() {
            stats.stopped_early = true;
            return Ok(stats);
        }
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
        self.start_rate_given = rate_given;
        let mut h = match self.h_init {
            Some(h) => h,
            None => self.initial_step(ode, t, x, &mut stats)?,
        }
        .min(h_max);
        let mut last_rejected = false;
        let mut attempts = 0;
        loop {
            if attempts >= self.max_steps {
                return Err(IntegrateError::TooManySteps {
                    t,
                    max_steps: self.max_steps,
                });
            }
            if h < self.h_min || 0.1 * h <= t.abs() * f64::EPSILON {
                return Err(IntegrateError::StepSizeUnderflow { t, h });
            }
            let last = t + 1.01 * h >= t1;
            let wanted = h;
            if last {
                h = t1 - t;
            }
            attempts += 1;
            let stage_result = self.trial_step(ode, t, h, x, &mut stats);
            match stage_result {
                Ok(()) => {}
                Err(StepError::Ode(source)) => return Err(IntegrateError::Ode { t, source }),
                Err(StepError::NonFiniteStart(indices)) => {
                    return Err(IntegrateError::NonFinite { t, indices })
                }
            }
            let err = self.error_norm(x);
            if let Some(counts) = &mut self.step_leaders {
                count_step_leader(counts, &self.error, x, &self.x_new, self.atol, self.rtol);
            }
            if !err.is_finite() {
                stats.rejected += 1;
                last_rejected = true;
                let h_new = h * NON_FINITE_SHRINK;
                if h_new < self.h_min || 0.1 * h_new <= t.abs() * f64::EPSILON {
                    let mut indices = non_finite_indices(&self.x_new);
                    if indices.is_empty() {
                        indices = non_finite_indices(&self.error);
                    }
                    return Err(IntegrateError::NonFinite { t, indices });
                }
                h = h_new;
                continue;
            }
            // Order of the error estimate is 3 (embedded order 2).
            let fac = (SAFETY * err.max(1e-10).powf(-1.0 / 3.0)).clamp(FAC_MIN, FAC_MAX);
            if err <= 1.0 {
                x.copy_from_slice(&self.x_new);
                self.start_ready = false;
                t = if last { t1 } else { t + h };
                stats.accepted += 1;
                self.w_age = self.w_age.saturating_add(1);
                stats.t_end = t;
                stats.last_step = h;
                let mut h_new = (h * fac).min(h_max);
                if last_rejected {
                    h_new = h_new.min(h);
                }
                last_rejected = false;
                // The proposal for a continuation (also after an observer's break); a last
                // step shortened to land on t1 keeps the step it would have taken.
                stats.next_step = if last { wanted } else { h_new };
                if observer(t, x).is_break() {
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
                h *= fac.min(1.0);
                if self.w_age > 0 && self.w_age != usize::MAX {
                    // A stale W may be why: renew it at (t, x) before the retry.
                    self.start_ready = false;
                    self.w_age = usize::MAX;
                }
            }
        }
    }

    /// First step `0.01 · |x| / |f(t, x)|` in the weighted RMS norm (the first guess of
    /// Hairer's `HINIT`), or 1e-6 when either norm is tiny; the step control corrects it.
    fn initial_step<O: Ode + ?Sized>(
        &mut self,
        ode: &mut O,
        t: f64,
        x: &[f64],
        stats: &mut IntegrationStats,
    ) -> Result<f64, IntegrateError> {
        if !self.start_rate_given {
            ode.derivative(t, x, &mut self.f0)
                .map_err(|source| IntegrateError::Ode { t, source })?;
            stats.evaluations += 1;
            // The first step starts from this evaluation.
            self.start_rate_given = true;
        }
        let (mut d0, mut d1) = (0.0, 0.0);
        for (xi, fi) in x.iter().zip(&self.f0) {
            let w = self.atol + self.rtol * xi.abs();
            d0 += (xi / w).powi(2);
            d1 += (fi / w).powi(2);
        }
        let n = self.dim.max(1) as f64;
        let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
        Ok(if d0 < 1e-5 || d1 < 1e-5 || !d1.is_finite() {
            1e-6
        } else {
            0.01 * d0 / d1
        })
    }

    /// The four stages from `x` at `t` with step `h`: the new state in `x_new`, the error
    /// estimate in `error`.
    fn trial_step<O: LinearlyImplicitOde + ?Sized>(
        &mut self,
        ode: &mut O,
        t: f64,
        h: f64,
        x: &[f64],
        stats: &mut IntegrationStats,
    ) -> Result<(), StepError> {
        let tab = self.tableau;
        let scale = h * GAMMA;
        // A retry after a rejection starts from the same (t, x): f(t, x) and W are reused.
        if !self.start_ready {
            if !self.start_rate_given {
                ode.derivative(t, x, &mut self.f0).map_err(StepError::Ode)?;
                stats.evaluations += 1;
            }
            self.start_rate_given = false;
            let bad = non_finite_indices(&self.f0);
            if !bad.is_empty() {
                return Err(StepError::NonFiniteStart(bad));
            }
            if self.w_age >= self.jacobian_reuse {
                ode.update_jacobian(t, x, &self.f0)
                    .map_err(StepError::Ode)?;
                self.w_age = 0;
                self.last_shift = None;
            }
            self.start_ready = true;
        }
        let shift = match self.last_shift {
            Some(c) if (scale - c).abs() <= self.shift_tolerance * c => c,
            _ => scale,
        };
        self.last_shift = Some(shift);
        for i in 0..4 {
            let (done, rest) = self.stages.split_at_mut(i);
            let stage = &mut rest[0];
            if i == 0 {
                self.rhs.copy_from_slice(&self.f0);
            } else {
                // Stage by stage over the whole vector (the same sums in the same order as
                // element by element, so the same rounding), with `c / h` divided once.
                self.stage_x.copy_from_slice(x);
                for (j, u) in done.iter().enumerate() {
                    axpy(tab.a[i][j], u, &mut self.stage_x);
                }
                ode.derivative(t + tab.times[i] * h, &self.stage_x, &mut self.rhs)
                    .map_err(StepError::Ode)?;
                stats.evaluations += 1;
                for (j, u) in done.iter().enumerate() {
                    axpy(tab.c[i][j] / h, u, &mut self.rhs);
                }
            }
            for (s, r) in stage.iter_mut().zip(&self.rhs) {
                *s = scale * r;
            }
            ode.solve_shifted(shift, stage).map_err(StepError::Ode)?;
        }
        self.x_new.copy_from_slice(x);
        self.error.fill(0.0);
        for (j, stage) in self.stages.iter().enumerate() {
            axpy(tab.m[j], stage, &mut self.x_new);
            axpy(tab.e[j], stage, &mut self.error);
        }
        Ok(())
    }

    fn error_norm(&self, x: &[f64]) -> f64 {
        let mut sum = 0.0;
        for k in 0..self.dim {
            let scale = self.atol + self.rtol * x[k].abs().max(self.x_new[k].abs());
            sum += (self.error[k] / scale).powi(2);
        }
        (sum / self.dim.max(1) as f64).sqrt()
    }
}

/// `y += a x`, each element one fused multiply-add.
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y = a.mul_add(*x, *y);
    }
}

enum StepError {
    Ode(OdeError),
    /// The derivative at the step's start is not finite in these components.
    NonFiniteStart(Vec<usize>),
}

/// Any [`Ode`] as a [`LinearlyImplicitOde`] with the full Jacobian by forward differences and
/// a dense LU solve with partial pivoting: `dim` extra derivative evaluations and `O(dim³)`
/// work per step, so for small systems (tests, hand-written models). Structured models
/// implement [`LinearlyImplicitOde`] themselves.
pub struct FiniteDifferenceJacobian<O> {
    /// The model.
    pub ode: O,
    jacobian: Vec<f64>,
    lu: Vec<f64>,
    pivots: Vec<usize>,
    factored_shift: Option<f64>,
    perturbed: Vec<f64>,
    column: Vec<f64>,
}

impl<O: Ode> FiniteDifferenceJacobian<O> {
    pub fn new(ode: O) -> Self {
        let n = ode.dim();
        FiniteDifferenceJacobian {
            ode,
            jacobian: vec![0.0; n * n],
            lu: vec![0.0; n * n],
            pivots: vec![0; n],
            factored_shift: None,
            perturbed: vec![0.0; n],
            column: vec![0.0; n],
        }
    }
}

impl<O: Ode> Ode for FiniteDifferenceJacobian<O> {
    fn dim(&self) -> usize {
        self.ode.dim()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        self.ode.derivative(t, x, dxdt)
    }
}

impl<O: Ode> LinearlyImplicitOde for FiniteDifferenceJacobian<O> {
    fn update_jacobian(&mut self, t: f64, x: &[f64], fx: &[f64]) -> Result<(), OdeError> {
        let n = self.ode.dim();
        self.perturbed.copy_from_slice(x);
        for j in 0..n {
            let delta = f64::EPSILON.sqrt() * x[j].abs().max(1e-5);
            self.perturbed[j] = x[j] + delta;
            self.ode.derivative(t, &self.perturbed, &mut self.column)?;
            self.perturbed[j] = x[j];
            for i in 0..n {
                self.jacobian[i * n + j] = (self.column[i] - fx[i]) / delta;
            }
        }
        self.factored_shift = None;
        Ok(())
    }

    fn solve_shifted(&mut self, c: f64, v: &mut [f64]) -> Result<(), OdeError> {
        let n = self.ode.dim();
        if self.factored_shift != Some(c) {
            for i in 0..n {
                for j in 0..n {
                    let identity = if i == j { 1.0 } else { 0.0 };
                    self.lu[i * n + j] = identity - c * self.jacobian[i * n + j];
                }
            }
            crate::solve::lu_factor(&mut self.lu, n, &mut self.pivots)
                .map_err(|col| OdeError::new(format!("I − hγJ is singular (column {col})")))?;
            self.factored_shift = Some(c);
        }
        crate::solve::lu_solve(&self.lu, n, &self.pivots, v);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Van der Pol oscillator `x'' = μ(1 − x²)x' − x`.
    struct VanDerPol {
        mu: f64,
    }
    impl Ode for VanDerPol {
        fn dim(&self) -> usize {
            2
        }
        fn derivative(&mut self, _t: f64, x: &[f64], d: &mut [f64]) -> Result<(), OdeError> {
            d[0] = x[1];
            d[1] = self.mu * (1.0 - x[0] * x[0]) * x[1] - x[0];
            Ok(())
        }
    }

    /// Van der Pol with a chosen `W`: exact, zero, or a fixed arbitrary matrix.
    struct WithW {
        vdp: VanDerPol,
        mode: u8,
        w: [f64; 4],
    }
    impl Ode for WithW {
        fn dim(&self) -> usize {
            2
        }
        fn derivative(&mut self, t: f64, x: &[f64], d: &mut [f64]) -> Result<(), OdeError> {
            self.vdp.derivative(t, x, d)
        }
    }
    impl LinearlyImplicitOde for WithW {
        fn update_jacobian(&mut self, _t: f64, x: &[f64], _fx: &[f64]) -> Result<(), OdeError> {
            let mu = self.vdp.mu;
            self.w = match self.mode {
                0 => [
                    0.0,
                    1.0,
                    -2.0 * mu * x[0] * x[1] - 1.0,
                    mu * (1.0 - x[0] * x[0]),
                ],
                1 => [0.0; 4],
                _ => [0.7, -1.3, 2.1, 0.4],
            };
            Ok(())
        }
        fn solve_shifted(&mut self, c: f64, v: &mut [f64]) -> Result<(), OdeError> {
            let [a, b, cc, d] = [
                1.0 - c * self.w[0],
                -c * self.w[1],
                -c * self.w[2],
                1.0 - c * self.w[3],
            ];
            let det = a * d - b * cc;
            let (x0, x1) = ((d * v[0] - b * v[1]) / det, (a * v[1] - cc * v[0]) / det);
            v[0] = x0;
            v[1] = x1;
            Ok(())
        }
    }

    fn fixed_steps(ode: &mut dyn LinearlyImplicitOde, steps: usize, t1: f64) -> [f64; 2] {
        let mut r = RosenbrockW::new(2);
        let h = t1 / steps as f64;
        r.h_init = Some(h);
        r.h_max = Some(h);
        r.rtol = 1e12; // accept every step
        r.atol = 1e12;
        let mut x = [2.0, 0.0];
        let stats = r
            .integrate(ode, 0.0, t1, &mut x, &mut |_, _| ControlFlow::Continue(()))
            .unwrap();
        assert!(stats.accepted >= steps && stats.accepted <= steps + 1);
        x
    }

    #[test]
    fn third_order_for_exact_zero_and_arbitrary_w() {
        // The W-method property: the order does not depend on W.
        for mode in 0..3u8 {
            let mut ode = WithW {
                vdp: VanDerPol { mu: 1.0 },
                mode,
                w: [0.0; 4],
            };
            let sols: Vec<[f64; 2]> = [20, 40, 80, 160]
                .iter()
                .map(|&s| fixed_steps(&mut ode, s, 1.0))
                .collect();
            let diff =
                |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let e: Vec<f64> = (0..3).map(|i| diff(sols[i], sols[i + 1])).collect();
            for i in 0..2 {
                let order = (e[i] / e[i + 1]).log2();
                assert!(
                    (2.7..3.7).contains(&order),
                    "W mode {mode}: observed order {order} (errors {e:?})"
                );
            }
        }
    }

    /// `x' = −λ (x − cos t) − sin t`, solution `cos t` from `x(0) = 1`: stiff for large λ.
    struct StiffLinear {
        lambda: f64,
    }
    impl Ode for StiffLinear {
        fn dim(&self) -> usize {
            1
        }
        fn derivative(&mut self, t: f64, x: &[f64], d: &mut [f64]) -> Result<(), OdeError> {
            d[0] = -self.lambda * (x[0] - t.cos()) - t.sin();
            Ok(())
        }
    }

    #[test]
    fn stiff_problem_takes_steps_set_by_accuracy_not_stability() {
        let mut ode = FiniteDifferenceJacobian::new(StiffLinear { lambda: 1e6 });
        let mut r = RosenbrockW::new(1);
        r.rtol = 1e-6;
        r.atol = 1e-9;
        let mut x = [1.0];
        let stats = r
            .integrate(&mut ode, 0.0, 2.0, &mut x, &mut |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
        assert!((x[0] - 2f64.cos()).abs() < 1e-6, "x(2) = {}", x[0]);
        // An explicit method would need about λ·t/3 ≈ 7e5 steps.
        assert!(stats.accepted < 400, "{stats:?}");
    }

    /// Counts the Jacobian updates and the changes of shift (each a new factorisation).
    struct Counting<O> {
        inner: O,
        updates: usize,
        refactorisations: usize,
        shift: Option<f64>,
    }

    impl<O: LinearlyImplicitOde> Ode for Counting<O> {
        fn dim(&self) -> usize {
            self.inner.dim()
        }
        fn derivative(&mut self, t: f64, x: &[f64], d: &mut [f64]) -> Result<(), OdeError> {
            self.inner.derivative(t, x, d)
        }
    }

    impl<O: LinearlyImplicitOde> LinearlyImplicitOde for Counting<O> {
        fn update_jacobian(&mut self, t: f64, x: &[f64], fx: &[f64]) -> Result<(), OdeError> {
            self.updates += 1;
            self.shift = None;
            self.inner.update_jacobian(t, x, fx)
        }
        fn solve_shifted(&mut self, c: f64, v: &mut [f64]) -> Result<(), OdeError> {
            if self.shift != Some(c) {
                self.refactorisations += 1;
                self.shift = Some(c);
            }
            self.inner.solve_shifted(c, v)
        }
    }

    #[test]
    fn a_kept_jacobian_and_factorisation_keep_the_accuracy() {
        // Stiff Van der Pol (μ = 1000) to t = 1000 against DOPRI5 at 1e-10, as below: with W
        // renewed every step, and kept for 4 steps with the factorisation kept across steps
        // within 20 % (W-method: the scaled W is as valid as the fresh one).
        let t1 = 1000.0;
        let mut reference = [2.0, 0.0];
        let mut dp = super::super::DormandPrince::new(2);
        dp.rtol = 1e-10;
        dp.atol = 1e-10;
        dp.integrate(
            &mut VanDerPol { mu: 1000.0 },
            0.0,
            t1,
            &mut reference,
            &mut |_, _| ControlFlow::Continue(()),
        )
        .unwrap();
        let run = |reuse: usize, tolerance: f64| {
            let mut ode = Counting {
                inner: FiniteDifferenceJacobian::new(VanDerPol { mu: 1000.0 }),
                updates: 0,
                refactorisations: 0,
                shift: None,
            };
            let mut r = RosenbrockW::new(2);
            r.rtol = 1e-7;
            r.atol = 1e-7;
            r.jacobian_reuse = reuse;
            r.shift_tolerance = tolerance;
            let mut x = [2.0, 0.0];
            let stats = r
                .integrate(&mut ode, 0.0, t1, &mut x, &mut |_, _| {
                    ControlFlow::Continue(())
                })
                .unwrap();
            (x, stats, ode.updates, ode.refactorisations)
        };
        let (x1, s1, u1, f1) = run(1, 0.0);
        let (x4, s4, u4, f4) = run(4, 0.2);
        for x in [x1, x4] {
            assert!((x[0] - reference[0]).abs() < 1e-4, "{x:?} vs {reference:?}");
        }
        // Every step renews W by default (a retry reuses it).
        assert_eq!(u1, s1.accepted, "{s1:?}");
        assert!(f1 >= s1.accepted);
        // Kept W: far fewer updates and factorisations than steps, for a few more steps.
        assert!(u4 * 2 < s4.accepted, "{u4} updates, {s4:?}");
        assert!(
            f4 * 2 < s4.accepted + s4.rejected,
            "{f4} factorisations, {s4:?}"
        );
        assert!(s4.accepted < 2 * s1.accepted, "{s4:?} vs {s1:?}");
    }

    #[test]
    fn stiff_van_der_pol_matches_dormand_prince() {
        // μ = 1000 over one relaxation interval: DOPRI5 at a tight tolerance is the reference.
        let t1 = 1000.0;
        let mut reference = [2.0, 0.0];
        let mut dp = super::super::DormandPrince::new(2);
        dp.rtol = 1e-10;
        dp.atol = 1e-10;
        let dp_stats = dp
            .integrate(
                &mut VanDerPol { mu: 1000.0 },
                0.0,
                t1,
                &mut reference,
                &mut |_, _| ControlFlow::Continue(()),
            )
            .unwrap();
        let mut ode = FiniteDifferenceJacobian::new(VanDerPol { mu: 1000.0 });
        let mut r = RosenbrockW::new(2);
        r.rtol = 1e-7;
        r.atol = 1e-7;
        let mut x = [2.0, 0.0];
        let stats = r
            .integrate(&mut ode, 0.0, t1, &mut x, &mut |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
        assert!((x[0] - reference[0]).abs() < 1e-4, "{x:?} vs {reference:?}");
        assert!(
            stats.accepted * 20 < dp_stats.accepted,
            "ROS34PW2 {stats:?} vs DOPRI5 {dp_stats:?}"
        );
    }

    struct Blowup;
    impl Ode for Blowup {
        fn dim(&self) -> usize {
            2
        }
        fn derivative(&mut self, t: f64, x: &[f64], d: &mut [f64]) -> Result<(), OdeError> {
            d[0] = 0.0;
            d[1] = if t > 0.5 { f64::NAN } else { x[1] };
            Ok(())
        }
    }

    #[test]
    fn non_finite_values_name_the_component_and_keep_the_last_state() {
        let mut ode = FiniteDifferenceJacobian::new(Blowup);
        let mut r = RosenbrockW::new(2);
        let mut x = [1.0, 1.0];
        let err = r
            .integrate(&mut ode, 0.0, 1.0, &mut x, &mut |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap_err();
        match err {
            IntegrateError::NonFinite { t, indices } => {
                assert!(t <= 0.5 && t > 0.4, "t = {t}");
                assert!(indices.contains(&1), "{indices:?}");
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(x.iter().all(|v| v.is_finite()));
    }
}
