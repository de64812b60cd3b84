//! Contraction dynamics (thesis 5.6 to 5.11): isometric force, maximal shortening velocity,
//! the force-velocity inverse, continuity, and finiteness over a wide grid.

use runtime::muscle::activation::ACTIVATION_MIN;
use runtime::muscle::hill::{
    self, contraction, contraction_velocity, isometric_fibre_length, isometric_force_factor,
    parallel_elastic_force, tendon_force, ForceVelocity, MuscleParams, F_ASYMPT, SLOPE_FACTOR,
};
use runtime::muscle::{evaluate, MuscleState};

/// A few appendix F rows (`thesis/appendix-f-muscles.csv`): pennated, unpennated, slow and
/// fast, short and long tendons.
fn muscles() -> Vec<(&'static str, MuscleParams)> {
    vec![
        (
            "SOLEU",
            MuscleParams::from_appendix_f(7238.9, 0.03, 0.268, 25.0, 25.0, 0.50),
        ),
        (
            "VASL",
            MuscleParams::from_appendix_f(2498.3, 0.084, 0.157, 55.0, 5.0, 0.48),
        ),
        (
            "RECABD",
            MuscleParams::from_appendix_f(260.82, 0.2986, 0.081, 55.0, 0.0, 0.18),
        ),
        (
            "BIFES",
            MuscleParams::from_appendix_f(315.73, 0.173, 0.1, 35.0, 23.0, 0.13),
        ),
        (
            "ILIOCLUMB_LUMB",
            MuscleParams::from_appendix_f(566.64, 0.0515, 0.0019, 35.0, 12.6, 0.02),
        ),
    ]
}

#[test]
fn appendix_f_units_are_converted() {
    let p = MuscleParams::from_appendix_f(7238.9, 0.03, 0.268, 25.0, 25.0, 0.50);
    assert!((p.pennation - 25f64.to_radians()).abs() < 1e-15);
    assert!((p.fast_twitch_fraction - 0.25).abs() < 1e-15);
    assert!((p.a_rel() - 0.2).abs() < 1e-15);
    assert!((p.b_rel() - 2.4).abs() < 1e-15);
}

#[test]
fn force_length_and_elastic_elements_by_hand() {
    for (name, p) in muscles() {
        let l = p.l_ce_opt;
        assert_eq!(isometric_force_factor(&p, l), 1.0, "{name}");
        // Half the width away, 5.6 gives 1 − 1/4.
        assert!((isometric_force_factor(&p, l * (1.0 + 0.275)) - 0.75).abs() < 1e-12);
        assert_eq!(isometric_force_factor(&p, l * 0.44), 0.0);
        assert_eq!(isometric_force_factor(&p, l * 1.56), 0.0);
        // 5.7: F_max at 1.47 L_opt, zero below L_opt.
        assert!((parallel_elastic_force(&p, 1.47 * l) - p.fmax).abs() < 1e-9 * p.fmax);
        assert_eq!(parallel_elastic_force(&p, 0.9 * l), 0.0);
        // 5.10: F_max at 4 % tendon strain, zero when slack.
        let cos_a = p.pennation.cos();
        let l_mtu = p.l_slack * 1.04 + l * cos_a;
        assert!(
            (tendon_force(&p, l, l_mtu) - p.fmax).abs() < 1e-9 * p.fmax,
            "{name}"
        );
        assert_eq!(tendon_force(&p, l, p.l_slack + l * cos_a - 1e-6), 0.0);
    }
}

#[test]
fn full_activation_at_optimal_length_holds_fmax_isometrically() {
    for (name, p) in muscles() {
        let cos_a = p.pennation.cos();
        // F_CE = F_max needs F_SEE = F_max·cos α (PEE is zero at L_opt): ΔL = u·L_slack·√cos α.
        let l_mtu = p.l_slack * (1.0 + 0.04 * cos_a.sqrt()) + p.l_ce_opt * cos_a;
        let c = contraction(&p, 1.0, p.l_ce_opt, l_mtu);
        assert!(
            (c.ce_force - p.fmax).abs() < 1e-9 * p.fmax,
            "{name}: {}",
            c.ce_force
        );
        assert!((c.tendon_force - p.fmax * cos_a).abs() < 1e-9 * p.fmax);
        assert!(c.v_ce.abs() < 1e-12, "{name}: v = {}", c.v_ce);
        // The equilibrium search finds L_opt again.
        let l_eq = isometric_fibre_length(&p, 1.0, l_mtu).unwrap();
        assert!(
            (l_eq - p.l_ce_opt).abs() < 1e-9 * p.l_ce_opt,
            "{name}: {l_eq}"
        );
    }
}

