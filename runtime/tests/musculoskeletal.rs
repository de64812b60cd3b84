//! The musculoskeletal ODE on a hand-made planar leg (`musculoskeletal_leg`): state layout and
//! names, isometric initial states, the derivative against an independent assembly, a
//! stimulated run without NaN, quiet standing on a support that does not carry weight, and
//! divergence reported by variable name.

#![allow(clippy::needless_range_loop)]

mod musculoskeletal_leg;

use std::ops::ControlFlow;

use musculoskeletal_leg::{Leg, COORDINATES, LEG_LENGTH, MUSCLES};
use runtime::contact::{anderson::static_height, contact_force, THESIS};
use runtime::integrate::Ode;
use runtime::muscle::{activation_rate, contraction, ACTIVATION_MIN};
use runtime::musculoskeletal::{
    contact_names, contact_sides, initial_fibre_length, initial_state, name_indices, state_names,
    ConstantStimulation, FnStimulation, MusculoskeletalOde, Outputs, Recording, StateLayout,
    Support, SupportSpring,
};
use runtime::simulation::{simulate, Output, Row, Settings, SimulationError};
use runtime::system::System;

/// Solve `M x = b` densely (Gaussian elimination with partial pivoting).
fn dense_solve(m: &[f64], n: usize, b: &[f64]) -> Vec<f64> {
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row = m[i * n..(i + 1) * n].to_vec();
            row.push(b[i]);
            row
        })
        .collect();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        for r in 0..n {
            if r != c {
                let f = a[r][c] / a[c][c];
                for k in c..=n {
                    a[r][k] -= f * a[c][k];
                }
            }
        }
    }
    (0..n).map(|i| a[i][n] / a[i][i]).collect()
}

/// A near-upright standing posture: knee hyperextended by `knee` rad, the hip over the ankle,
/// the foot flat and the soles loaded with the body weight shared by the contact points.
fn standing_q(leg: &Leg, knee: f64) -> Vec<f64> {
    // Ankle under the hip: 0.42 sin h + 0.40 sin(h + k) = 0, by Newton.
    let mut h = 0.0;
    for _ in 0..50 {
        let g = 0.42 * f64::sin(h) + 0.40 * f64::sin(h + knee);
        let dg = 0.42 * f64::cos(h) + 0.40 * f64::cos(h + knee);
        h -= g / dg;
    }
    let mut q = vec![0.0, 0.0, 0.0, h, knee, -(h + knee)];
    let mut p = vec![[0.0; 3]; leg.tree.points.len()];
    leg.point_positions(&q, &mut p);
    let sole = p[8][1].min(p[9][1]);
    let load = leg.total_mass() * 9.81 / 2.0;
    q[1] = -sole + static_height(&THESIS, load).unwrap();
    q
}

#[test]
fn state_layout_and_names() {
    let leg = Leg::new();
    let layout = StateLayout::of(&leg);
    assert_eq!(layout.dim(), 2 * 6 + 2 * 4);
    assert_eq!(layout.q(), 0..6);
    assert_eq!(layout.u(), 6..12);
    assert_eq!(layout.activation(), 12..16);
    assert_eq!(layout.l_ce(), 16..20);
    let names = state_names(&leg);
    assert_eq!(names.len(), layout.dim());
    assert_eq!(names[0], "pelvis_tx");
    assert_eq!(names[6 + 4], "knee_angle_r_u");
    assert_eq!(names[12], "GMAXI_r.activation");
    assert_eq!(names[19], "TIBAN_r.fiber_length");
    assert_eq!(
        name_indices(&leg, &[1, 17, 99]),
        ["pelvis_ty", "VAS_r.fiber_length", "#99"]
    );
    let x: Vec<f64> = (0..layout.dim()).map(|i| i as f64).collect();
    let parts = layout.split(&x);
    assert_eq!(parts.u[0], 6.0);
    assert_eq!(parts.activation, [12.0, 13.0, 14.0, 15.0]);
    assert_eq!(parts.l_ce[3], 19.0);
    assert_eq!(contact_names(&leg), ["heel_r", "toe_r"]);
    assert_eq!(contact_sides(&leg), (vec![0, 1], vec![]));
}

