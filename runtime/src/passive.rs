//! Passive joint moments of ligaments and other tissue (thesis 5.2.2, equation 5.3, after
//! Anderson 1999 and Anderson and Pandy 1999), with the constants of appendix C.
//!
//! Equation 5.3:
//!
//! ```text
//! M_pass = k0 + k1 · exp(k2 · (q − θ)) + k3 · exp(k4 · (q − φ)) − c · q̇
//! ```
//!
//! `q` is the joint coordinate, `θ` the upper and `φ` the lower limit of the free range. In
//! every row of appendix C, `k1 < 0 < k2` and `k4 < 0 < k3`, so the first term pulls back
//! (negative moment) beyond `θ` and the second pushes back (positive moment) below `φ`; in the
//! middle of the range both are negligible.
//!
//! Units (DESIGN.md, "Data corrections"): the thesis text says degrees, but appendix C's
//! values are Anderson's, in radians: `q`, `θ`, `φ` in rad, `k2`, `k4` per rad, `k0`, `k1`,
//! `k3` in N·m. For example the hip's `θ = 1.81` rad is 104° of flexion and the knee's
//! `φ = −2.4` rad is 138° of flexion (gait2392 signs: knee flexion negative).
//!
//! Damping: the thesis gives none, so [`APPENDIX_C`] has `damping = 0`; the term is there for
//! models that want it (N·m·s/rad).
//!
//! To keep the moment finite far outside the range, each exponential continues as its
//! tangent line once its exponent exceeds [`EXPONENT_CAP`] (beyond any physical posture:
//! `exp(30)` times `k` is more than 10¹³ N·m).

use crate::exp::exp;

/// Exponent beyond which each exponential of equation 5.3 continues linearly.
pub const EXPONENT_CAP: f64 = 30.0;

/// One passive moment of equation 5.3, acting on one joint coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassiveMoment {
    /// Constant moment `k0` (N·m).
    pub k0: f64,
    /// Upper-limit gain `k1` (N·m), negative.
    pub k1: f64,
    /// Upper-limit rate `k2` (rad⁻¹), positive.
    pub k2: f64,
    /// Lower-limit gain `k3` (N·m), positive.
    pub k3: f64,
    /// Lower-limit rate `k4` (rad⁻¹), negative.
    pub k4: f64,
    /// Upper limit `θ` (rad).
    pub theta: f64,
    /// Lower limit `φ` (rad).
    pub phi: f64,
    /// Viscous damping `c` (N·m·s/rad), zero in appendix C.
    pub damping: f64,
}

impl PassiveMoment {
    /// Passive moment (N·m) at coordinate `q` (rad) and coordinate rate `q_dot` (rad/s).
    #[inline]
    pub fn moment(&self, q: f64, q_dot: f64) -> f64 {
        let x = self.exponents(q);
        self.moment_from_exponentials(x, [exp(x[0]), exp(x[1])], q_dot)
    }

    /// The exponents of the two exponentials of equation 5.3 at coordinate `q`:
    /// `[k2·(q − θ), k4·(q − φ)]`.
    #[inline]
    pub fn exponents(&self, q: f64) -> [f64; 2] {
        [self.k2 * (q - self.theta), self.k4 * (q - self.phi)]
    }

    /// [`PassiveMoment::moment`] from the [`PassiveMoment::exponents`] `x` at `q` and their
    /// exponentials `e` ([`crate::exp::exp`], e.g. a whole model's at once with
    /// [`crate::exp::exp_in_place`]): the same bits as [`PassiveMoment::moment`].
    #[inline]
    pub fn moment_from_exponentials(&self, x: [f64; 2], e: [f64; 2], q_dot: f64) -> f64 {
        self.k0 + self.k1 * capped_exp(x[0], e[0]) + self.k3 * capped_exp(x[1], e[1])
            - self.damping * q_dot
    }