#[test]
fn unloaded_fully_active_muscle_shortens_at_vmax() {
    for (name, p) in muscles() {
        // Slack tendon, no PEE at L_opt: F_CE = 0, so V = −B_rel/A_rel · L_opt = −12 L_opt/s.
        let l_mtu = p.slack_mtu_length(p.l_ce_opt);
        let v = contraction_velocity(&p, 1.0, p.l_ce_opt, l_mtu);
        let v_max = p.b_rel() / p.a_rel() * p.l_ce_opt;
        assert!((v + v_max).abs() < 1e-12 * v_max, "{name}: {v} vs {v_max}");
        assert!((p.max_shortening_velocity() - 12.0 * p.l_ce_opt).abs() < 1e-12);
        // Below q = 0.3, FACTOR = 3.33 q scales the velocity down.
        let v_low = contraction_velocity(&p, 0.15, p.l_ce_opt, l_mtu);
        assert!((v_low / v - 3.33 * 0.15).abs() < 1e-12);
    }
}

#[test]
fn force_velocity_inverse_round_trips() {
    for (name, p) in muscles() {
        for &q in &[ACTIVATION_MIN, 0.05, 0.2, 0.5, 1.0] {
            for &f_isom in &[0.0, 0.01, 0.3, 0.75, 1.0] {
                let fv = ForceVelocity::new(&p, q, f_isom);
                // Velocities (L_opt/s) from far beyond V_max to high eccentric, dense near 0.
                let mut vs: Vec<f64> = (-400..=400).map(|i| i as f64 * 0.05).collect();
                vs.extend((-20..=20).map(|i| i as f64 * 1e-7));
                vs.extend([-1e3, -100.0, 100.0, 1e3, 1e5]);
                for &v in &vs {
                    let f = fv.force(v);
                    let v2 = fv.velocity(f);
                    assert!(
                        (v2 - v).abs() <= 1e-9 * (1.0 + v.abs()),
                        "{name} q={q} f_isom={f_isom}: v={v} -> f={f} -> {v2}"
                    );
                }
                // And the other way round, over forces from negative to far past the asymptote.
                for i in -100..=400 {
                    let f = i as f64 * 0.01;
                    let f2 = fv.force(fv.velocity(f));
                    assert!(
                        (f2 - f).abs() <= 1e-9 * (1.0 + f.abs()),
                        "{name}: f={f} -> {f2}"
                    );
                }
            }
        }
    }
}

#[test]
fn forward_relation_has_the_van_soest_shape() {
    let p = muscles()[1].1;
    let fv = ForceVelocity::new(&p, 1.0, 1.0);
    // Isometric at v = 0, zero force at −V_max, approaching F_asympt·F_isom eccentrically.
    assert!((fv.force(0.0) - 1.0).abs() < 1e-15);
    assert!(fv.force(-12.0).abs() < 1e-12);
    let f_high = fv.force(fv.v_lin);
    assert!(f_high > 1.4 && f_high < F_ASYMPT, "{f_high}");
    // Monotonic increasing over the whole line.
    let mut prev = f64::NEG_INFINITY;
    for i in -3000..=3000 {
        let f = fv.force(i as f64 * 0.01);
        assert!(f > prev);
        prev = f;
    }
    // The slope ratio at v = 0 is the slope factor (one-sided differences).
    let h = 1e-7;
    let conc = (fv.force(0.0) - fv.force(-h)) / h;
    let ecc = (fv.force(h) - fv.force(0.0)) / h;
    assert!((ecc / conc - SLOPE_FACTOR).abs() < 1e-4, "{}", ecc / conc);
}