#[test]
fn initial_state_is_in_isometric_equilibrium() {
    let leg = Leg::new();
    let q = standing_q(&leg, 0.1);
    let u = [0.0; 6];
    for a in [0.0, 0.05, 0.5] {
        let init = initial_state(&leg, &q, &u, &[a; 4]).unwrap();
        assert!(init.slack.is_empty(), "{:?}", init.slack);
        let mut ode = MusculoskeletalOde::new(&leg, Box::new(ConstantStimulation(a)));
        let mut dx = vec![0.0; ode.dim()];
        ode.derivative(0.0, &init.x, &mut dx).unwrap();
        let layout = ode.layout();
        for i in 0..4 {
            let p = &leg.muscle_params()[i];
            // No force transient: the CE does not move, and its activation holds.
            let v = dx[layout.l_ce().start + i];
            assert!(
                v.abs() < 1e-9 * p.l_ce_opt,
                "{} at a = {a}: {v}",
                MUSCLES[i]
            );
            assert!(dx[layout.activation().start + i].abs() < 1e-12);
            assert!(ode.outputs().tensions[i] > 0.0, "{}", MUSCLES[i]);
        }
    }
    // Activations below the floor are raised to it; bad input is refused with its place.
    let init = initial_state(&leg, &q, &u, &[0.0; 4]).unwrap();
    assert!(init.x[12..16].iter().all(|&a| a == ACTIVATION_MIN));
    let err = initial_state(&leg, &q, &u, &[0.5; 3]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "initial activation of model `test_leg` has 3 values, expected 4"
    );
    let err = initial_state(&leg, &q, &u, &[0.5, 2.0, 0.5, 0.5]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "initial activation[1] of model `test_leg` is 2; expected an active state from 0 to 1"
    );
    // A slack tendon has no isometric equilibrium: the CE starts where the tendon would be
    // just taut, within 0.5 to 1.5 L_CEopt.
    let p = leg.muscle_params()[1];
    assert_eq!(
        initial_fibre_length(&p, 0.1, 0.9 * p.l_slack),
        (0.5 * p.l_ce_opt, true)
    );
    let taut = p.l_slack + 0.8 * p.l_ce_opt * p.pennation.cos();
    let (l_ce, fallback) = initial_fibre_length(&p, 0.1, taut);
    assert!(
        !fallback && l_ce < 0.8 * p.l_ce_opt && l_ce > 0.45 * p.l_ce_opt,
        "{l_ce}"
    );
}

#[test]
fn derivative_matches_an_independent_assembly() {
    let leg = Leg::new();
    let n = 6;
    let mut q = standing_q(&leg, 0.15);
    // Push the foot into the floor, sliding, and move every joint.
    q[1] -= 0.004;
    let u = [0.3, -0.2, 0.1, 0.5, -0.7, 0.4];
    let mut x = initial_state(&leg, &q, &u, &[0.2, 0.4, 0.6, 0.8])
        .unwrap()
        .x;
    // Move the CE lengths off equilibrium so every muscle term matters.
    for (i, l) in x[16..20].iter_mut().enumerate() {
        *l *= 1.0 + 0.03 * (i as f64 - 1.5);
    }
    let stim = |t: f64, s: &mut [f64]| {
        for (i, v) in s.iter_mut().enumerate() {
            *v = 0.1 * i as f64 + t;
        }
    };
    let mut ode = MusculoskeletalOde::new(&leg, Box::new(FnStimulation(stim)));
    ode.external_tau[3] = 2.5;
    ode.support = Support {
        springs: vec![SupportSpring {
            coordinate: 2,
            target: 0.05,
            stiffness: 300.0,
            damping: 20.0,
        }],
    };
    let t = 0.3;
    let mut dx = vec![0.0; ode.dim()];
    ode.derivative(t, &x, &mut dx).unwrap();

    // Muscles, from the muscle functions directly.
    let mut length = [0.0; 4];
    let mut speed = [0.0; 4];
    leg.muscle_paths(&q, &u, &mut length, &mut speed, &mut []);
    let mut tension = [0.0; 4];
    for i in 0..4 {
        let p = &leg.muscle_params()[i];
        let s = 0.1 * i as f64 + t;
        let c = contraction(p, x[12 + i], x[16 + i], length[i]);
        tension[i] = c.tendon_force;
        assert!(c.tendon_force > 0.0);
        assert_eq!(dx[12 + i], activation_rate(s, x[12 + i]));
        assert_eq!(dx[16 + i], c.v_ce);
    }
    // Contact forces in their force-point slots, from the point kinematics.
    let mut pos = vec![[0.0; 3]; leg.point_names().len()];
    let mut vel = pos.clone();
    leg.point_positions(&q, &mut pos);
    leg.point_velocities(&q, &u, &mut vel);
    let mut point_forces = vec![[0.0; 3]; leg.force_points().len()];
    for (c, &slot) in leg.contact_points().iter().enumerate() {
        let p = leg.force_points()[slot];
        point_forces[slot] = contact_force(pos[p], vel[p], &THESIS);
        assert!(point_forces[slot][1] > 100.0);
        assert_eq!(ode.outputs().contact_forces[c], point_forces[slot]);
    }
    // Generalised forces: passive, support, external.
    let mut tau = [0.0; 6];
    for (j, (k, law)) in leg.passive_moments().iter().enumerate() {
        let m = law.moment(q[*k], u[*k]);
        // The derivative takes all exponentials at once: the same bits as one by one.
        assert_eq!(ode.outputs().passive_moments[j].to_bits(), m.to_bits());
        tau[*k] += m;
    }
    tau[2] += -300.0 * (q[2] - 0.05) - 20.0 * u[2];
    tau[3] += 2.5;
    // The muscles through the moment arms rather than forcing_with_tensions.
    let mut arms = vec![0.0; 4 * n];
    leg.moment_arms(&q, &mut arms);
    let mut f = vec![0.0; n];
    leg.forcing(&q, &u, &tau, &point_forces, &mut f);
    for i in 0..4 {
        for k in 0..n {
            f[k] += arms[i * n + k] * tension[i];
        }
    }
    let mut m = vec![0.0; n * n];
    leg.mass_matrix(&q, &mut m);
    let udot = dense_solve(&m, n, &f);
    for k in 0..n {
        assert_eq!(dx[k], u[k], "q' of {}", COORDINATES[k]);
        let scale = 1.0 + udot[k].abs();
        assert!(
            (dx[n + k] - udot[k]).abs() < 1e-9 * scale,
            "u' of {}: {} vs {}",
            COORDINATES[k],
            dx[n + k],
            udot[k]
        );
    }
    // The vasti's moment arm at the knee is an extensor's (positive, knee extension
    // positive), the soleus's at the ankle a plantarflexor's.
    assert!(arms[n + 4] > 0.02, "{}", arms[n + 4]);
    assert!(arms[2 * n + 5] < -0.02, "{}", arms[2 * n + 5]);
}

