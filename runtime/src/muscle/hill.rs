//! Hill-type contraction dynamics (thesis 5.3.5 and 5.3.6, equations 5.6 to 5.11), in the
//! formulation of van Soest and Bobbert (1993) that the thesis follows.
//!
//! A contractile element (CE) with a parallel elastic element (PEE) sits in series with a
//! series elastic element (SEE, the tendon). The fibres run at a constant pennation angle `α`
//! to the line of the tendon, so
//!
//! ```text
//! L_MTU = L_SEE + L_CE · cos α
//! F_SEE = (F_CE + F_PEE) · cos α          (5.11, with the PEE in parallel with the CE)
//! ```
//!
//! The state is `L_CE`; given the active state `q`, `L_CE` and `L_MTU`, the elastic elements
//! fix `F_CE = F_SEE / cos α − F_PEE`, and inverting the force-velocity relation (5.8, 5.9)
//! gives `V_CE = dL_CE/dt`. `F_SEE` is the force the muscle applies along its path.
//!
//! # Exact forms used, and where they differ from the printed thesis
//!
//! Relative quantities: `f = F_CE / (F_max · q)`, `v = V_CE / L_CEopt` (optimal lengths per
//! second, positive when lengthening).
//!
//! * **5.6** `F_isom = c·(L_CE/L_CEopt)² − 2c·(L_CE/L_CEopt) + c + 1`, `c = −1/width²`,
//!   `width = 0.55`; clamped at zero outside `(0.45, 1.55)·L_CEopt`. In the force-velocity
//!   relation it is floored at [`F_ISOM_MIN`] (see below).
//! * **5.7** `F_PEE = F_max · ((L_CE − L_CEopt) / (0.47 · L_CEopt))³` for `L_CE > L_CEopt`,
//!   else zero. The thesis prints a cube with 0.47; van Soest and Bobbert use a quadratic
//!   reaching `F_max` at `(1 + width)·L_CEopt`. The thesis is followed.
//! * **5.10** `F_SEE = F_max · (ΔL_SEE / (u · L_slack))²` for `ΔL_SEE = L_SEE − L_slack > 0`,
//!   `u = 0.04`, as printed (so `F_SEE = F_max` at 4 % strain; strictly `F_CE = F_max` then
//!   needs `F_SEE = F_max·cos α`, a difference of at most 10 % in stiffness for α ≤ 25°).
//!   The stretch is measured against [`MuscleParams::see_reference_length`], which is
//!   `L_slack` unless the model file sets a longer `tendon_reference_length` for a muscle:
//!   kudo2seg does so for the four lumbar erector fascicles whose appendix F tendons are
//!   1.9 mm long (they would reach `F_max` at 0.076 mm of stretch, a stiffness that halved
//!   the integrator's step on walking simulations; `models/kudo2seg.toml`).
//! * **5.8**, concentric (`f ≤ F_isom`, `v ≤ 0`):
//!   `v = −FACTOR · ((F_isom + A_rel)·B_rel / (f + A_rel) − B_rel)
//!      = −FACTOR · B_rel · (F_isom − f) / (f + A_rel)`,
//!   `FACTOR = min(1, 3.33·q)`, `A_rel = 0.1 + 0.4·FT`, `B_rel = 12 s⁻¹ · A_rel` (the thesis
//!   prints `V_CEmax` = "12 ms⁻¹"; it is 12 optimal lengths per second).
//!   At `q = 1`, `L_CE = L_CEopt` and `f = 0` this gives the maximal shortening velocity
//!   `V_max = −(B_rel / A_rel)·L_CEopt = −12 L_CEopt/s`. `A_rel` is constant as in the
//!   thesis (van Soest and Bobbert multiply it by `F_isom` above `L_CEopt`).
//! * **5.9**, eccentric (`f > F_isom`, `v > 0`): `v = −(c1 / (f + c2) − c3)` with
//!   `c2 = −F_asympt·F_isom`, `c1 = FACTOR·B_rel·(F_isom + c2)² / ((F_isom + A_rel)·S)`,
//!   `c3 = c1 / (F_isom + c2)`, `F_asympt = 1.5`, slope factor `S = 2`. The thesis prints
//!   `c2 = +F_isom·F_asympt`; with that sign the eccentric force would grow without bound
//!   (the hyperbola's asymptote would be in velocity), contradicting its own definition of
//!   `F_asympt` as the asymptotic eccentric force. The minus sign is van Soest and Bobbert's
//!   and that of Umberger's Fortran (as reproduced in GaitSym's `UGMMuscle.cpp`). With it, `v(F_isom) = 0` (continuous with 5.8),
//!   the force tends to `F_asympt·F_isom` as `v → ∞`, and `dv/df` just above `F_isom` is
//!   `1/S` of its value just below (the kink that defines the slope factor).
//!
//! # Making the inverse finite everywhere
//!
//! * `q` is clamped to `[ACTIVATION_MIN, 1]` (see [`super::activation`]), so `f` is finite.
//! * `F_isom` is floored at [`F_ISOM_MIN`] in 5.8 and 5.9: with `F_isom = 0` the eccentric
//!   coefficients vanish and the CE would be rigid.
//! * Concentric, `f < 0` (PEE pulling harder than the tendon): 5.8 would diverge at
//!   `f = −A_rel`. Below `f = 0` the relation continues as the tangent line at `f = 0`
//!   (value and slope continuous), so the CE shortens faster than `V_max`, which restores
//!   tendon force.
//! * Eccentric, `f` near and above the asymptote `F_asympt·F_isom`: from
//!   `f_lin = F_isom·(1 + ECCENTRIC_LINEAR_FROM·(F_asympt − 1)) = 1.45·F_isom` on, the relation
//!   continues as the tangent line at `f_lin` (value and slope continuous).
//! * At `v = 0` both branches give `f = F_isom`: the inverse is continuous there, with the
//!   model's own slope ratio `S` between the two sides (not smoothed: that ratio *is* the
//!   model).
//!
//! The forward relation [`relative_force`] is the exact inverse of [`relative_velocity`],
//! piece by piece, and is provided for tests, initial conditions and analyses.

