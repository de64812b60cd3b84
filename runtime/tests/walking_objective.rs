//! The walking objective (thesis 6.1 to 6.4) on hand-made motions with known answers: toe-off
//! times, RMS_ang of a constant offset, head acceleration extremes, head excursion of a known
//! rotation, energy per metre of a constant power, the weighted sum, and falls.

use model_ir::tree::{Mat3, IDENTITY};
use runtime::muscle::energy::MusclePower;
use runtime::walking::objective::{evaluate, heel_strikes, rotation_vector, toe_offs};
use runtime::walking::segment_angles::{
    angle_difference, euler_zxy, mirrored, rms_difference, rotation_zxy, SegmentAngles,
    TargetMotion, AXES, SEGMENTS,
};
use runtime::walking::{FallReason, Foot, ObjectiveSettings, Trajectory};

const MASS: f64 = 72.8;
const DT: f64 = 0.002;
const DURATION: f64 = 1.68;
const WEIGHT_FORCE: f64 = 700.0;
const SPEED: f64 = 1.2;

fn threshold() -> f64 {
    0.05 * MASS * 9.81
}

/// `F` before `t0`, 0 after `t1`, linear between: a foot leaving the ground.
fn ramp_down(t: f64, t0: f64, t1: f64) -> f64 {
    WEIGHT_FORCE * ((t1 - t) / (t1 - t0)).clamp(0.0, 1.0)
}

/// Where a ramp from `t0` to `t1` crosses the toe-off threshold.
fn crossing(t0: f64, t1: f64) -> f64 {
    t1 - (t1 - t0) * threshold() / WEIGHT_FORCE
}

/// Three steps: left toe-off in [0.50, 0.52], right in [1.08, 1.10], left in [1.58, 1.60];
/// the right foot lands at 0.1 s (0.4 m, ahead of the left at 0) and at 1.2 s (1.6 m), the
/// left at 0.6 s (1.0 m). Standing still in every other respect, the centre of mass moving
/// forward at 1.2 m/s, the muscles using 200 W of heat and 100 W of work.
fn walk() -> Trajectory {
    let n = (DURATION / DT).round() as usize + 1;
    let mut tr = Trajectory {
        body_mass: MASS,
        basal_power: 1.2 * MASS,
        duration: DURATION,
        ..Default::default()
    };
    // A foot moving from `x0` at `t0` to `x1` at `t1`, at rest before and after.
    let swing = |t: f64, t0: f64, x0: f64, t1: f64, x1: f64| {
        x0 + (x1 - x0) * ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
    };
    for k in 0..n {
        let t = k as f64 * DT;
        let left = if t < 0.6 - 1e-9 {
            ramp_down(t, 0.50, 0.52)
        } else {
            ramp_down(t, 1.58, 1.60)
        };
        let right = if t < 0.1 - 1e-9 {
            0.0
        } else if t < 1.2 - 1e-9 {
            ramp_down(t, 1.08, 1.10)
        } else {
            WEIGHT_FORCE
        };
        let x_right = if t < 1.0 {
            swing(t, 0.0, -0.3, 0.1, 0.4)
        } else {
            swing(t, 1.09, 0.4, 1.2, 1.6)
        };
        let x_left = swing(t, 0.51, 0.0, 0.6, 1.0);
        tr.times.push(t);
        tr.segment_angles.push([[0.0; 3]; 11]);
        tr.head_rotation.push(IDENTITY);
        tr.head_acceleration.push([0.0; 3]);
        tr.pelvis_height.push(0.93);
        tr.com.push([SPEED * t, 0.9, 0.0]);
        tr.foot_force.push([right, left]);
        tr.foot_x.push([x_right, x_left]);
        tr.muscle_power.push(MusclePower {
            activation_maintenance: 150.0,
            shortening_lengthening: 50.0,
            heat_floor: 0.0,
            work: 100.0,
        });
    }
    tr
}

