//! Foot-ground contact of Anderson (1999) with the constants of Nagano et al. (2005), thesis
//! 5.4, equations 5.12 to 5.14. Ground frame: floor at `y = 0`, `y` up; `x` forward, `z` right.
//!
//! Vertical force, equation 5.12:
//!
//! ```text
//! GRF_y = α1 · exp(−α2 · (y − β1)) − α3 · ẏ / (1 + α4 · exp(α5 · (y − β2)))
//! ```
//!
//! `α1 = 1.039 N`, `α2 = 491.804 m⁻¹`, `α3 = 963.321 N·s/m` (printed "Nm⁻¹"), `α4 = 44.715`,
//! `α5 = 706.924 m⁻¹`, `β1 = 0.857·10⁻³ m`, `β2 = −2.325·10⁻³ m`. The elastic term is a stiff
//! exponential (1.58 N at `y = 0`, 220 N at 1 cm penetration); the damping term switches on
//! below `β2` (2.3 mm penetration) through the logistic denominator. Above the floor both
//! terms fade quickly (0.012 N at 1 cm height, below 10⁻¹⁰ N at 5 cm) but never vanish
//! exactly: that is the model.
//!
//! Two guards, documented deviations from the printed formula:
//! * `GRF_y ≥ 0`: when the point rises fast out of the floor, the damping term can exceed the
//!   elastic term, and the printed formula would pull the foot down. The ground cannot pull,
//!   so the total is clamped at zero (continuous, with a kink).
//! * The elastic exponential continues as its tangent line once its exponent exceeds
//!   [`EXPONENT_CAP`] (20, i.e. 5e8 N at 4 cm penetration), so the force is finite for any
//!   input; physical contacts never reach it.
//!
//! Horizontal force, equations 5.13 and 5.14, Coulomb friction with `μ = 1.0` (Gerritsen et al.
//! 1995), "approximated by a continuous function with a slope of 3000 N·s/m at zero speed".
//! The approximation used here is isotropic in the floor plane:
//!
//! ```text
//! F_h = −μ·GRF_y · tanh(k·|v_h| / (μ·GRF_y)) · v_h / |v_h|,   k = 3000 N·s/m
//! ```
//!
//! with `v_h = (ẋ, ż)` the sliding velocity. It is smooth, has slope `dF/dv = −k` at zero
//! sliding speed in every direction, never exceeds `μ·GRF_y` in magnitude, and tends to the
//! printed Coulomb law `−μ·GRF_y·ẋ/|ẋ|` as the speed grows (99 % of it at
//! `|v| = 2.65·μ·GRF_y/k`, e.g. 0.6 m/s sliding under 700 N). For sliding along `x` or `z` alone
//! it is the printed per-axis law smoothed; for oblique sliding it limits the resultant, not
//! each component, to `μ·GRF_y`.

use crate::exp::exp;

/// Exponent beyond which the elastic term of equation 5.12 continues linearly.
pub const EXPONENT_CAP: f64 = 20.0;

/// Constants of the contact model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// `α1` (N).
    pub alpha1: f64,
    /// `α2` (m⁻¹).
    pub alpha2: f64,
    /// `α3` (N·s/m).
    pub alpha3: f64,
    /// `α4` (dimensionless).
    pub alpha4: f64,
    /// `α5` (m⁻¹).
    pub alpha5: f64,
    /// `β1` (m).
    pub beta1: f64,
    /// `β2` (m).
    pub beta2: f64,
    /// Friction coefficient `μ`.
    pub friction_coefficient: f64,
    /// Slope of the friction force at zero sliding speed (N·s/m).
    pub friction_slope: f64,
}

/// The thesis's constants (5.4): Anderson's model with Nagano et al.'s (2005) values,
/// `μ = 1.0`, friction slope 3000 N·s/m.
pub const THESIS: ContactParams = ContactParams {
    alpha1: 1.039,
    alpha2: 491.804,
    alpha3: 963.321,
    alpha4: 44.715,
    alpha5: 706.924,
    beta1: 0.857e-3,
    beta2: -2.325e-3,
    friction_coefficient: 1.0,
    friction_slope: 3000.0,
};

impl Default for ContactParams {
    fn default() -> Self {
        THESIS
    }
}

/// `exp(EXPONENT_CAP)`.
const EXP_AT_CAP: f64 = exp(EXPONENT_CAP);

/// The exponents of equation 5.12's two exponentials at height `y` (m): the elastic term's
/// `−α2·(y − β1)` and the damping's `α5·(y − β2)`.
#[inline]
pub fn exponents(params: &ContactParams, y: f64) -> [f64; 2] {
    [
        -params.alpha2 * (y - params.beta1),
        params.alpha5 * (y - params.beta2),
    ]
}