use super::activation::effective_activation;

/// Width of the active force-length parabola relative to `L_CEopt` (thesis 5.3.5.1).
pub const WIDTH: f64 = 0.55;
/// PEE elongation (relative to `L_CEopt`) at which `F_PEE = F_max` (thesis equation 5.7).
pub const PEE_ELONGATION_AT_FMAX: f64 = 0.47;
/// SEE strain `u` at `F_max` (thesis equation 5.10).
pub const SEE_STRAIN_AT_FMAX: f64 = 0.04;
/// Asymptotic eccentric force relative to `F_isom` (van Soest and Bobbert 1993).
pub const F_ASYMPT: f64 = 1.5;
/// Ratio of the eccentric to the concentric slope `dF/dV` at `V = 0` (van Soest and Bobbert).
pub const SLOPE_FACTOR: f64 = 2.0;
/// Maximal shortening velocity `B_rel / A_rel` in optimal lengths per second (thesis 5.3.5.2,
/// after Umberger et al. 2003).
pub const V_MAX_REL: f64 = 12.0;
/// Gain of `FACTOR = min(1, 3.33·q)` in equations 5.8 and 5.9.
pub const FACTOR_GAIN: f64 = 3.33;
/// Floor of `F_isom` inside the force-velocity relation (numerical, see the module docs).
pub const F_ISOM_MIN: f64 = 1e-3;
/// Where the eccentric hyperbola gives way to its tangent line: this fraction of the way
/// from `F_isom` to the asymptote `F_asympt·F_isom`.
pub const ECCENTRIC_LINEAR_FROM: f64 = 0.9;