fn zero_target() -> TargetMotion {
    TargetMotion::constant([[0.0; 3]; 11])
}

fn t_end() -> f64 {
    crossing(1.58, 1.60)
}

#[test]
fn toe_offs_at_five_percent_of_body_weight() {
    let tr = walk();
    let left = toe_offs(&tr, Foot::Left, threshold());
    let right = toe_offs(&tr, Foot::Right, threshold());
    assert_eq!(left.len(), 2);
    assert_eq!(right.len(), 1);
    let strikes = |foot| heel_strikes(&tr, foot, threshold());
    assert_eq!(strikes(Foot::Right).len(), 2);
    assert_eq!(strikes(Foot::Left).len(), 1);
    assert!((left[0] - crossing(0.50, 0.52)).abs() < 1e-12, "{left:?}");
    assert!((right[0] - crossing(1.08, 1.10)).abs() < 1e-12);
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    assert_eq!(terms.steps_completed, 3);
    let feet: Vec<Foot> = terms.toe_offs.iter().map(|t| t.0).collect();
    assert_eq!(feet, [Foot::Left, Foot::Right, Foot::Left]);
    assert!((terms.t_end - t_end()).abs() < 1e-12);
    assert!(terms.fall.is_none(), "{:?}", terms.fall);
}

#[test]
fn rms_of_a_constant_offset_is_the_offset() {
    let mut tr = walk();
    let offset = 5f64.to_radians();
    for a in &mut tr.segment_angles {
        *a = [[offset; 3]; 11];
    }
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    assert!((terms.rms_ang_deg.unwrap() - 5.0).abs() < 1e-12);
    assert!((terms.rms_ang_over_motion_deg.unwrap() - 5.0).abs() < 1e-12);
    // One angle of 33 off by 10°: 10/√33 = 1.7408°.
    let mut one = [[0.0; 3]; 11];
    one[4][1] = 10f64.to_radians();
    let r = rms_difference(&one, &[[0.0; 3]; 11]).to_degrees();
    assert!((r - 10.0 / 33f64.sqrt()).abs() < 1e-12);
    // Differences wrap: 179° against −179° is 2° apart.
    let d = angle_difference(179f64.to_radians(), -179f64.to_radians()).to_degrees();
    assert!((d + 2.0).abs() < 1e-9, "{d}");
}

#[test]
fn rms_is_taken_at_the_final_toe_off_against_the_target_end() {
    // The posture drifts linearly, 10°/s on every angle; the target ends at 3°. At the final
    // toe-off the posture is 10·t_end degrees, so RMS_ang = 10·t_end − 3.
    let mut tr = walk();
    for (k, a) in tr.segment_angles.iter_mut().enumerate() {
        *a = [[(10.0 * k as f64 * DT).to_radians(); 3]; 11];
    }
    let target = TargetMotion::new(
        vec![0.0, 1.0],
        vec![[[0.0; 3]; 11], [[3f64.to_radians(); 3]; 11]],
    )
    .unwrap();
    let terms = evaluate(&tr, &target, &ObjectiveSettings::default());
    assert!((terms.rms_ang_deg.unwrap() - (10.0 * t_end() - 3.0)).abs() < 1e-9);
}

#[test]
fn head_acceleration_extremes() {
    let mut tr = walk();
    for a in &mut tr.head_acceleration {
        *a = [0.7, -3.0, 0.2];
    }
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    assert!((terms.rss_head_acceleration.unwrap() - 0.7 * 2f64.sqrt()).abs() < 1e-12);
    // Peaks of +2 and −1 m/s² inside the window, a spike after the final toe-off that does
    // not count: √(2² + 1²) = √5.
    let mut tr = walk();
    let k = |t: f64| (t / DT).round() as usize;
    tr.head_acceleration[k(0.3)][0] = 2.0;
    tr.head_acceleration[k(1.2)][0] = -1.0;
    tr.head_acceleration[k(1.65)][0] = 100.0;
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    assert!((terms.rss_head_acceleration.unwrap() - 5f64.sqrt()).abs() < 1e-12);
    assert_eq!(terms.head_acceleration_max, Some(2.0));
    assert_eq!(terms.head_acceleration_min, Some(-1.0));
}

