//! Energy model of Umberger et al. (2003): hand-worked values for an isometric, a shortening
//! and a lengthening case, the minimum heat rate, the 2010 variant, and the CE work integrated
//! over a twitch against the elastic energy it stores.

use runtime::muscle::activation::{activation_rate, ACTIVATION_MIN};
use runtime::muscle::energy::{
    basal_power, energy_mass, energy_per_metre, mass_from_fmax, muscle_power, EnergyParams,
};
use runtime::muscle::hill::{
    contraction, isometric_fibre_length, Contraction, MuscleParams, SEE_STRAIN_AT_FMAX,
};

fn vastus() -> MuscleParams {
    // VASL of appendix F: 2498.3 N, L_opt 0.084 m, L_slack 0.157 m, 55 % FT, 5°, 0.48 kg.
    MuscleParams::from_appendix_f(2498.3, 0.084, 0.157, 55.0, 5.0, 0.48)
}

/// A contraction state with CE length `l_ce`, speed `v_rel` L_opt/s and CE force `f_ce`.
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

fn close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() < 1e-9 * want.abs().max(1.0),
        "{what}: {got} vs {want} by hand"
    );
}

#[test]
fn isometric_by_hand() {
    // VASL, 55 % FT: h_AM = 1.28·55 + 25 = 95.4 W/kg. Isometric at L_opt, STIM 0.6 rising
    // above q = 0.4, so A = STIM = 0.6, A^0.6 = exp(0.6 ln 0.6) = 0.736022.
    // Ḣ_AM = S·h_AM·A^0.6 = 1.5 · 95.4 · 0.736022 = 105.3247 W/kg; × 0.48 kg = 50.5559 W.
    // No shortening heat, no work (V_CE = 0), heat above 1 W/kg so no floor.
    let p = vastus();
    let e = EnergyParams::default();
    let c = state(&p, p.l_ce_opt, 0.0, 0.5 * p.fmax);
    let pw = muscle_power(&p, &e, 0.6, 0.4, p.l_ce_opt, &c);
    close(pw.activation_maintenance, 50.55587383451134, "Ḣ_AM");
    assert_eq!(pw.shortening_lengthening, 0.0);
    assert_eq!(pw.work, 0.0);
    assert_eq!(pw.heat_floor, 0.0);
    close(pw.total(), 50.55587383451134, "total");
}

#[test]
fn shortening_by_hand() {
    // VASL shortening at 3 L_opt/s (0.252 m/s) under F_CE = 0.3 F_max = 749.49 N, STIM = q =
    // 1 (A = 1), at L_opt.
    // Ḣ_AM = 1.5 · 95.4 = 143.1 W/kg → 68.688 W.
    // α_ST = 4·25/(12/2.5) = 20.8333, α_FT = 153/12 = 12.75 (W/kg per L_opt/s);
    // slow part min(20.8333·3, 100) = 62.5, fast part 12.75·3 = 38.25;
    // Ḣ_S = 1.5 · 1² · (62.5·0.45 + 38.25·0.55) = 1.5 · 49.1625 = 73.74375 W/kg → 35.397 W.
    // Ẇ = F_CE · |V_CE| = 749.49 · 0.252 = 188.87148 W. Total 292.95648 W.
    let p = vastus();
    let e = EnergyParams::default();
    let c = state(&p, p.l_ce_opt, -3.0, 0.3 * p.fmax);
    let pw = muscle_power(&p, &e, 1.0, 1.0, p.l_ce_opt, &c);
    close(pw.activation_maintenance, 68.688, "Ḣ_AM");
    close(pw.shortening_lengthening, 35.397, "Ḣ_S");
    close(pw.work, 188.87148, "Ẇ_CE");
    close(pw.total(), 292.95648, "total");
    // Beyond V_max,ST = 4.8 L_opt/s the slow part stays at 100 W/kg: at 10 L_opt/s,
    // Ḣ_S = 1.5 · (100·0.45 + 12.75·10·0.55) = 1.5 · 115.125 = 172.6875 W/kg → 82.89 W.
    let c = state(&p, p.l_ce_opt, -10.0, 0.0);
    let pw = muscle_power(&p, &e, 1.0, 1.0, p.l_ce_opt, &c);
    close(pw.shortening_lengthening, 82.89, "Ḣ_S at 10 L_opt/s");
}