    /// `dM/dq` (N·m/rad) at coordinate `q`, the passive stiffness.
    #[inline]
    pub fn stiffness(&self, q: f64) -> f64 {
        self.k1 * self.k2 * capped_exp_derivative(self.k2 * (q - self.theta))
            + self.k3 * self.k4 * capped_exp_derivative(self.k4 * (q - self.phi))
    }
}

/// `exp(EXPONENT_CAP)`.
const EXP_AT_CAP: f64 = exp(EXPONENT_CAP);

/// `exp(x)` up to [`EXPONENT_CAP`], then its tangent line; `e = exp(x)`.
#[inline]
fn capped_exp(x: f64, e: f64) -> f64 {
    if x <= EXPONENT_CAP {
        e
    } else {
        EXP_AT_CAP * (1.0 + (x - EXPONENT_CAP))
    }
}

#[inline]
fn capped_exp_derivative(x: f64) -> f64 {
    exp(x.min(EXPONENT_CAP))
}

impl PassiveMoment {
    /// The moment with the constants of a model's passive element (the model IR's values).
    pub fn from_parameters(p: &model_ir::elements::PassiveParameters) -> Self {
        PassiveMoment {
            k0: p.k0,
            k1: p.k1,
            k2: p.k2,
            k3: p.k3,
            k4: p.k4,
            theta: p.theta,
            phi: p.phi,
            damping: p.damping,
        }
    }
}

/// One row of appendix C: the joint and motion it names, and its moment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AppendixCRow {
    /// Joint, as in appendix C: `Thoracic`, `Lumbar`, `Hip`, `Knee`, `Ankle`, `Subtalar`.
    pub joint: &'static str,
    /// Motion, as in appendix C: `FE`, `LB`, `AR`, `AA`, `IE`, `DP`.
    pub motion: &'static str,
    pub moment: PassiveMoment,
}

const fn row(
    joint: &'static str,
    motion: &'static str,
    k: [f64; 5],
    theta: f64,
    phi: f64,
) -> AppendixCRow {
    AppendixCRow {
        joint,
        motion,
        moment: PassiveMoment {
            k0: k[0],
            k1: k[1],
            k2: k[2],
            k3: k[3],
            k4: k[4],
            theta,
            phi,
            damping: 0.0,
        },
    }
}

/// Appendix C of the thesis (`thesis/appendix-c-passive-moments.csv`): `k0..k4`, `θ`, `φ`, in
/// its row order. Hip, knee, ankle and subtalar apply to each side.
pub const APPENDIX_C: &[AppendixCRow] = &[
    row(
        "Thoracic",
        "FE",
        [0.0, -0.35, 61.44, 0.25, -40.72],
        0.085,
        -0.175,
    ),
    row(
        "Thoracic",
        "LB",
        [0.0, -0.25, 40.72, 0.25, -40.72],
        0.085,
        -0.085,
    ),
    row(
        "Thoracic",
        "AR",
        [0.0, -0.25, 40.72, 0.25, -40.72],
        0.085,
        -0.085,
    ),
    row(
        "Lumbar",
        "FE",
        [0.0, -0.35, 61.44, 0.25, -40.72],
        0.085,
        -0.175,
    ),
    row(
        "Lumbar",
        "LB",
        [0.0, -0.25, 40.72, 0.25, -40.72],
        0.085,
        -0.085,
    ),
    row(
        "Lumbar",
        "AR",
        [0.0, -0.25, 40.72, 0.25, -40.72],
        0.085,
        -0.085,
    ),
    row("Hip", "FE", [0.0, -2.44, 5.05, 1.51, -21.88], 1.81, -0.47),
    row("Hip", "AA", [0.0, -0.03, 14.94, 0.03, -14.94], 0.5, -0.5),
    row("Hip", "IE", [0.0, -0.03, 14.94, 0.03, -14.94], 0.92, -0.92),
    row("Knee", "FE", [0.0, -6.09, 33.94, 11.03, -11.33], 0.13, -2.4),
    row(
        "Ankle",
        "DP",
        [0.0, -2.03, 38.11, 0.18, -42.12],
        0.52,
        -0.74,
    ),
    row(
        "Subtalar",
        "IE",
        [0.0, -60.21, 16.32, 60.21, -16.32],
        0.65,
        -0.65,
    ),
];

