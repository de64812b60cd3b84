//! Energy model of Umberger et al. (2003): sign and size of the heat terms, the work term,
//! and a plausible whole-muscle magnitude.

use runtime::muscle::activation::ACTIVATION_MIN;
use runtime::muscle::energy::{
    basal_power, energy_per_metre, mass_from_fmax, muscle_power, EnergyParams,
};
use runtime::muscle::hill::{contraction, isometric_fibre_length, Contraction, MuscleParams};

fn vastus() -> MuscleParams {
    // VASL of appendix F: 2498.3 N, L_opt 0.084 m, L_slack 0.157 m, 55 % FT, 5°, 0.48 kg.
    MuscleParams::from_appendix_f(2498.3, 0.084, 0.157, 55.0, 5.0, 0.48)
}

fn state(p: &MuscleParams, l_ce: f64, v_rel: f64, f_ce: f64) -> Contraction {
    let f_isom = runtime::muscle::hill::isometric_force_factor(p, l_ce);
    Contraction {
        v_ce: v_rel * p.l_ce_opt,
        tendon_force: f_ce * p.pennation.cos(),
        ce_force: f_ce,
        pee_force: 0.0,
        f_isom,
    }
}

#[test]
fn heat_is_never_negative_and_isometric_work_is_zero() {
    let p = vastus();
    let e = EnergyParams::default();
    for is in 0..=10 {
        let stim = is as f64 / 10.0;
        for iq in 0..=10 {
            let q = (iq as f64 / 10.0).max(ACTIVATION_MIN);
            for il in 0..=20 {
                let l_ce = p.l_ce_opt * (0.4 + 0.06 * il as f64);
                for iv in -12..=12 {
                    let v = iv as f64; // L_opt/s
                    let c = state(&p, l_ce, v, 0.5 * p.fmax);
                    let pw = muscle_power(&p, &e, stim, q, l_ce, &c);
                    assert!(pw.activation_maintenance > 0.0);
                    assert!(pw.shortening_lengthening >= 0.0, "{pw:?}");
                    assert!(pw.total().is_finite());
                    if iv == 0 {
                        assert_eq!(pw.work, 0.0);
                        assert_eq!(pw.shortening_lengthening, 0.0);
                    }
                }
            }
        }
    }
}

#[test]
fn values_by_hand_at_full_activation() {
    let p = vastus();
    let e = EnergyParams::default();
    let m = p.mass;
    // Isometric at L_opt, STIM = q = 1: only the activation-maintenance heat,
    // S · (1.28·55 + 25) W/kg = 1.5 · 95.4 W/kg.
    let c = state(&p, p.l_ce_opt, 0.0, p.fmax);
    let pw = muscle_power(&p, &e, 1.0, 1.0, p.l_ce_opt, &c);
    assert!((pw.activation_maintenance - m * 1.5 * 95.4).abs() < 1e-9);
    assert_eq!(pw.total(), pw.activation_maintenance);
    // Shortening at 2 L_opt/s under 0.4 F_max:
    // slow: α_ST = 100/4.8 W/kg per L_opt/s, fast: α_FT = 153/12.
    let c = state(&p, p.l_ce_opt, -2.0, 0.4 * p.fmax);
    let pw = muscle_power(&p, &e, 1.0, 1.0, p.l_ce_opt, &c);
    let h_s = 2.0 * (100.0 / 4.8 * 0.45 + 153.0 / 12.0 * 0.55);
    assert!((pw.shortening_lengthening - m * 1.5 * h_s).abs() < 1e-9);
    assert!((pw.work - 0.4 * p.fmax * 2.0 * p.l_ce_opt).abs() < 1e-9);
    // The slow-twitch part saturates at 100 W/kg beyond V_max,ST = 4.8 L_opt/s.
    let c = state(&p, p.l_ce_opt, -10.0, 0.0);
    let pw = muscle_power(&p, &e, 1.0, 1.0, p.l_ce_opt, &c);
    let h_s = 100.0 * 0.45 + 153.0 / 12.0 * 10.0 * 0.55;
    assert!((pw.shortening_lengthening - m * 1.5 * h_s).abs() < 1e-9);
    // Lengthening at 1 L_opt/s under 1.2 F_max: heat 4·α_ST·v·A, negative work.
    let c = state(&p, p.l_ce_opt, 1.0, 1.2 * p.fmax);
    let pw = muscle_power(&p, &e, 1.0, 1.0, p.l_ce_opt, &c);
    assert!((pw.shortening_lengthening - m * 1.5 * 4.0 * 100.0 / 4.8).abs() < 1e-9);
    assert!((pw.work + 1.2 * p.fmax * p.l_ce_opt).abs() < 1e-9);
    let no_neg = EnergyParams {
        include_negative_work: false,
        ..e
    };
    assert_eq!(
        muscle_power(&p, &no_neg, 1.0, 1.0, p.l_ce_opt, &c).work,
        0.0
    );
}