#[test]
fn lengthening_on_the_descending_limb_by_hand() {
    // VASL lengthening at 1.5 L_opt/s (0.126 m/s) at 1.2 L_opt under F_CE = 1000 N, STIM 0.3
    // below q = 0.5, so A = (0.3 + 0.5)/2 = 0.4, A^0.6 = 0.577080.
    // F_isom(1.2) = 1 − 0.2²/0.55² = 0.867769.
    // Ḣ_AM = 1.5 · 95.4·(0.4 + 0.6·0.867769) · 0.577080 = 1.5 · 87.83107 · 0.577080
    //      = 76.02833 W/kg → 36.49360 W.
    // Ḣ_L = 1.5 · A · 4·α_ST · v · F_isom = 1.5 · 0.4 · 83.3333 · 1.5 · 0.867769
    //     = 65.08264 W/kg → 31.23967 W.
    // Ẇ = −1000 · 0.126 = −126 W (2003: negative work counted). Total −58.26673 W.
    let p = vastus();
    let e = EnergyParams::default();
    let l = 1.2 * p.l_ce_opt;
    let c = state(&p, l, 1.5, 1000.0);
    close(c.f_isom, 0.8677685950413223, "F_isom");
    let pw = muscle_power(&p, &e, 0.3, 0.5, l, &c);
    close(pw.activation_maintenance, 36.49359823027026, "Ḣ_AM");
    close(pw.shortening_lengthening, 31.239669421487616, "Ḣ_L");
    close(pw.work, -126.0, "Ẇ_CE");
    close(
        pw.total(),
        36.49359823027026 + 31.239669421487616 - 126.0,
        "total",
    );
    // Umberger (2010): lengthening heat 0.3 α_ST instead of 4 α_ST, negative work dropped.
    let pw10 = muscle_power(&p, &EnergyParams::umberger2010(), 0.3, 0.5, l, &c);
    close(pw10.activation_maintenance, 36.49359823027026, "2010 Ḣ_AM");
    close(
        pw10.shortening_lengthening,
        31.239669421487616 * 0.3 / 4.0,
        "2010 Ḣ_L",
    );
    assert_eq!(pw10.work, 0.0);
}

#[test]
fn minimum_heat_rate_by_hand() {
    // A pure slow-twitch muscle (h_AM = 25 W/kg) relaxed (STIM = q = 0.01, A = 0.01,
    // A^0.6 = 0.0630957) beyond the active range (1.6 L_opt, F_isom = 0), isometric:
    // Ḣ_AM = 1.5 · 25·(0.4 + 0) · 0.0630957 = 0.946436 W/kg < 1 W/kg, so the floor adds
    // 0.053564 W/kg; for 0.1 kg: 0.0946436 W and 0.0053564 W, heat exactly 0.1 W.
    let p = MuscleParams::from_appendix_f(500.0, 0.1, 0.2, 0.0, 0.0, 0.1);
    let e = EnergyParams::default();
    let l = 1.6 * p.l_ce_opt;
    let c = state(&p, l, 0.0, 0.0);
    assert_eq!(c.f_isom, 0.0);
    let pw = muscle_power(&p, &e, ACTIVATION_MIN, ACTIVATION_MIN, l, &c);
    close(pw.activation_maintenance, 0.0946436016720291, "Ḣ_AM");
    close(pw.heat_floor, 0.0053563983279710, "floor");
    close(pw.heat(), 0.1, "heat");
    // Without the floor the heat is Ḣ_AM alone.
    let off = EnergyParams {
        min_heat_rate: 0.0,
        ..e
    };
    assert_eq!(muscle_power(&p, &off, 0.0, 0.0, l, &c).heat_floor, 0.0);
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
                    assert!(pw.heat() >= p.mass * e.min_heat_rate - 1e-12);
                    assert!(pw.total().is_finite());
                    if iv == 0 {
                        assert_eq!(pw.work, 0.0);
                        assert_eq!(pw.shortening_lengthening, 0.0);
                    }
                }
            }
        }
    }
    // A negative CE force (PEE pulling harder than the tendon) does no work.
    let c = state(&p, 1.2 * p.l_ce_opt, -2.0, -100.0);
    assert_eq!(
        muscle_power(&p, &e, 1.0, 1.0, 1.2 * p.l_ce_opt, &c).work,
        0.0
    );
}

/// Elastic energy (J) stored in the SEE of `p` stretched by `stretch` beyond slack:
/// `∫ F_max (x/(u L_s))² dx = F_max x³ / (3 (u L_s)²)`.
fn see_energy(p: &MuscleParams, stretch: f64) -> f64 {
    let s = SEE_STRAIN_AT_FMAX * p.see_length();
    if stretch > 0.0 {
        p.fmax * stretch.powi(3) / (3.0 * s * s)
    } else {
        0.0
    }
}