#[test]
fn stimulated_leg_stays_finite() {
    // Small constant stimulation of every muscle, pelvis held upright and over the foot, for
    // 1 s: nothing becomes NaN and the state stays bounded.
    let leg = Leg::new();
    let q = standing_q(&leg, 0.1);
    let x0 = initial_state(&leg, &q, &[0.0; 6], &[0.05; 4]).unwrap().x;
    let mut ode = MusculoskeletalOde::new(&leg, Box::new(ConstantStimulation(0.1)));
    ode.support =
        Support::on_coordinates(&leg, &["pelvis_tx", "pelvis_tilt"], &q, 2e4, 1e3).unwrap();
    let mut x = x0.clone();
    let settings = Settings {
        output: Output::Interval(0.01),
        ..Settings::musculoskeletal(1.0)
    };
    let mut rec = Recording::new(&ode);
    let stats = simulate(&mut ode, &mut x, &settings, &mut rec).unwrap();
    assert_eq!(rec.len(), 101);
    assert_eq!(stats.rows, 101);
    assert!(rec.states.iter().all(|v| v.is_finite()));
    assert!(rec.tensions.iter().all(|v| v.is_finite() && *v >= 0.0));
    for i in 0..rec.len() {
        let s = rec.state(i);
        assert!(s[12..16]
            .iter()
            .all(|&a| (ACTIVATION_MIN - 1e-6..=1.0).contains(&a)));
        assert!(s[1] > 0.3 && s[1] < 1.0, "pelvis height {}", s[1]);
    }
    // The activation approaches the stimulation with the time constants of 5.5.
    let last = rec.state(rec.len() - 1);
    assert!(last[12..16].iter().all(|&a| (a - 0.1).abs() < 1e-3));
}