/// Elastic part of equation 5.12, `α1·exp(−α2·(y − β1))` (N), with the linear continuation.
#[inline]
pub fn elastic_force(params: &ContactParams, y: f64) -> f64 {
    let x = exponents(params, y)[0];
    elastic_from_exponential(params, x, exp(x))
}

/// [`elastic_force`] from its exponent `x` and `e = exp(x)`.
#[inline]
fn elastic_from_exponential(params: &ContactParams, x: f64, e: f64) -> f64 {
    let e = if x <= EXPONENT_CAP {
        e
    } else {
        EXP_AT_CAP * (1.0 + (x - EXPONENT_CAP))
    };
    params.alpha1 * e
}

/// Damping coefficient of equation 5.12, `α3 / (1 + α4·exp(α5·(y − β2)))` (N·s/m).
#[inline]
pub fn damping_coefficient(params: &ContactParams, y: f64) -> f64 {
    damping_from_exponential(params, exp(exponents(params, y)[1]))
}

/// [`damping_coefficient`] from `ez = exp(α5·(y − β2))`.
#[inline]
fn damping_from_exponential(params: &ContactParams, ez: f64) -> f64 {
    // exp overflows to +inf for large z, giving exactly 0: the intended limit.
    params.alpha3 / (1.0 + params.alpha4 * ez)
}

/// Vertical ground reaction force `GRF_y` (N) of equation 5.12 at height `y` (m) and vertical
/// velocity `y_dot` (m/s), clamped at zero.
#[inline]
pub fn vertical_force(params: &ContactParams, y: f64, y_dot: f64) -> f64 {
    let x = exponents(params, y);
    vertical_from_exponentials(params, x, [exp(x[0]), exp(x[1])], y_dot)
}

#[inline]
fn vertical_from_exponentials(params: &ContactParams, x: [f64; 2], e: [f64; 2], y_dot: f64) -> f64 {
    let f = elastic_from_exponential(params, x[0], e[0])
        - damping_from_exponential(params, e[1]) * y_dot;
    if f > 0.0 {
        f
    } else {
        0.0
    }
}

/// Horizontal friction force `[F_x, F_z]` (N) for normal force `normal` (N) and sliding
/// velocity `[ẋ, ż]` (m/s): the smoothed Coulomb law of equations 5.13 and 5.14.
#[inline]
pub fn friction_force(params: &ContactParams, normal: f64, sliding: [f64; 2]) -> [f64; 2] {
    let limit = params.friction_coefficient * normal;
    if limit.is_nan() || limit <= 0.0 {
        return [0.0, 0.0];
    }
    let k = params.friction_slope;
    let speed = (sliding[0] * sliding[0] + sliding[1] * sliding[1]).sqrt();
    // F = −k·v·g(s) with g(s) = tanh(s)/s, s = k·|v|/limit, so |F| = limit·tanh(s).
    let s = k * speed / limit;
    let g = if s < 1e-4 {
        1.0 - s * s / 3.0
    } else {
        s.tanh() / s
    };
    [-k * g * sliding[0], -k * g * sliding[1]]
}

/// Ground reaction force (N, ground frame) on a contact point at `position` (m) moving with
/// `velocity` (m/s): `[F_x, GRF_y, F_z]`.
#[inline]
pub fn contact_force(position: [f64; 3], velocity: [f64; 3], params: &ContactParams) -> [f64; 3] {
    let x = exponents(params, position[1]);
    contact_force_from_exponentials(velocity, params, x, [exp(x[0]), exp(x[1])])
}

/// [`contact_force`] from the point's [`exponents`] `x` at its height and their exponentials
/// `e` ([`crate::exp::exp`], e.g. all contact points' at once with
/// [`crate::exp::exp_in_place`]): the same bits as [`contact_force`].
#[inline]
pub fn contact_force_from_exponentials(
    velocity: [f64; 3],
    params: &ContactParams,
    x: [f64; 2],
    e: [f64; 2],
) -> [f64; 3] {
    let fy = vertical_from_exponentials(params, x, e, velocity[1]);
    let [fx, fz] = friction_force(params, fy, [velocity[0], velocity[2]]);
    [fx, fy, fz]
}

/// Height `y` (m, negative below the floor) at which one resting point carries `load` (N):
/// the inverse of the elastic term, `y = β1 − ln(load/α1)/α2` (valid below the exponent cap).
/// `None` unless `load > 0`.
pub fn static_height(params: &ContactParams, load: f64) -> Option<f64> {
    if !load.is_finite() || load <= 0.0 {
        return None;
    }
    let x = (load / params.alpha1).ln();
    let x = if x <= EXPONENT_CAP {
        x
    } else {
        // Invert the linear continuation instead.
        EXPONENT_CAP + (load / params.alpha1 / EXP_AT_CAP - 1.0)
    };
    Some(params.beta1 - x / params.alpha2)
}