/// The appendix C row for `joint` and `motion` (exact names as in appendix C).
pub fn appendix_c(joint: &str, motion: &str) -> Option<&'static PassiveMoment> {
    APPENDIX_C
        .iter()
        .find(|m| m.joint == joint && m.motion == motion)
        .map(|row| &row.moment)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_in_mid_range_restoring_beyond_the_limits() {
        for row in APPENDIX_C {
            let (m, name) = (&row.moment, format!("{} {}", row.joint, row.motion));
            assert!(m.theta > m.phi, "{name}");
            let mid = 0.5 * (m.theta + m.phi);
            assert!(
                m.moment(mid, 0.0).abs() < 0.01,
                "{name}: {}",
                m.moment(mid, 0.0)
            );
            // Ten degrees beyond each limit the moment pulls back, and it grows further out.
            let d = 10f64.to_radians();
            let above = m.moment(m.theta + d, 0.0);
            let below = m.moment(m.phi - d, 0.0);
            assert!(above < -0.1, "{name}: {above}");
            assert!(below > 0.1, "{name}: {below}");
            assert!(m.moment(m.theta + 2.0 * d, 0.0) < above);
            assert!(m.moment(m.phi - 2.0 * d, 0.0) > below);
            // The moment decreases monotonically across the whole range (a stable spring).
            let mut prev = f64::INFINITY;
            for i in 0..=400 {
                let q = m.phi - 0.5 + (m.theta - m.phi + 1.0) * i as f64 / 400.0;
                let mq = m.moment(q, 0.0);
                assert!(mq < prev, "{name} at {q}");
                prev = mq;
            }
        }
    }

    #[test]
    fn stiffness_is_the_derivative_and_moment_is_continuous() {
        for row in APPENDIX_C {
            let m = &row.moment;
            for i in 0..=200 {
                let q = -4.0 + 8.0 * i as f64 / 200.0;
                let h = 1e-6;
                let fd = (m.moment(q + h, 0.0) - m.moment(q - h, 0.0)) / (2.0 * h);
                let k = m.stiffness(q);
                assert!(
                    (fd - k).abs() <= 1e-6 * (1.0 + k.abs()),
                    "{} {q}: {fd} vs {k}",
                    row.joint
                );
            }
        }
        // Continuity at the exponent cap, and finiteness far out.
        let knee = appendix_c("Knee", "FE").unwrap();
        let q_cap = knee.theta + EXPONENT_CAP / knee.k2;
        let (a, b) = (
            knee.moment(q_cap - 1e-9, 0.0),
            knee.moment(q_cap + 1e-9, 0.0),
        );
        assert!((a - b).abs() <= 1e-6 * a.abs());
        for q in [-1e6, -100.0, 100.0, 1e6] {
            for row in APPENDIX_C {
                assert!(row.moment.moment(q, 1e3).is_finite());
            }
        }
    }

    #[test]
    fn hip_values_by_hand() {
        // At the hip's upper limit the first term is exactly k1, the second negligible.
        let hip = appendix_c("Hip", "FE").unwrap();
        let lower = 1.51 * (-21.88f64 * (1.81 + 0.47)).exp();
        assert!((hip.moment(1.81, 0.0) - (-2.44 + lower)).abs() < 1e-12);
        // Damping opposes the rate.
        let damped = PassiveMoment {
            damping: 2.0,
            ..*hip
        };
        assert!((damped.moment(0.5, 1.0) - hip.moment(0.5, 0.0) + 2.0).abs() < 1e-12);
        assert!(appendix_c("Neck", "FE").is_none());
    }
}