#[test]
fn activation_dependence_and_descending_limb() {
    let p = vastus();
    let e = EnergyParams::default();
    let c = state(&p, p.l_ce_opt, 0.0, 0.0);
    // Rising stimulation counts fully, decaying activation half-way.
    let rising = muscle_power(&p, &e, 0.8, 0.2, p.l_ce_opt, &c).activation_maintenance;
    assert!((rising - p.mass * 1.5 * 95.4 * 0.8f64.powf(0.6)).abs() < 1e-9);
    let falling = muscle_power(&p, &e, 0.2, 0.8, p.l_ce_opt, &c).activation_maintenance;
    assert!((falling - p.mass * 1.5 * 95.4 * 0.5f64.powf(0.6)).abs() < 1e-9);
    // Relaxed muscle: floored at 1 W/kg before scaling when A^0.6 is small enough.
    let relaxed = muscle_power(&p, &e, 0.0, ACTIVATION_MIN, p.l_ce_opt, &c);
    let a: f64 = 0.5 * ACTIVATION_MIN;
    assert!(
        (relaxed.activation_maintenance - p.mass * 1.5 * (95.4 * a.powf(0.6)).max(1.0)).abs()
            < 1e-9
    );
    // Descending limb at 1.3 L_opt: (0.4 + 0.6 F_isom) of the heat.
    let l = 1.3 * p.l_ce_opt;
    let c = state(&p, l, 0.0, 0.0);
    let f_isom = c.f_isom;
    let am = muscle_power(&p, &e, 1.0, 1.0, l, &c).activation_maintenance;
    assert!((am - p.mass * 1.5 * 95.4 * (0.4 + 0.6 * f_isom)).abs() < 1e-9);
}

#[test]
fn plausible_magnitude_for_a_maximal_concentric_contraction() {
    // Vastus lateralis, fully active, shortening at the velocity its own dynamics give under
    // 0.3 F_max, near maximal power (about a third of V_max). The heat rate does not depend on
    // the muscle's strength per kilogram: S · (h_AM + shortening heat) ≈ 1.5 · (95 + 71) W/kg,
    // inside the few hundred W/kg Umberger et al. (2003) report near maximal power.
    let p = vastus();
    let e = EnergyParams::default();
    let l_ce = p.l_ce_opt;
    let f_ce = 0.3 * p.fmax;
    let stretch = 0.04 * p.l_slack * (f_ce * p.pennation.cos() / p.fmax).sqrt();
    let l_mtu = p.slack_mtu_length(l_ce) + stretch;
    let c = contraction(&p, 1.0, l_ce, l_mtu);
    assert!((c.ce_force - f_ce).abs() < 1e-6 * p.fmax);
    let v_rel = c.v_ce / p.l_ce_opt;
    assert!(v_rel < -3.0 && v_rel > -5.0, "{v_rel}");
    let pw = muscle_power(&p, &e, 1.0, 1.0, l_ce, &c);
    let heat_per_kg = pw.heat() / p.mass;
    assert!((150.0..500.0).contains(&heat_per_kg), "{heat_per_kg} W/kg");
    // The work rate per kilogram is (F_max L_opt / m) · f · |v|; with m = F_max/K·ρ·L_opt
    // (K = 46 N/cm², ρ = 1059.7 kg/m³) that is K/ρ · f · |v|.
    let m = mass_from_fmax(p.fmax, p.l_ce_opt);
    let p_rule = MuscleParams { mass: m, ..p };
    let pw_rule = muscle_power(&p_rule, &e, 1.0, 1.0, l_ce, &c);
    let expect = 46.0e4 / 1059.7 * 0.3 * v_rel.abs();
    assert!((pw_rule.work / m - expect).abs() < 1e-6 * expect);
    // And an isometric equilibrium at half activation uses no work, only heat.
    let l_mtu = p.slack_mtu_length(p.l_ce_opt) + 0.02 * p.l_slack;
    let l_eq = isometric_fibre_length(&p, 0.5, l_mtu).unwrap();
    let c = contraction(&p, 0.5, l_eq, l_mtu);
    let pw = muscle_power(&p, &e, 0.5, 0.5, l_eq, &c);
    assert!(
        pw.work.abs() < 1e-6 && pw.shortening_lengthening.abs() < 1e-6,
        "{pw:?}"
    );
}

#[test]
fn whole_body_helpers() {
    let e = EnergyParams::default();
    assert!((basal_power(&e, 72.8) - 1.2 * 72.8).abs() < 1e-12);
    // 8.5 J/(kg·m), the thesis's result, for 72.8 kg over 1.95 m (three steps of 0.65 m).
    let energy = 8.5 * 72.8 * 1.95;
    assert!((energy_per_metre(energy, 72.8, 1.95) - 8.5).abs() < 1e-12);
    assert_eq!(energy_per_metre(energy, 72.8, 0.0), 0.0);
    // The mass rule reproduces appendix B where it applies (GMAXI 0.77 kg, SOLEU 0.50 kg).
    assert!((mass_from_fmax(2359.1, 0.142) - 0.77).abs() < 0.005);
    assert!((mass_from_fmax(7238.9, 0.03) - 0.50).abs() < 0.005);
}