/// Parameters of one muscle-tendon unit, in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuscleParams {
    /// Maximal isometric force `F_max` (N).
    pub fmax: f64,
    /// Optimal CE length `L_CEopt` (m).
    pub l_ce_opt: f64,
    /// Tendon slack length `L_slack` (m).
    pub l_slack: f64,
    /// Length whose stretch by [`SEE_STRAIN_AT_FMAX`] gives `F_max` in 5.10 (m); `None` for
    /// the thesis's `L_slack`. Longer makes the series elastic element more compliant (the
    /// model file's `tendon_reference_length`); see [`MuscleParams::see_length`].
    pub see_reference_length: Option<f64>,
    /// Pennation angle `α` (rad), constant.
    pub pennation: f64,
    /// Fraction of fast-twitch fibres, `%FT / 100`, in `[0, 1]`.
    pub fast_twitch_fraction: f64,
    /// Muscle mass (kg), for the energy model.
    pub mass: f64,
}

impl MuscleParams {
    /// Parameters in the units of appendix F (and `thesis/appendix-f-muscles.csv`): force in
    /// N, lengths in m, fast-twitch share in percent, pennation in degrees (appendix F's
    /// "α (radian)" column holds degrees), mass in kg (appendix B).
    pub fn from_appendix_f(
        fmax_n: f64,
        l_ce_opt_m: f64,
        l_slack_m: f64,
        fast_twitch_pct: f64,
        pennation_deg: f64,
        mass_kg: f64,
    ) -> Self {
        MuscleParams {
            fmax: fmax_n,
            l_ce_opt: l_ce_opt_m,
            l_slack: l_slack_m,
            see_reference_length: None,
            pennation: pennation_deg.to_radians(),
            fast_twitch_fraction: fast_twitch_pct / 100.0,
            mass: mass_kg,
        }
    }

    /// Check that the parameters describe a muscle: positive `F_max`, `L_CEopt` and
    /// `L_slack`, pennation in `[0, 60°]`, fast-twitch fraction in `[0, 1]`, mass `≥ 0`, all
    /// finite. The error names the first field that is not.
    pub fn check(&self) -> Result<(), MuscleParamError> {
        let bad = |field: &'static str, value: f64, expected: &'static str| {
            Err(MuscleParamError {
                field,
                value,
                expected,
            })
        };
        let positive = "a positive finite number";
        if !(self.fmax.is_finite() && self.fmax > 0.0) {
            return bad("fmax", self.fmax, positive);
        }
        if !(self.l_ce_opt.is_finite() && self.l_ce_opt > 0.0) {
            return bad("l_ce_opt", self.l_ce_opt, positive);
        }
        if !(self.l_slack.is_finite() && self.l_slack > 0.0) {
            return bad("l_slack", self.l_slack, positive);
        }
        if let Some(l) = self.see_reference_length {
            if !(l.is_finite() && l > 0.0) {
                return bad("see_reference_length", l, positive);
            }
        }
        if !(0.0..=60f64.to_radians()).contains(&self.pennation) {
            return bad("pennation", self.pennation, "0 to 60 degrees, in radians");
        }
        if !(0.0..=1.0).contains(&self.fast_twitch_fraction) {
            return bad(
                "fast_twitch_fraction",
                self.fast_twitch_fraction,
                "a fraction from 0 to 1",
            );
        }
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return bad("mass", self.mass, "a non-negative finite number of kg");
        }
        Ok(())
    }

    /// The length the tendon's [`SEE_STRAIN_AT_FMAX`] refers to in 5.10 (m):
    /// [`MuscleParams::see_reference_length`] if set, else `L_slack`.
    #[inline]
    pub fn see_length(&self) -> f64 {
        self.see_reference_length.unwrap_or(self.l_slack)
    }

    /// `A_rel = 0.1 + 0.4·FT` (thesis 5.3.5.2; Umberger et al. 2003).
    #[inline]
    pub fn a_rel(&self) -> f64 {
        0.1 + 0.4 * self.fast_twitch_fraction
    }

    /// `B_rel = A_rel · 12 s⁻¹` (s⁻¹).
    #[inline]
    pub fn b_rel(&self) -> f64 {
        self.a_rel() * V_MAX_REL
    }

    /// Maximal shortening velocity at full activation and optimal length,
    /// `B_rel / A_rel · L_CEopt` (m/s, a positive speed).
    #[inline]
    pub fn max_shortening_velocity(&self) -> f64 {
        self.b_rel() / self.a_rel() * self.l_ce_opt
    }

    /// MTU length at which a CE at `l_ce` has a just-taut tendon:
    /// `L_slack + l_ce · cos α` (m).
    #[inline]
    pub fn slack_mtu_length(&self, l_ce: f64) -> f64 {
        self.l_slack + l_ce * self.pennation.cos()
    }
}