fn rot_y(angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rot_x(angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

#[test]
fn head_excursion_of_known_rotations() {
    // Turning about the vertical at 0.5 rad/s: the excursion about y is 0.5·t_end rad.
    let mut tr = walk();
    for (k, r) in tr.head_rotation.iter_mut().enumerate() {
        *r = rot_y(0.5 * k as f64 * DT);
    }
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    let ex = terms.head_excursion_deg.unwrap();
    assert!(
        (ex[1] - (0.5 * t_end()).to_degrees()).abs() < 1e-9,
        "{ex:?}"
    );
    assert!(ex[0].abs() < 1e-12 && ex[2].abs() < 1e-12);
    // Nodding about x with amplitude 4°, period 0.4 s (peaks on samples): excursion 8°.
    let mut tr = walk();
    for (k, r) in tr.head_rotation.iter_mut().enumerate() {
        let t = k as f64 * DT;
        *r = rot_x(4f64.to_radians() * (std::f64::consts::TAU * t / 0.4).sin());
    }
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    let ex = terms.head_excursion_deg.unwrap();
    assert!((ex[0] - 8.0).abs() < 1e-9, "{ex:?}");
    assert!((terms.head_angular_displacement_deg.unwrap() - 8.0).abs() < 1e-9);
    // The rotation vector of a known rotation.
    let v = rotation_vector(&rot_y(0.3));
    assert!((v[1] - 0.3).abs() < 1e-15 && v[0] == 0.0 && v[2] == 0.0);
}

#[test]
fn energy_per_metre_of_a_constant_power() {
    // 300 W of muscles and 1.2·72.8 = 87.36 W basal over t_end, the centre of mass moving
    // 1.2 m/s: gross (300 + 87.36)/(72.8·1.2) = 4.43407 J/(kg·m), net 300/87.36 = 3.43407.
    let tr = walk();
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    let gross = terms.energy_gross_per_metre.unwrap();
    let net = terms.energy_net_per_metre.unwrap();
    assert!((gross - 387.36 / 87.36).abs() < 1e-9, "{gross}");
    assert!((net - 300.0 / 87.36).abs() < 1e-9, "{net}");
    assert!((terms.distance - SPEED * t_end()).abs() < 1e-12);
    assert!((terms.energy.work - 100.0 * t_end()).abs() < 1e-9);
    assert!((terms.energy.basal - 87.36 * t_end()).abs() < 1e-9);
}

#[test]
fn weighted_sum_as_printed() {
    // RMS 5°, energy 4.43407 J/(kg·m), head acceleration 0.7 (RSS 0.98995), turning at
    // 0.5 rad/s: J = 1.0·5 + 0.1·4.43407 + 0.02·0.98995 + 0.1·(0.5·t_end in degrees).
    let mut tr = walk();
    for (k, a) in tr.segment_angles.iter_mut().enumerate() {
        *a = [[5f64.to_radians(); 3]; 11];
        tr.head_acceleration[k] = [0.7, 0.0, 0.0];
        tr.head_rotation[k] = rot_y(0.5 * k as f64 * DT);
    }
    let terms = evaluate(&tr, &zero_target(), &ObjectiveSettings::default());
    let expect =
        5.0 + 0.1 * 387.36 / 87.36 + 0.02 * 0.7 * 2f64.sqrt() + 0.1 * (0.5 * t_end()).to_degrees();
    assert!(
        (terms.objective - expect).abs() < 1e-9,
        "{}",
        terms.objective
    );
}

#[test]
fn falls_are_large_finite_penalties() {
    let settings = ObjectiveSettings::default();
    // Pelvis drops below 0.75 of its start (0.6975 m) at 0.8 s.
    let mut tr = walk();
    for (k, h) in tr.pelvis_height.iter_mut().enumerate() {
        if k as f64 * DT >= 0.8 - 1e-9 {
            *h = 0.5;
        }
    }
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert!(matches!(
        terms.fall.as_ref().unwrap().reason,
        FallReason::PelvisLow { .. }
    ));
    // One step (left toe-off 0.519 s) before the fall: J = terms + 2 missing steps + the
    // fall's 500·(1 − 0.8/1.68) + 10 per cm from 0.7905 m down to 0.5 m.
    assert_eq!(terms.steps_completed, 1);
    assert!((terms.fall_penalty - 500.0 * (1.0 - 0.8 / DURATION)).abs() < 1e-9);
    assert_eq!(terms.missing_step_penalty, 200.0);
    assert!((terms.low_pelvis_penalty - 1000.0 * (0.85 * 0.93 - 0.5)).abs() < 1e-9);
    assert!(terms.terms_value <= 200.0);
    let sum = terms.terms_value
        + terms.missing_step_penalty
        + terms.fall_penalty
        + terms.low_pelvis_penalty;
    assert!((terms.objective - sum).abs() < 1e-9);
    // Any walk of three real steps beats it, and so does the same fall 0.4 s later.
    let walked = evaluate(&walk(), &zero_target(), &settings);
    assert!(walked.objective < terms.objective);
    // A NaN state at 0.9 s: the samples before it count, the objective stays finite.
    let mut tr = walk();
    let k = (0.9 / DT).round() as usize;
    tr.segment_angles[k][3][0] = f64::NAN;
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert!(matches!(
        terms.fall.as_ref().unwrap().reason,
        FallReason::NonFinite(_)
    ));
    assert!(terms.objective.is_finite() && terms.objective > walked.objective);
    // A simulation that stopped early.
    let mut tr = walk();
    let keep = (1.2 / DT).round() as usize + 1;
    tr.times.truncate(keep);
    tr.segment_angles.truncate(keep);
    tr.head_rotation.truncate(keep);
    tr.head_acceleration.truncate(keep);
    tr.pelvis_height.truncate(keep);
    tr.com.truncate(keep);
    tr.foot_force.truncate(keep);
    tr.foot_x.truncate(keep);
    tr.muscle_power.truncate(keep);
    tr.stopped = Some("diverged after t = 1.2 s".to_string());
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert!(matches!(
        terms.fall.as_ref().unwrap().reason,
        FallReason::Diverged(_)
    ));
    assert!((terms.fall_penalty - 500.0 * (1.0 - 1.2 / DURATION)).abs() < 1e-9);
    assert!(terms.objective.is_finite());
    // Standing still: no energy per metre, a penalty rather than a division by zero.
    let mut tr = walk();
    for c in &mut tr.com {
        c[0] = 0.0;
    }
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert_eq!(terms.energy_gross_per_metre, None);
    assert!(matches!(
        terms.fall.as_ref().unwrap().reason,
        FallReason::NoProgress { .. }
    ));
    // No progress costs the whole fall penalty, and the missing energy term the cap.
    assert_eq!(terms.fall_penalty, 500.0);
    assert_eq!(terms.terms_value, 200.0);
    assert!(terms.objective.is_finite());
    // No samples at all: the cap, three missing steps and the fall at 0.
    let terms = evaluate(&Trajectory::default(), &zero_target(), &settings);
    assert_eq!(terms.objective, 1000.0);
    // A left foot that never leaves the ground: no step completed, the window is the whole
    // run, and walking forward it is not a fall.
    let mut tr = walk();
    for f in &mut tr.foot_force {
        f[1] = WEIGHT_FORCE;
    }
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert_eq!(terms.steps_completed, 0);
    assert!((terms.t_end - DURATION).abs() < 1e-12);
    assert!(terms.fall.is_none());
    assert_eq!(terms.missing_step_penalty, 300.0);
}

/// Force of `WEIGHT_FORCE` on the right foot from `t0` to `t1` (a touch).
fn touch_right(tr: &mut Trajectory, t0: f64, t1: f64) {
    for (k, f) in tr.foot_force.iter_mut().enumerate() {
        let t = k as f64 * DT;
        if t >= t0 - 1e-9 && t <= t1 + 1e-9 {
            f[0] = WEIGHT_FORCE;
        }
    }
}

#[test]
fn a_step_needs_the_swing_foot_ahead_and_loaded_and_a_minimum_time() {
    let settings = ObjectiveSettings::default();
    let base = evaluate(&walk(), &zero_target(), &settings);
    assert_eq!(base.steps_completed, 3);
    assert_eq!(base.missing_step_penalty, 0.0);
    assert_eq!(base.low_pelvis_penalty, 0.0);

    // The loophole an optimiser found: the swing foot chattering behind the stance foot (the
    // right foot touching at −0.3 m while the left is at 0) and the left foot lifting briefly
    // meanwhile. Neither the touch (behind) nor the left's short lift (0.04 s after the start,
    // under the 0.3 s minimum) is a step; the three steps are the same as without them.
    let mut tr = walk();
    for k in 0..tr.len() {
        let t = k as f64 * DT;
        tr.foot_x[k][0] = if t < 0.08 { -0.3 } else { tr.foot_x[k][0] };
        if (0.02..=0.04).contains(&t) {
            tr.foot_force[k][0] = WEIGHT_FORCE;
        }
        if (0.03..=0.05).contains(&t) {
            tr.foot_force[k][1] = 0.0;
        }
    }
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert_eq!(terms.toe_offs, base.toe_offs);
    assert!((terms.t_end - t_end()).abs() < 1e-12);

    // A swing foot landing behind the stance foot does not make the step: the right foot
    // comes down at −0.3 m and stays there until 1.0 s, so the left toe-off at 0.51 s ends no
    // step; the first step is the left toe-off at 1.599 s after the right lands ahead at 1.2 s.
    let mut tr = walk();
    for k in 0..tr.len() {
        if (k as f64 * DT) < 1.0 {
            tr.foot_x[k][0] = -0.3;
        }
    }
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert_eq!(terms.toe_offs, [(Foot::Left, t_end())]);
    assert_eq!(terms.missing_step_penalty, 200.0);

    // A stance foot lifting while the swing foot is in the air (a hop) is no step, and the
    // step ends at the next toe-off made with the swing foot loaded: the right foot lands at
    // 0.6 s instead of 0.1 s, the left (at 0 m) lifts at 0.51 s (no step) and again at 0.77 s.
    let mut tr = walk();
    for k in 0..tr.len() {
        let t = k as f64 * DT;
        if t < 0.6 - 1e-9 {
            tr.foot_force[k][0] = 0.0;
        }
        if (0.6 - 1e-9..0.7).contains(&t) {
            tr.foot_force[k][1] = WEIGHT_FORCE;
        }
        if (0.7 - 1e-9..0.8).contains(&t) {
            tr.foot_force[k][1] = ramp_down(t, 0.76, 0.78);
        }
        if t < 0.8 {
            tr.foot_x[k][1] = 0.0;
        }
    }
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert_eq!(terms.toe_offs[0].0, Foot::Left);
    assert!(
        (terms.toe_offs[0].1 - crossing(0.76, 0.78)).abs() < 1e-12,
        "{:?}",
        terms.toe_offs
    );

    // Too quick: with a minimum step time of 0.55 s the left toe-off at 0.519 s is too early,
    // so the first step is the left's next toe-off (1.599 s, the right foot loaded again),
    // and the right toe-off at 1.099 s between them ends nothing.
    let mut quick = settings;
    quick.step_rule.min_step_time = 0.55;
    let terms = evaluate(&walk(), &zero_target(), &quick);
    assert_eq!(terms.toe_offs, [(Foot::Left, t_end())]);

    // Missing trajectory positions of the feet are an error of the trajectory, not a walk.
    let mut tr = walk();
    tr.foot_x.clear();
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert!(matches!(
        terms.fall.as_ref().unwrap().reason,
        FallReason::NonFinite(_)
    ));
    // The right foot touching down again between its toe-off (1.09 s) and its landing ahead
    // changes nothing.
    let mut tr = walk();
    touch_right(&mut tr, 1.14, 1.15);
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert_eq!(terms.steps_completed, 3);
}

#[test]
fn a_low_pelvis_is_penalised_per_centimetre() {
    // The pelvis sinks to 0.75 m after the third step (the window ends at 1.599 s): not a
    // fall (0.6975 m), but 0.85 · 0.93 − 0.75 = 4.05 cm below the low-pelvis height, 40.5.
    let settings = ObjectiveSettings::default();
    let base = evaluate(&walk(), &zero_target(), &settings);
    let mut tr = walk();
    for (k, h) in tr.pelvis_height.iter_mut().enumerate() {
        if k as f64 * DT > 1.62 {
            *h = 0.75;
        }
    }
    let terms = evaluate(&tr, &zero_target(), &settings);
    assert!(terms.fall.is_none());
    assert_eq!(terms.t_end, base.t_end);
    assert!((terms.min_pelvis_height - 0.75).abs() < 1e-15);
    assert!(
        (terms.low_pelvis_penalty - 40.5).abs() < 1e-9,
        "{}",
        terms.low_pelvis_penalty
    );
    assert!((terms.objective - base.objective - 40.5).abs() < 1e-9);
}

#[test]
fn euler_zxy_round_trip_and_mirror() {
    let mut seed = 7u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..200 {
        let a = [3.0 * next(), 1.5 * next(), 3.0 * next()];
        let back = euler_zxy(&rotation_zxy(a));
        for k in 0..3 {
            assert!((back[k] - a[k]).abs() < 1e-12, "{a:?} -> {back:?}");
        }
        // Rz·Rx·Ry by explicit products.
        let (sa, ca) = a[0].sin_cos();
        let rz = [[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]];
        let m = mul(&mul(&rz, &rot_x(a[1])), &rot_y(a[2]));
        let r = rotation_zxy(a);
        for i in 0..3 {
            for j in 0..3 {
                assert!((m[i][j] - r[i][j]).abs() < 1e-14);
            }
        }
    }
    // Mirroring twice is the identity; the pelvis keeps its z angle, loses x and y.
    let mut angles: SegmentAngles = [[0.0; 3]; 11];
    for (s, a) in angles.iter_mut().enumerate() {
        *a = [0.1 * s as f64, 0.2, -0.3 * s as f64];
    }
    assert_eq!(mirrored(&mirrored(&angles)), angles);
    let m = mirrored(&angles);
    let pelvis = SEGMENTS.iter().position(|s| *s == "pelvis").unwrap();
    let thigh_r = SEGMENTS.iter().position(|s| *s == "thigh_r").unwrap();
    let thigh_l = SEGMENTS.iter().position(|s| *s == "thigh_l").unwrap();
    assert_eq!(m[pelvis], [angles[pelvis][0], -0.2, -angles[pelvis][2]]);
    assert_eq!(m[thigh_r], [angles[thigh_l][0], -0.2, -angles[thigh_l][2]]);
}

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn header() -> String {
    let mut cols = vec!["phase".to_string()];
    for s in SEGMENTS {
        for a in AXES {
            cols.push(format!("{s}_{a}"));
        }
    }
    cols.join(",")
}

#[test]
fn target_motion_from_csv() {
    let row = |phase: f64, deg: f64| {
        let mut cells = vec![phase.to_string()];
        cells.extend(std::iter::repeat_n(deg.to_string(), 33));
        cells.join(",")
    };
    let text = format!(
        "# a target\n{}\n{}\n{}\n",
        header(),
        row(0.0, 0.0),
        row(1.0, 10.0)
    );
    let target = TargetMotion::parse_csv(&text, "target.csv").unwrap();
    assert_eq!(target.len(), 2);
    assert!((target.at(0.25)[6][2] - 2.5f64.to_radians()).abs() < 1e-15);
    assert_eq!(target.at(2.0), target.at(1.0));
    // Errors name the file, the line and the column.
    let bad = text.replace(&row(1.0, 10.0), &row(1.0, 10.0).replacen("10", "ten", 1));
    let e = TargetMotion::parse_csv(&bad, "target.csv").unwrap_err();
    assert_eq!(e.place, "target.csv:4:2", "{e}");
    assert!(e.message.contains("`ten`"), "{e}");
    let missing = text.replace(",forefoot_l_y", "");
    let e = TargetMotion::parse_csv(&missing, "target.csv").unwrap_err();
    assert!(e.to_string().contains("forefoot_l_y"), "{e}");
    let unknown = text.replace("thorax_z", "thorax_w");
    let e = TargetMotion::parse_csv(&unknown, "target.csv").unwrap_err();
    assert!(e.to_string().contains("target.csv:2:2"), "{e}");
    let e = TargetMotion::parse_csv("", "empty.csv").unwrap_err();
    assert_eq!(e.place, "empty.csv");
    let backwards = format!("{}\n{}\n{}\n", header(), row(0.5, 0.0), row(0.2, 1.0));
    assert!(TargetMotion::parse_csv(&backwards, "t.csv").is_err());
}

#[test]
fn the_motion_weight_adds_rms_over_the_motion_and_the_final_errors_are_per_angle() {
    // Every angle drifts at 10°/s against a zero target, except the left shank's x, which is
    // held at −7°: RMS over the motion and at the end both known, and the errors angle by angle.
    let mut tr = walk();
    for (k, a) in tr.segment_angles.iter_mut().enumerate() {
        let t = k as f64 * DT;
        *a = [[(10.0 * t).to_radians(); 3]; 11];
        a[6][1] = (-7f64).to_radians();
    }
    let thesis = ObjectiveSettings::default();
    let base = evaluate(&tr, &zero_target(), &thesis);
    let errors = base.final_angle_error_deg.unwrap();
    let end = 10.0 * t_end();
    for (s, seg) in errors.iter().enumerate() {
        for (j, e) in seg.iter().enumerate() {
            let expected = if (s, j) == (6, 1) { -7.0 } else { end };
            assert!(
                (e - expected).abs() < 1e-9,
                "{}_{}: {e} against {expected}",
                SEGMENTS[s],
                AXES[j]
            );
        }
    }
    let sq: f64 = errors.iter().flatten().map(|e| e * e).sum();
    assert!((base.rms_ang_deg.unwrap() - (sq / 33.0).sqrt()).abs() < 1e-9);
    // With the weight 0 (the thesis), J does not contain the motion's RMS; with 2.5, it adds
    // exactly 2.5 times it.
    let mut tracking = thesis;
    tracking.weights.rms_ang_motion = 2.5;
    let with = evaluate(&tr, &zero_target(), &tracking);
    let motion = base.rms_ang_over_motion_deg.unwrap();
    assert!(motion > 1.0);
    assert_eq!(with.rms_ang_over_motion_deg, base.rms_ang_over_motion_deg);
    assert!(
        (with.terms_value - base.terms_value - 2.5 * motion).abs() < 1e-9,
        "{} {} {motion}",
        with.terms_value,
        base.terms_value
    );
    assert!((with.objective - base.objective - 2.5 * motion).abs() < 1e-9);
}