#[test]
fn quiet_standing_on_a_support_that_carries_no_weight() {
    // Zero stimulation; the support holds the pelvis's horizontal position and tilt only, so
    // the weight goes through the leg, locked by the knee's passive moment in slight
    // hyperextension. Once settled, the contact forces carry the body weight.
    let leg = Leg::new();
    let q = standing_q(&leg, 0.12);
    let x0 = initial_state(&leg, &q, &[0.0; 6], &[0.0; 4]).unwrap().x;
    let mut ode = MusculoskeletalOde::new(&leg, Box::new(ConstantStimulation(0.0)));
    ode.support =
        Support::on_coordinates(&leg, &["pelvis_tx", "pelvis_tilt"], &q, 2e4, 2e3).unwrap();
    let weight = leg.total_mass() * 9.81;
    let mut x = x0.clone();
    let settings = Settings {
        output: Output::Interval(0.01),
        ..Settings::musculoskeletal(2.0)
    };
    let mut rec = Recording::new(&ode);
    let mut support_y = 0.0f64;
    simulate(&mut ode, &mut x, &settings, &mut |r: Row<Outputs>| {
        let (t, x, o) = (r.t, r.state, r.outputs);
        rec.push(t, x, o);
        // The support acts on pelvis_tx and pelvis_tilt only: no vertical force.
        support_y = support_y.max(o.support[1].abs());
        ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(support_y, 0.0);
    assert!(rec.states.iter().all(|v| v.is_finite()));
    // Settled over the last half second: vertical contact force within 5 % of body weight.
    let mut worst = 0.0f64;
    for i in 0..rec.len() {
        if rec.times[i] >= 1.5 {
            let fy: f64 = rec.contact(i).iter().map(|f| f[1]).sum();
            worst = worst.max((fy / weight - 1.0).abs());
        }
    }
    assert!(
        worst < 0.05,
        "vertical contact force off body weight by {worst}"
    );
    // Standing, not collapsed: the pelvis stays near its height and the knee locked.
    let end = rec.state(rec.len() - 1);
    assert!(
        (end[1] - q[1]).abs() < 0.02,
        "pelvis height {} vs {}",
        end[1],
        q[1]
    );
    assert!(end[4] > 0.1 && end[4] < 0.3, "knee {}", end[4]);
    assert!(end[1] < LEG_LENGTH);
    // Without the knee lock (knee flexed at the start), the same model collapses: the test
    // can fail.
    let q_bent = standing_q(&leg, -0.3);
    let mut x = initial_state(&leg, &q_bent, &[0.0; 6], &[0.0; 4])
        .unwrap()
        .x;
    ode.support =
        Support::on_coordinates(&leg, &["pelvis_tx", "pelvis_tilt"], &q_bent, 2e4, 2e3).unwrap();
    let mut lowest = f64::INFINITY;
    let _ = simulate(&mut ode, &mut x, &settings, &mut |r: Row<Outputs>| {
        let x = r.state;
        lowest = lowest.min(x[1]);
        ControlFlow::Continue(())
    });
    assert!(lowest < q_bent[1] - 0.1, "bent leg held up: {lowest}");
}

#[test]
fn divergence_names_the_state_variables() {
    // The leg hangs in the air with a knee torque driving it into hyperextension; beyond
    // 0.2 rad the model's knee forcing becomes NaN (an injected fault, standing for an
    // overflow), so the state blows up there.
    let mut leg = Leg::new();
    leg.nan_forcing_above_knee = Some(0.2);
    let q = standing_q(&leg, 0.1);
    let mut x = initial_state(&leg, &q, &[0.0; 6], &[0.0; 4]).unwrap().x;
    x[1] += 0.5;
    let mut ode = MusculoskeletalOde::new(&leg, Box::new(ConstantStimulation(0.0)));
    ode.external_tau[4] = 200.0;
    let mut last = (0.0, 0.0);
    let settings = Settings {
        output: Output::Interval(0.01),
        ..Settings::musculoskeletal(1.0)
    };
    let err = simulate(&mut ode, &mut x, &settings, &mut |r: Row<Outputs>| {
        let (t, x) = (r.t, r.state);
        last = (t, x[4]);
        ControlFlow::Continue(())
    })
    .unwrap_err();
    let SimulationError::Diverged {
        t,
        variables,
        fastest,
        ..
    } = &err
    else {
        panic!("{err}")
    };
    eprintln!("DEBUG t {t} variables {variables:?}");
    // Through the solve, the NaN reaches the coordinates and speeds; the knee is among the
    // fastest-changing ones at the last good state, which is returned, just below the fault.
    assert!(
        variables.contains(&"knee_angle_r_u".to_string()),
        "{variables:?}"
    );
    assert_eq!(fastest.len(), 3);
    assert!(
        fastest.iter().any(|v| v.starts_with("knee_angle_r")),
        "{fastest:?}"
    );
    assert!(*t >= last.0 && *t < 1.0, "{t}");
    assert!(
        last.1 <= 0.2 && x[4] <= 0.2 && x[4] > 0.19,
        "knee {} {}",
        last.1,
        x[4]
    );
    assert!(x.iter().all(|v| v.is_finite()));
    let message = err.to_string();
    assert!(
        message.starts_with("simulation of `test_leg` diverged after t = "),
        "{message}"
    );
    // The message lists eight names and counts the rest. Which variables are non-finite
    // depends on the stage of the failing step that first meets the fault: the activations
    // (decoupled in W) stay finite when it is the last one.
    assert!(variables.len() > 8, "{variables:?}");
    assert!(
        message.contains(&format!(
            " and {} more state variables in the next step; ",
            variables.len() - 8
        )),
        "{message}"
    );
    assert!(
        message.contains("; fastest-changing state variables: "),
        "{message}"
    );
}