#[test]
fn velocity_is_continuous_across_every_branch_boundary() {
    for (name, p) in muscles() {
        for &q in &[ACTIVATION_MIN, 0.3, 1.0] {
            for &f_isom in &[0.0, 0.5, 1.0] {
                let fv = ForceVelocity::new(&p, q, f_isom);
                for f0 in [0.0, fv.f_isom, fv.f_lin] {
                    let eps = 1e-10;
                    let (a, b) = (fv.velocity(f0 - eps), fv.velocity(f0 + eps));
                    let scale = 1.0 + fv.slope_lin;
                    assert!((a - b).abs() < 1e-8 * scale, "{name} at f={f0}: {a} vs {b}");
                }
                assert_eq!(fv.velocity(fv.f_isom), 0.0);
            }
        }
        // In terms of the MTU: sweep the MTU length through isometric equilibrium at L_opt.
        let l0 = p.slack_mtu_length(p.l_ce_opt) + 0.04 * p.l_slack * p.pennation.cos().sqrt();
        let mut prev = contraction_velocity(&p, 1.0, p.l_ce_opt, l0 - 1e-4 * p.l_slack);
        for i in 1..=2000 {
            let l = l0 - 1e-4 * p.l_slack + 1e-7 * p.l_slack * i as f64;
            let v = contraction_velocity(&p, 1.0, p.l_ce_opt, l);
            assert!(
                v >= prev,
                "{name}: more tendon force must not make the CE shorten faster"
            );
            assert!((v - prev).abs() < 0.01 * p.l_ce_opt, "{name}: jump at {l}");
            prev = v;
        }
    }
}

#[test]
fn no_nan_or_inf_over_a_wide_grid() {
    for (name, p) in muscles() {
        let l_ref = p.slack_mtu_length(p.l_ce_opt);
        for iq in 0..=20 {
            let q = iq as f64 / 20.0; // includes 0, below the floor
            for il in 0..=68 {
                let l_ce = p.l_ce_opt * (0.3 + 0.025 * il as f64);
                for im in 0..=80 {
                    // From a slack tendon to a tendon stretched to twice its slack length.
                    let l_mtu = l_ref * 0.5 + (l_ref + p.l_slack) * im as f64 / 80.0;
                    let c = contraction(&p, q, l_ce, l_mtu);
                    for x in [c.v_ce, c.tendon_force, c.ce_force, c.pee_force, c.f_isom] {
                        assert!(
                            x.is_finite(),
                            "{name} q={q} l_ce={l_ce} l_mtu={l_mtu}: {c:?}"
                        );
                    }
                }
            }
        }
        // Degenerate inputs stay finite too.
        for (q, l_ce, l_mtu) in [
            (0.0, 0.0, 0.0),
            (1.0, -0.1, 10.0),
            (-1.0, 1e-12, 1e3),
            (2.0, 5.0, 0.0),
        ] {
            let c = contraction(&p, q, l_ce, l_mtu);
            assert!(
                c.v_ce.is_finite() && c.tendon_force.is_finite(),
                "{name}: {c:?}"
            );
        }
    }
}

#[test]
fn muscle_relaxes_to_isometric_equilibrium() {
    // Integrate both ODEs at constant MTU length: the CE settles where V_CE = 0, at the
    // length the bisection predicts.
    let p = muscles()[1].1;
    let l_mtu = p.slack_mtu_length(p.l_ce_opt) + 0.02 * p.l_slack;
    let stim = 0.6;
    let mut s = MuscleState {
        activation: ACTIVATION_MIN,
        l_ce: p.l_ce_opt,
    };
    let dt = 1e-5;
    for _ in 0..100_000 {
        let out = evaluate(&p, &s, stim, l_mtu);
        s.activation += dt * out.activation_rate;
        s.l_ce += dt * out.l_ce_rate();
    }
    assert!((s.activation - stim).abs() < 1e-6);
    let l_eq = isometric_fibre_length(&p, stim, l_mtu).unwrap();
    assert!(
        (s.l_ce - l_eq).abs() < 1e-6 * p.l_ce_opt,
        "{} vs {l_eq}",
        s.l_ce
    );
    let out = evaluate(&p, &s, stim, l_mtu);
    let expect = stim * isometric_force_factor(&p, s.l_ce) * p.fmax * p.pennation.cos();
    assert!((out.tendon_force() - expect).abs() < 1e-4 * p.fmax);
    // A slack MTU has no equilibrium.
    assert!(isometric_fibre_length(&p, stim, 0.5 * p.l_slack).is_none());
}