/// A muscle parameter out of its range (see [`MuscleParams::check`]).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("muscle parameter `{field}` is {value}; expected {expected}")]
pub struct MuscleParamError {
    /// Field name of [`MuscleParams`].
    pub field: &'static str,
    /// The value found.
    pub value: f64,
    /// What was expected.
    pub expected: &'static str,
}

/// Active isometric force factor `F_isom(L_CE)` of equation 5.6, relative to `F_max`,
/// clamped at zero (no floor).
#[inline]
pub fn isometric_force_factor(p: &MuscleParams, l_ce: f64) -> f64 {
    let c = -1.0 / (WIDTH * WIDTH);
    let x = l_ce / p.l_ce_opt;
    // c·x² − 2c·x + c + 1 = c·(x − 1)² + 1.
    let f = c * (x - 1.0) * (x - 1.0) + 1.0;
    if f > 0.0 {
        f
    } else {
        0.0
    }
}

/// Parallel elastic force `F_PEE` (N) of equation 5.7.
#[inline]
pub fn parallel_elastic_force(p: &MuscleParams, l_ce: f64) -> f64 {
    let stretch = l_ce - p.l_ce_opt;
    if stretch > 0.0 {
        let r = stretch / (PEE_ELONGATION_AT_FMAX * p.l_ce_opt);
        p.fmax * r * r * r
    } else {
        0.0
    }
}

/// Series elastic (tendon) force `F_SEE` (N) of equation 5.10, the force the muscle applies
/// along its path, for CE length `l_ce` and MTU length `l_mtu`.
#[inline]
pub fn tendon_force(p: &MuscleParams, l_ce: f64, l_mtu: f64) -> f64 {
    tendon_force_at(p, p.pennation.cos(), l_ce, l_mtu)
}

/// [`tendon_force`] with `cos α` given (see [`contraction_at`]).
#[inline]
pub fn tendon_force_at(p: &MuscleParams, cos_pennation: f64, l_ce: f64, l_mtu: f64) -> f64 {
    let stretch = l_mtu - l_ce * cos_pennation - p.l_slack;
    if stretch > 0.0 {
        let r = stretch / (SEE_STRAIN_AT_FMAX * p.see_length());
        p.fmax * r * r
    } else {
        0.0
    }
}

/// Contractile element force `F_CE = F_SEE / cos α − F_PEE` (N), equation 5.11 with the PEE
/// in parallel with the CE. Negative when the PEE pulls harder than the tendon.
#[inline]
pub fn contractile_force(p: &MuscleParams, l_ce: f64, l_mtu: f64) -> f64 {
    tendon_force(p, l_ce, l_mtu) / p.pennation.cos() - parallel_elastic_force(p, l_ce)
}

/// Coefficients of the force-velocity relation at one activation and CE length, in relative
/// units (`f = F_CE / (F_max q)`, `v` in optimal lengths per second).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceVelocity {
    /// `F_isom`, floored at [`F_ISOM_MIN`].
    pub f_isom: f64,
    /// `A_rel`.
    pub a_rel: f64,
    /// `FACTOR · B_rel` (s⁻¹).
    pub b_eff: f64,
    /// Eccentric `c1` of equation 5.9.
    pub c1: f64,
    /// Eccentric `c2 = −F_asympt·F_isom`.
    pub c2: f64,
    /// Eccentric `c3 = c1 / (F_isom + c2)`.
    pub c3: f64,
    /// Start of the eccentric linear continuation, `f_lin`.
    pub f_lin: f64,
    /// `v` at `f_lin`.
    pub v_lin: f64,
    /// `dv/df` on the eccentric linear continuation.
    pub slope_lin: f64,
    /// `v` at `f = 0` (the most negative velocity of the hyperbola, `−FACTOR·B_rel/A_rel·F_isom`).
    pub v_zero: f64,
    /// `dv/df` on the concentric linear continuation (`f < 0`).
    pub slope_zero: f64,
}

