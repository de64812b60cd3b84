//! The muscle model on every muscle of appendix F: isometric force, maximal velocity,
//! equilibrium, finiteness, and a twitch integrated in time with its energy.

use runtime::muscle::activation::ACTIVATION_MIN;
use runtime::muscle::energy::mass_from_fmax;
use runtime::muscle::hill::{contraction, isometric_fibre_length, MuscleParams};
use runtime::muscle::{evaluate, metabolic_power, EnergyParams, MuscleState};

/// Appendix F (`thesis/appendix-f-muscles.csv`), one row per muscle: name, F_max (N),
/// L_CEopt (m), L_slack (m), %FT, pennation (deg), mass (kg, appendix B).
pub const APPENDIX_F: [(&str, [f64; 6]); 45] = [
    ("RECABD", [260.82, 0.2986, 0.081, 55.0, 0.0, 0.18]),
    ("ILIOCLUMB_LUMB", [566.64, 0.0515, 0.0019, 35.0, 12.6, 0.02]),
    (
        "ILIOCLUMB_THOR1",
        [375.97, 0.0731, 0.0366, 40.0, 12.6, 0.04],
    ),
    (
        "ILIOCLUMB_THOR2",
        [113.69, 0.1459, 0.1536, 40.0, 13.8, 0.02],
    ),
    (
        "LONGISTHOR_LUMB",
        [446.68, 0.0515, 0.0019, 35.0, 12.6, 0.03],
    ),
    (
        "LONGISTHOR_THOR1",
        [365.23, 0.098, 0.1494, 40.0, 12.6, 0.05],
    ),
    (
        "LONGISTHOR_THOR2",
        [196.04, 0.1061, 0.255, 40.0, 12.6, 0.02],
    ),
    (
        "LONGISTHOR_THOR_RIB1",
        [365.2, 0.1045, 0.1313, 40.0, 12.6, 0.04],
    ),
    (
        "LONGISTHOR_THOR_RIB2",
        [68.9, 0.1357, 0.1847, 40.0, 12.6, 0.01],
    ),
    ("QUADLUMB_POST", [115.46, 0.0361, 0.0303, 35.0, 7.4, 0.01]),
    ("QUADLUMB_MID", [29.9, 0.0631, 0.0328, 35.0, 7.4, 0.0]),
    ("QUADLUMB_ANT", [46.46, 0.1033, 0.0537, 35.0, 7.4, 0.01]),
    ("MULFID", [488.06, 0.0809, 0.0246, 35.0, 0.0, 0.08]),
    ("EXTOB1", [516.63, 0.0384, 0.0466, 55.0, 0.0, 0.04]),
    ("EXTOB2", [155.84, 0.0471, 0.0515, 55.0, 0.0, 0.01]),
    ("EXTOB3", [226.63, 0.0565, 0.0571, 55.0, 0.0, 0.02]),
    ("INTOB1", [426.17, 0.0517, 0.0783, 55.0, 0.0, 0.03]),
    ("INTOB2", [337.58, 0.0697, 0.047, 55.0, 0.0, 0.03]),
    ("INTOB3", [138.93, 0.0544, 0.0367, 55.0, 0.0, 0.01]),
    ("PSOASM", [1113.11, 0.1841, 0.1647, 50.0, 10.7, 0.21]),
    ("ILIA", [1357.4, 0.1, 0.1, 50.0, 7.0, 0.21]),
    ("GMAXI", [2359.1, 0.142, 0.125, 50.0, 5.0, 0.77]),
    ("GMEDI", [2421.11, 0.0535, 0.078, 50.0, 8.0, 0.37]),
    ("GMINI", [1044.93, 0.038, 0.051, 50.0, 1.0, 0.12]),
    ("ADDLO", [881.64, 0.138, 0.11, 35.0, 6.0, 0.28]),
    ("ADDMA", [2359.05, 0.087, 0.06, 45.0, 5.0, 0.6]),
    ("ADDBR", [446.83, 0.133, 0.02, 55.0, 0.0, 0.14]),
    ("PIRI", [796.69, 0.026, 0.115, 50.0, 10.0, 0.05]),
    ("QUAD", [1065.1, 0.054, 0.024, 50.0, 0.0, 0.12]),
    ("RECTF", [1666.3, 0.114, 0.31, 55.0, 5.0, 0.32]),
    ("BIFEL", [1060.45, 0.109, 0.341, 35.0, 0.0, 0.27]),
    ("SEMM", [1797.02, 0.08, 0.359, 50.0, 15.0, 0.33]),
    ("SEMT", [902.58, 0.201, 0.262, 50.0, 5.0, 0.42]),
    ("VASL", [2498.3, 0.084, 0.157, 55.0, 5.0, 0.48]),
    ("VASI", [3180.57, 0.087, 0.136, 50.0, 3.0, 0.64]),
    ("VASM", [2593.72, 0.089, 0.126, 50.0, 5.0, 0.53]),
    ("BIFES", [315.73, 0.173, 0.1, 35.0, 23.0, 0.13]),
    ("GASM", [1962.6, 0.045, 0.408, 45.0, 17.0, 0.2]),
    ("GASL", [554.66, 0.064, 0.385, 45.0, 8.0, 0.08]),
    ("TIBAN", [654.73, 0.098, 0.223, 30.0, 5.0, 0.15]),
    ("SOLEU", [7238.9, 0.03, 0.268, 25.0, 25.0, 0.5]),
    ("TIBPOS", [1018.9, 0.031, 0.31, 45.0, 12.0, 0.07]),
    ("PERL", [956.1, 0.049, 0.345, 40.0, 10.0, 0.11]),
    ("PERB", [760.6, 0.05, 0.161, 55.0, 5.0, 0.09]),
    ("FHAL", [718.34, 0.043, 0.38, 50.0, 10.0, 0.07]),
];