#[test]
fn ce_force_from_velocity_matches_the_contraction_dynamics() {
    // Independent path: pick a state, get V_CE from the dynamics, then recompute F_CE from
    // (q, L_CE, V_CE) with the forward relation and compare with the elastic elements' F_CE.
    for (name, p) in muscles() {
        for &q in &[0.05, 0.4, 1.0] {
            for k in 0..10 {
                let l_ce = p.l_ce_opt * (0.6 + 0.08 * k as f64);
                let l_mtu = p.slack_mtu_length(l_ce) + 0.03 * p.l_slack * (k as f64 / 10.0);
                let c = contraction(&p, q, l_ce, l_mtu);
                let f = hill::ce_force_from_velocity(&p, q, l_ce, c.v_ce);
                assert!(
                    (f - c.ce_force).abs() < 1e-8 * p.fmax,
                    "{name}: {f} vs {}",
                    c.ce_force
                );
            }
        }
    }
}

#[test]
fn eccentric_branch_is_the_hyperbola_with_force_asymptote_f_asympt() {
    // Written independently as force over velocity: f = f∞ − (f∞ − F_isom)·v0 / (v + v0),
    // f∞ = F_asympt·F_isom, with v0 chosen so that df/dv at v = 0⁺ is S times the concentric
    // df/dv at v = 0⁻, which is (F_isom + A_rel)/(FACTOR·B_rel).
    for (name, p) in muscles() {
        for &q in &[0.1, 1.0] {
            for &f_isom in &[0.4, 1.0] {
                let fv = ForceVelocity::new(&p, q, f_isom);
                let b = (3.33 * q).min(1.0) * p.b_rel();
                let f_inf = F_ASYMPT * f_isom;
                let v0 = (f_inf - f_isom) * b / (SLOPE_FACTOR * (f_isom + p.a_rel()));
                for i in 1..=100 {
                    let v = fv.v_lin * i as f64 / 100.0;
                    let expect = f_inf - (f_inf - f_isom) * v0 / (v + v0);
                    let f = fv.force(v);
                    assert!((f - expect).abs() < 1e-12, "{name}: v={v} {f} vs {expect}");
                }
            }
        }
    }
}

#[test]
fn tendon_reference_length_sets_the_tendon_strain_scale() {
    // 5.10 with the stretch measured against `see_reference_length`: F_max at 4 % of it,
    // a quarter of F_max at 2 %, and slack below L_slack as before.
    let p = muscles()[0].1;
    assert_eq!((p.see_reference_length, p.see_length()), (None, p.l_slack));
    let compliant = MuscleParams {
        see_reference_length: Some(3.0 * p.l_slack),
        ..p
    };
    let (l, cos_a) = (p.l_ce_opt, p.pennation.cos());
    let at = |stretch: f64| compliant.l_slack + stretch + l * cos_a;
    let f = |stretch: f64| tendon_force(&compliant, l, at(stretch));
    assert!((f(0.04 * 3.0 * p.l_slack) - p.fmax).abs() < 1e-9 * p.fmax);
    assert!((f(0.02 * 3.0 * p.l_slack) - 0.25 * p.fmax).abs() < 1e-9 * p.fmax);
    assert!((tendon_force(&p, l, at(0.04 * p.l_slack)) - p.fmax).abs() < 1e-9 * p.fmax);
    assert_eq!(f(-1e-6), 0.0);
    let e = MuscleParams {
        see_reference_length: Some(0.0),
        ..p
    }
    .check()
    .unwrap_err();
    assert_eq!(e.field, "see_reference_length");
}

#[test]
fn parameter_check_names_the_bad_field() {
    for (_, p) in muscles() {
        assert_eq!(p.check(), Ok(()));
    }
    let p = muscles()[0].1;
    let e = MuscleParams { l_slack: 0.0, ..p }.check().unwrap_err();
    assert_eq!(e.field, "l_slack");
    assert_eq!(
        e.to_string(),
        "muscle parameter `l_slack` is 0; expected a positive finite number"
    );
    let e = MuscleParams::from_appendix_f(100.0, 0.1, 0.1, 150.0, 5.0, 0.1).check();
    assert_eq!(e.unwrap_err().field, "fast_twitch_fraction");
    let e = MuscleParams::from_appendix_f(100.0, 0.1, 0.1, 50.0, 90.0, 0.1).check();
    assert_eq!(e.unwrap_err().field, "pennation");
    let e = MuscleParams {
        fmax: f64::NAN,
        ..p
    }
    .check();
    assert_eq!(e.unwrap_err().field, "fmax");
}