#[test]
fn work_over_a_twitch_is_the_elastic_energy_stored() {
    // A muscle without pennation at a fixed MTU length, CE below L_opt (no PEE force): a
    // 0.1 s pulse of full stimulation, then 0.2 s of relaxation, integrated with classical
    // RK4 on [q, L_CE, E_work, E_heat]. With L_MTU fixed, every joule of CE work goes into
    // the tendon: ∫ −F_CE V_CE dt = E_SEE(t) − E_SEE(0) at every instant (an independent
    // check of the work term and its sign), and the heat integral lies between the rates at
    // the start of the pulse and at full activation, times the time.
    let p = MuscleParams::from_appendix_f(1000.0, 0.1, 0.2, 50.0, 0.0, 0.2);
    let e = EnergyParams::default();
    let l_mtu = p.l_slack * 1.004 + 0.85 * p.l_ce_opt;
    let l0 = isometric_fibre_length(&p, ACTIVATION_MIN, l_mtu).unwrap();
    assert!(l0 < p.l_ce_opt);
    let stretch = |l_ce: f64| l_mtu - l_ce - p.l_slack;
    let e0 = see_energy(&p, stretch(l0));
    let stim_at = |t: f64| if t < 0.1 { 1.0 } else { 0.0 };
    let rate = |t: f64, x: &[f64; 4]| -> [f64; 4] {
        let stim = stim_at(t);
        let c = contraction(&p, x[0], x[1], l_mtu);
        let pw = muscle_power(&p, &e, stim, x[0], x[1], &c);
        [activation_rate(stim, x[0]), c.v_ce, pw.work, pw.heat()]
    };
    let dt = 2e-5;
    let mut x = [ACTIVATION_MIN, l0, 0.0, 0.0];
    let mut t = 0.0;
    let mut worst: f64 = 0.0;
    let mut peak_work: f64 = 0.0;
    for _ in 0..15_000 {
        // The pulse edge at 0.1 s falls on a step boundary (5000 steps).
        let k1 = rate(t, &x);
        let add = |x: &[f64; 4], k: &[f64; 4], h: f64| std::array::from_fn(|i| x[i] + h * k[i]);
        let k2 = rate(t + 0.5 * dt, &add(&x, &k1, 0.5 * dt));
        let k3 = rate(t + 0.5 * dt, &add(&x, &k2, 0.5 * dt));
        let k4 = rate(t + dt, &add(&x, &k3, dt));
        for i in 0..4 {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t += dt;
        let stored = see_energy(&p, stretch(x[1])) - e0;
        worst = worst.max((x[2] - stored).abs());
        peak_work = peak_work.max(x[2]);
    }
    // The tendon is stretched to near F_max: about 1000 N × 8 mm / 3 ≈ 2.6 J.
    assert!(peak_work > 1.0, "peak CE work {peak_work} J");
    assert!(worst < 1e-6 * peak_work, "work vs stored energy: {worst} J");
    // Heat: at least the relaxed rate and at most the full-activation rate, times 0.3 s.
    let c = contraction(&p, 1.0, p.l_ce_opt, l_mtu);
    let full = muscle_power(
        &p,
        &e,
        1.0,
        1.0,
        p.l_ce_opt,
        &Contraction { v_ce: 0.0, ..c },
    );
    assert!(x[3] > 0.3 * p.mass * 1.5 * 89.0 * ACTIVATION_MIN.powf(0.6));
    assert!(
        x[3] < 0.3 * (full.heat() + p.mass * 1.5 * 100.0),
        "heat {} J",
        x[3]
    );
}

#[test]
fn whole_body_helpers() {
    let e = EnergyParams::default();
    assert!((basal_power(&e, 72.8) - 1.2 * 72.8).abs() < 1e-12);
    // 8.5 J/(kg·m), the thesis's result, for 72.8 kg over 1.95 m (three steps of 0.65 m).
    let energy = 8.5 * 72.8 * 1.95;
    assert!((energy_per_metre(energy, 72.8, 1.95).unwrap() - 8.5).abs() < 1e-12);
    assert_eq!(energy_per_metre(energy, 72.8, 0.0), None);
    assert_eq!(energy_per_metre(f64::NAN, 72.8, 1.0), None);
    // The mass rule reproduces appendix B where it applies (GMAXI 0.77 kg, SOLEU 0.50 kg).
    assert!((mass_from_fmax(2359.1, 0.142) - 0.77).abs() < 0.005);
    assert!((mass_from_fmax(7238.9, 0.03) - 0.50).abs() < 0.005);
    // QUADLUMB_MID: appendix B's 0.00 kg is replaced by the rule's 0.0043 kg.
    let quadlumb_mid = MuscleParams::from_appendix_f(29.9, 0.0631, 0.0328, 35.0, 7.4, 0.0);
    assert!((energy_mass(&quadlumb_mid) - 0.0043464).abs() < 1e-6);
    assert_eq!(energy_mass(&vastus()), 0.48);
}