fn params() -> impl Iterator<Item = (&'static str, MuscleParams)> {
    APPENDIX_F.iter().map(|(name, r)| {
        (
            *name,
            MuscleParams::from_appendix_f(r[0], r[1], r[2], r[3], r[4], r[5]),
        )
    })
}

/// MTU length giving CE force `f_rel·F_max` at `L_CE = L_CEopt` (no PEE there).
fn mtu_length_for(p: &MuscleParams, f_rel: f64) -> f64 {
    let cos_a = p.pennation.cos();
    p.slack_mtu_length(p.l_ce_opt) + 0.04 * p.l_slack * (f_rel * cos_a).sqrt()
}

#[test]
fn every_muscle_holds_fmax_and_shortens_at_vmax() {
    for (name, p) in params() {
        let c = contraction(&p, 1.0, p.l_ce_opt, mtu_length_for(&p, 1.0));
        assert!((c.ce_force - p.fmax).abs() < 1e-9 * p.fmax, "{name}");
        assert!(c.v_ce.abs() < 1e-9 * p.l_ce_opt, "{name}: {}", c.v_ce);
        let v = contraction(&p, 1.0, p.l_ce_opt, p.slack_mtu_length(p.l_ce_opt)).v_ce;
        assert!((v + 12.0 * p.l_ce_opt).abs() < 1e-12, "{name}");
        for q in [0.05, 0.5, 1.0] {
            let l_mtu = mtu_length_for(&p, 0.5 * q);
            let l = isometric_fibre_length(&p, q, l_mtu).unwrap();
            let c = contraction(&p, q, l, l_mtu);
            assert!(c.v_ce.abs() < 1e-6 * p.l_ce_opt, "{name} q={q}: {}", c.v_ce);
        }
    }
}

