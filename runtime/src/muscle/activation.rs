//! Activation dynamics: neural stimulation `STIM` to active state `q` (thesis 5.3.4).
//!
//! Equation 5.5 (He et al. 1991; Nagano and Gerritsen 2001):
//!
//! ```text
//! q̇ = (STIM − q) · (t1 · STIM + t2),   t2 = 1 / T_deact,   t1 = 1 / T_act − t2
//! ```
//!
//! with `T_act = 0.055 s` and `T_deact = 0.065 s` (Winters and Stark 1988). The rate constant
//! `t1 · STIM + t2` lies between `1 / T_deact` (relaxing, `STIM = 0`) and `1 / T_act` (fully
//! stimulated).
//!
//! **Floor.** Equations 5.8 and 5.9 divide by `q`, so `q` must stay positive. The stimulation
//! is clamped to `[ACTIVATION_MIN, 1]` before it enters 5.5. Since `q̇ ≥ 0` whenever
//! `q ≤ ACTIVATION_MIN`, the interval `[ACTIVATION_MIN, 1]` is invariant: a solution that
//! starts inside stays inside (and an explicit step shorter than `T_act` cannot overshoot it).
//! The contraction dynamics additionally clamp `q` with [`effective_activation`].

/// Activation time constant `T_act` (s), thesis 5.3.4.
pub const T_ACT: f64 = 0.055;
/// Deactivation time constant `T_deact` (s), thesis 5.3.4.
pub const T_DEACT: f64 = 0.065;
/// Lowest active state `q` (and lowest effective stimulation): 1 % of full activation.
pub const ACTIVATION_MIN: f64 = 0.01;

/// `t2 = 1 / T_deact` of equation 5.5 (s⁻¹).
pub const T2: f64 = 1.0 / T_DEACT;
/// `t1 = 1 / T_act − t2` of equation 5.5 (s⁻¹).
pub const T1: f64 = 1.0 / T_ACT - T2;

/// Clamp a stimulation to the range equation 5.5 is fed with, `[ACTIVATION_MIN, 1]`.
/// A NaN stimulation is treated as zero.
#[inline]
pub fn effective_stimulation(stim: f64) -> f64 {
    if stim.is_nan() {
        return ACTIVATION_MIN;
    }
    stim.clamp(ACTIVATION_MIN, 1.0)
}

/// Clamp an active state to `[ACTIVATION_MIN, 1]`, the range equations 5.8 and 5.9 accept.
/// A NaN active state is treated as the floor.
#[inline]
pub fn effective_activation(q: f64) -> f64 {
    if q.is_nan() {
        return ACTIVATION_MIN;
    }
    q.clamp(ACTIVATION_MIN, 1.0)
}

/// Rate of change of the active state, `q̇` of equation 5.5 (s⁻¹).
///
/// `stim` is clamped with [`effective_stimulation`]; `q` is used as given so that the
/// restoring rate towards the invariant interval stays visible to the integrator.
#[inline]
pub fn activation_rate(stim: f64, q: f64) -> f64 {
    let stim = effective_stimulation(stim);
    (stim - q) * (T1 * stim + T2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_constants_match_the_time_constants() {
        // Fully stimulated, the rate constant is 1 / T_act; relaxed it is 1 / T_deact.
        assert!(((T1 * 1.0 + T2) - 1.0 / T_ACT).abs() < 1e-12);
        let relaxing = activation_rate(0.0, 0.5) / (ACTIVATION_MIN - 0.5);
        assert!((relaxing - (T1 * ACTIVATION_MIN + T2)).abs() < 1e-12);
    }

    #[test]
    fn constant_full_stimulation_gives_exponential_rise_with_t_act() {
        // With STIM = 1 the equation is linear: q(t) = 1 − (1 − q0) exp(−t / T_act).
        let (mut q, dt) = (ACTIVATION_MIN, 1e-5);
        let q0 = q;
        let n = 10_000; // 0.1 s
        for _ in 0..n {
            // Classical Runge-Kutta, so the comparison tests the equation, not the integrator.
            let k1 = activation_rate(1.0, q);
            let k2 = activation_rate(1.0, q + 0.5 * dt * k1);
            let k3 = activation_rate(1.0, q + 0.5 * dt * k2);
            let k4 = activation_rate(1.0, q + dt * k3);
            q += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        let t = n as f64 * dt;
        let exact = 1.0 - (1.0 - q0) * (-t / T_ACT).exp();
        assert!((q - exact).abs() < 1e-10, "{q} vs {exact}");
    }

    #[test]
    fn floor_is_invariant_under_explicit_steps() {
        let mut q: f64 = 0.3;
        for _ in 0..10_000 {
            q += 1e-3 * activation_rate(0.0, q);
            assert!(q >= ACTIVATION_MIN - 1e-15);
        }
        assert!((q - ACTIVATION_MIN).abs() < 1e-9);
        // Out-of-range and NaN stimulation are clamped.
        assert_eq!(activation_rate(2.0, 1.0), 0.0);
        assert_eq!(activation_rate(f64::NAN, ACTIVATION_MIN), 0.0);
    }
}