impl ForceVelocity {
    /// Coefficients for active state `q` (clamped to `[ACTIVATION_MIN, 1]`) and active
    /// isometric force factor `f_isom` (floored at [`F_ISOM_MIN`]).
    #[inline]
    pub fn new(p: &MuscleParams, q: f64, f_isom: f64) -> Self {
        let q = effective_activation(q);
        let f_isom = if f_isom > F_ISOM_MIN {
            f_isom
        } else {
            F_ISOM_MIN
        };
        let a_rel = p.a_rel();
        let factor = (FACTOR_GAIN * q).min(1.0);
        let b_eff = factor * p.b_rel();
        // Equation 5.9 coefficients (c2 with van Soest and Bobbert's sign, see module docs).
        let c2 = -F_ASYMPT * f_isom;
        let d = f_isom + c2; // = −(F_asympt − 1)·F_isom < 0
        let c1 = b_eff * d * d / ((f_isom + a_rel) * SLOPE_FACTOR);
        let c3 = c1 / d;
        let f_lin = f_isom * (1.0 + ECCENTRIC_LINEAR_FROM * (F_ASYMPT - 1.0));
        let v_lin = c3 - c1 / (f_lin + c2);
        let slope_lin = c1 / ((f_lin + c2) * (f_lin + c2));
        // Equation 5.8 at f = 0 and its slope there.
        let v_zero = -b_eff * f_isom / a_rel;
        let slope_zero = b_eff * (f_isom + a_rel) / (a_rel * a_rel);
        ForceVelocity {
            f_isom,
            a_rel,
            b_eff,
            c1,
            c2,
            c3,
            f_lin,
            v_lin,
            slope_lin,
            v_zero,
            slope_zero,
        }
    }

    /// Relative CE velocity `v` (optimal lengths per second) for relative CE force `f`:
    /// the inverse of the force-velocity relation, equations 5.8 and 5.9 with their linear
    /// continuations. Continuous and finite for every finite `f`.
    #[inline]
    pub fn velocity(&self, f: f64) -> f64 {
        if f <= self.f_isom {
            if f >= 0.0 {
                // Equation 5.8.
                -self.b_eff * (self.f_isom - f) / (f + self.a_rel)
            } else {
                self.v_zero + self.slope_zero * f
            }
        } else if f <= self.f_lin {
            // Equation 5.9.
            self.c3 - self.c1 / (f + self.c2)
        } else {
            self.v_lin + self.slope_lin * (f - self.f_lin)
        }
    }

    /// Relative CE force `f` for relative CE velocity `v`: the forward force-velocity
    /// relation, exact inverse of [`ForceVelocity::velocity`].
    #[inline]
    pub fn force(&self, v: f64) -> f64 {
        if v <= 0.0 {
            if v >= self.v_zero {
                // Equation 5.8 solved for f: w·(f + A) = F_isom − f with w = −v / b_eff.
                let w = -v / self.b_eff;
                (self.f_isom - w * self.a_rel) / (1.0 + w)
            } else {
                (v - self.v_zero) / self.slope_zero
            }
        } else if v <= self.v_lin {
            // Equation 5.9 solved for f.
            self.c1 / (self.c3 - v) - self.c2
        } else {
            self.f_lin + (v - self.v_lin) / self.slope_lin
        }
    }
}

/// Relative CE velocity (`V_CE / L_CEopt`, s⁻¹) for relative force `f = F_CE/(F_max q)`.
/// See [`ForceVelocity::velocity`].
#[inline]
pub fn relative_velocity(p: &MuscleParams, q: f64, f_isom: f64, f: f64) -> f64 {
    ForceVelocity::new(p, q, f_isom).velocity(f)
}

/// Relative force `F_CE/(F_max q)` for relative velocity `V_CE / L_CEopt`.
/// See [`ForceVelocity::force`].
#[inline]
pub fn relative_force(p: &MuscleParams, q: f64, f_isom: f64, v: f64) -> f64 {
    ForceVelocity::new(p, q, f_isom).force(v)
}