#[test]
fn every_muscle_is_finite_over_a_grid() {
    for (name, p) in params() {
        let l_ref = p.slack_mtu_length(p.l_ce_opt);
        for q in [0.0, ACTIVATION_MIN, 0.1, 0.5, 1.0] {
            for il in 0..=34 {
                let l_ce = p.l_ce_opt * (0.3 + 0.05 * il as f64);
                for im in 0..=40 {
                    let l_mtu = 0.5 * l_ref + (l_ref + p.l_slack) * im as f64 / 40.0;
                    let c = contraction(&p, q, l_ce, l_mtu);
                    assert!(
                        c.v_ce.is_finite() && c.tendon_force.is_finite(),
                        "{name}: q={q} l_ce={l_ce} l_mtu={l_mtu}"
                    );
                }
            }
        }
    }
}

/// Stiffness of the contraction ODE, `−∂V_CE/∂L_CE` (s⁻¹), at isometric equilibrium.
fn ode_stiffness(p: &MuscleParams, q: f64, l_mtu: f64) -> f64 {
    let l = isometric_fibre_length(p, q, l_mtu).unwrap();
    let h = 1e-9 * p.l_ce_opt;
    // One-sided difference on the shortened side (where the tendon force is higher, so the
    // eccentric branch): the force-velocity kink sits at V = 0.
    let v1 = contraction(p, q, l - h, l_mtu).v_ce;
    let v0 = contraction(p, q, l, l_mtu).v_ce;
    (v1 - v0) / h
}

#[test]
fn twitch_of_every_muscle_at_fixed_length() {
    // A 0.1 s pulse of full stimulation at a fixed MTU length (tendon at 1 % strain), with
    // semi-implicit steps small enough for the stiffest muscle: force rises and decays, the
    // CE returns to its resting length, and the energy is positive.
    let e = EnergyParams::default();
    let mut stiffest = (0.0, "");
    for (name, mut p) in params() {
        // Appendix B rounds QUADLUMB_MID's mass to 0.00 kg; without heat, the negative work of
        // the relaxing CE would make its energy negative. Use the F_max rule there.
        if p.mass == 0.0 {
            p.mass = mass_from_fmax(p.fmax, p.l_ce_opt);
        }
        let l_mtu = p.slack_mtu_length(p.l_ce_opt) + 0.01 * p.l_slack;
        let k = ode_stiffness(&p, 1.0, l_mtu);
        assert!(k.is_finite() && k > 0.0, "{name}: {k}");
        // At full isometric force the tendon is stiffer (but the force-length slope is zero).
        let k_max = ode_stiffness(&p, 1.0, mtu_length_for(&p, 1.0)).max(k);
        assert!(k_max.is_finite(), "{name}");
        if k_max > stiffest.0 {
            stiffest = (k_max, name);
        }
        let l0 = isometric_fibre_length(&p, ACTIVATION_MIN, l_mtu).unwrap();
        let mut s = MuscleState {
            activation: ACTIVATION_MIN,
            l_ce: l0,
        };
        let dt = 0.2 / k.max(100.0);
        let n = (0.6 / dt) as usize;
        let (mut peak, mut energy) = (0.0f64, 0.0);
        for i in 0..n {
            let t = i as f64 * dt;
            let stim = if t < 0.1 { 1.0 } else { 0.0 };
            let out = evaluate(&p, &s, stim, l_mtu);
            energy += dt * metabolic_power(&p, &e, &s, stim, &out).total();
            peak = peak.max(out.tendon_force());
            s.activation += dt * out.activation_rate;
            s.l_ce += dt * out.l_ce_rate();
            assert!(
                s.l_ce.is_finite() && s.activation.is_finite(),
                "{name} at {t}"
            );
        }
        let rest = evaluate(&p, &s, 0.0, l_mtu).tendon_force();
        assert!(peak > 0.2 * p.fmax, "{name}: peak {peak}");
        assert!(rest < 0.05 * p.fmax, "{name}: rest {rest}");
        assert!(
            (s.l_ce - l0).abs() < 0.02 * p.l_ce_opt,
            "{name}: {} vs {l0}",
            s.l_ce
        );
        assert!(energy > 0.0, "{name}: {energy}");
    }
    eprintln!(
        "stiffest contraction ODE (full activation, 1 % tendon strain or F_CE = F_max): {} with {:.0} 1/s",
        stiffest.1, stiffest.0
    );
}