/// CE force (N) of a muscle at active state `q` and CE length `l_ce` shortening or
/// lengthening at `v_ce` (m/s, positive lengthening): the forward force-velocity relation.
#[inline]
pub fn ce_force_from_velocity(p: &MuscleParams, q: f64, l_ce: f64, v_ce: f64) -> f64 {
    let q = effective_activation(q);
    let fv = ForceVelocity::new(p, q, isometric_force_factor(p, l_ce));
    fv.force(v_ce / p.l_ce_opt) * p.fmax * q
}

/// Everything the contraction dynamics compute at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Contraction {
    /// `dL_CE/dt` (m/s, positive lengthening).
    pub v_ce: f64,
    /// Tendon force `F_SEE` (N), the force along the path.
    pub tendon_force: f64,
    /// CE force `F_CE` (N).
    pub ce_force: f64,
    /// PEE force `F_PEE` (N).
    pub pee_force: f64,
    /// `F_isom` of equation 5.6, clamped at zero (not floored).
    pub f_isom: f64,
}

/// Contraction dynamics at active state `activation`, CE length `l_ce` (m) and MTU length
/// `l_mtu` (m).
#[inline]
pub fn contraction(p: &MuscleParams, activation: f64, l_ce: f64, l_mtu: f64) -> Contraction {
    contraction_at(p, p.pennation.cos(), activation, l_ce, l_mtu)
}

/// [`contraction`] with `cos α` given (`cos_pennation = p.pennation.cos()`): callers that
/// evaluate a muscle many times compute the cosine once (a libm call is a sizeable part of one
/// muscle evaluation).
#[inline]
pub fn contraction_at(
    p: &MuscleParams,
    cos_pennation: f64,
    activation: f64,
    l_ce: f64,
    l_mtu: f64,
) -> Contraction {
    let q = effective_activation(activation);
    let f_isom = isometric_force_factor(p, l_ce);
    let tendon = tendon_force_at(p, cos_pennation, l_ce, l_mtu);
    let pee = parallel_elastic_force(p, l_ce);
    let ce = tendon / cos_pennation - pee;
    let fv = ForceVelocity::new(p, q, f_isom);
    let v_ce = fv.velocity(ce / (p.fmax * q)) * p.l_ce_opt;
    Contraction {
        v_ce,
        tendon_force: tendon,
        ce_force: ce,
        pee_force: pee,
        f_isom,
    }
}

/// `dL_CE/dt` (m/s) at active state `activation`, CE length `l_ce` and MTU length `l_mtu`.
#[inline]
pub fn contraction_velocity(p: &MuscleParams, activation: f64, l_ce: f64, l_mtu: f64) -> f64 {
    contraction(p, activation, l_ce, l_mtu).v_ce
}

/// CE length (m) at which the muscle is in isometric equilibrium (`V_CE = 0`) at active
/// state `activation` and MTU length `l_mtu`, for initial conditions. Found by bisection on
/// `F_CE(L_CE) − q·F_isom(L_CE)·F_max` between a vanishing CE and the CE length at which the
/// tendon goes slack. `None` when the tendon is slack for every positive CE length
/// (`l_mtu ≤ L_slack`) or no sign change is found.
pub fn isometric_fibre_length(p: &MuscleParams, activation: f64, l_mtu: f64) -> Option<f64> {
    let q = effective_activation(activation);
    let cos_a = p.pennation.cos();
    let residual = |l_ce: f64| {
        let f_isom = isometric_force_factor(p, l_ce).max(F_ISOM_MIN);
        contractile_force(p, l_ce, l_mtu) - q * f_isom * p.fmax
    };
    let mut hi = (l_mtu - p.l_slack) / cos_a;
    if hi.is_nan() || hi <= 0.0 {
        return None;
    }
    let mut lo = 1e-9 * p.l_ce_opt;
    if lo >= hi {
        return None;
    }
    let (r_lo, r_hi) = (residual(lo), residual(hi));
    if !(r_lo > 0.0 && r_hi <= 0.0) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if residual(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}
