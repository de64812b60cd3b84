//! Muscle paths of every generated model with muscles: lengths against an independent
//! computation from the recursive forward kinematics, moment arms (the generalised force of a
//! unit tension, from the generated forcing) against finite differences of length, lengthening
//! speeds against moment arms, via points switching exactly at their range limits, the
//! segments' lines of action against the path points, and the accelerations along those lines
//! against the self-contained forcing, the staged derivative functions (`kinematics`,
//! `accelerations_from_kinematics`) against the self-contained ones, and the Jacobian probes'
//! `muscle_speeds_from_basis` and `contact_velocities_from_basis` against `kinematics`.

use integration_tests::{random_state, relative_difference, workspace_root};
use model_ir::elements::ForceElements;
use model_ir::tree::Tree;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use runtime::rbd::{self, RbdWorkspace};
use runtime::solve::{ltdl_factor, ltdl_solve};
use runtime::system::System;

/// The backward error of accelerations `udot` for `M·udot = forcing`: the largest residual
/// component relative to `|M|·|udot| + |forcing|` in that row. A backward-stable solve keeps
/// it near the rounding unit whatever `M`'s conditioning, where the forward error does not:
/// at the random states the foot coordinates' inertia is 0.003 kg·m² beside the pelvis's 72.8
/// kg, and with tensions up to 2000 N two solves that round differently (the generated
/// unrolled LᵀDL with fused multiply-adds, `ltdl_solve` without) give accelerations of 3.7e7
/// rad/s² that differ in the tenth digit.
fn backward_error(m: &[f64], udot: &[f64], forcing: &[f64]) -> f64 {
    let n = udot.len();
    (0..n)
        .map(|i| {
            let row = &m[i * n..(i + 1) * n];
            let r: f64 = row.iter().zip(udot).map(|(a, x)| a * x).sum::<f64>() - forcing[i];
            let scale: f64 = row
                .iter()
                .zip(udot)
                .map(|(a, x)| (a * x).abs())
                .sum::<f64>()
                + forcing[i].abs();
            if scale > 0.0 {
                r.abs() / scale
            } else {
                r.abs()
            }
        })
        .fold(0.0, f64::max)
}

fn muscle_systems() -> Vec<(&'static dyn System, Tree, ForceElements)> {
    generated::systems()
        .iter()
        .filter(|s| !s.muscle_names().is_empty())
        .map(|&s| {
            let model = modelc::model::load(&workspace_root().join(s.source_file()))
                .unwrap_or_else(|d| panic!("{d}"));
            let tree = model.tree();
            let elements = model.force_elements(&tree);
            (s, tree, elements)
        })
        .collect()
}

/// Path lengths from the recursive forward kinematics and the active points (no symbolic code).
fn reference_lengths(
    tree: &Tree,
    elements: &ForceElements,
    ws: &mut RbdWorkspace,
    q: &[f64],
) -> Vec<f64> {
    rbd::forward_kinematics(tree, ws, q);
    elements
        .muscles
        .iter()
        .map(|m| {
            let points: Vec<[f64; 3]> = m
                .active_points(q)
                .map(|i| {
                    let p = &m.points[i];
                    let pose = ws.link_pose(p.link);
                    [0, 1, 2].map(|r| {
                        pose.origin[r]
                            + (0..3)
                                .map(|c| pose.rotation[r][c] * p.position[c])
                                .sum::<f64>()
                    })
                })
                .collect();
            points
                .windows(2)
                .map(|w| ((0..3).map(|c| (w[1][c] - w[0][c]).powi(2)).sum::<f64>()).sqrt())
                .sum()
        })
        .collect()
}

/// Whether moving coordinate `k` by ±h from `q` would cross any via point's range limit.
fn crosses_a_limit(elements: &ForceElements, q: &[f64], k: usize, h: f64) -> bool {
    elements
        .muscles
        .iter()
        .flat_map(|m| &m.points)
        .filter_map(|p| p.active_when)
        .any(|r| {
            r.coordinate == k
                && [r.min, r.max]
                    .iter()
                    .any(|&lim| (q[k] - lim).abs() <= 2.0 * h)
        })
}

#[test]
fn there_is_a_model_with_muscles() {
    assert!(!muscle_systems().is_empty());
}

#[test]
fn lengths_equal_the_recursive_forward_kinematics() {
    for (sys, tree, elements) in muscle_systems() {
        let mut ws = RbdWorkspace::new(&tree);
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let n_m = sys.muscle_names().len();
        let (mut length, mut speed) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
        for _ in 0..50 {
            let (q, u) = random_state(&tree, &mut rng);
            sys.muscle_paths(&q, &u, &mut length, &mut speed, &mut lines);
            let reference = reference_lengths(&tree, &elements, &mut ws, &q);
            assert!(
                relative_difference(&length, &reference) < 1e-12,
                "{}: lengths",
                sys.name()
            );
        }
    }
}

#[test]
fn moment_arms_equal_minus_the_length_derivative() {
    for (sys, tree, elements) in muscle_systems() {
        let n = sys.n_q();
        let n_m = sys.muscle_names().len();
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let mut arms = vec![0.0; n_m * n];
        let (mut lp, mut lm, mut speed) = (vec![0.0; n_m], vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
        let h = 1e-6;
        let mut worst = 0.0f64;
        for _ in 0..30 {
            let (q, _) = random_state(&tree, &mut rng);
            sys.moment_arms(&q, &mut arms);
            for k in 0..n {
                if crosses_a_limit(&elements, &q, k, h) {
                    continue;
                }
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                sys.muscle_paths(&qp, &vec![0.0; n], &mut lp, &mut speed, &mut lines);
                sys.muscle_paths(&qm, &vec![0.0; n], &mut lm, &mut speed, &mut lines);
                for m in 0..n_m {
                    let fd = -(lp[m] - lm[m]) / (2.0 * h);
                    let d = (fd - arms[m * n + k]).abs();
                    worst = worst.max(d);
                    assert!(
                        d <= 1e-6,
                        "{}: moment arm of {} about {}: {} vs finite difference {fd}",
                        sys.name(),
                        sys.muscle_names()[m],
                        sys.coordinate_names()[k],
                        arms[m * n + k]
                    );
                }
            }
        }
        eprintln!("{:<12} worst moment-arm difference {worst:e} m", sys.name());
    }
}

#[test]
fn lengthening_speed_is_the_moment_arms_times_the_speeds() {
    for (sys, tree, _) in muscle_systems() {
        let n = sys.n_q();
        let n_m = sys.muscle_names().len();
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let mut arms = vec![0.0; n_m * n];
        let (mut length, mut speed) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
        for _ in 0..30 {
            let (q, u) = random_state(&tree, &mut rng);
            sys.moment_arms(&q, &mut arms);
            sys.muscle_paths(&q, &u, &mut length, &mut speed, &mut lines);
            let expected: Vec<f64> = (0..n_m)
                .map(|m| -(0..n).map(|k| arms[m * n + k] * u[k]).sum::<f64>())
                .collect();
            assert!(
                relative_difference(&speed, &expected) < 1e-12,
                "{}: speeds",
                sys.name()
            );
        }
    }
}

#[test]
fn via_points_switch_exactly_at_their_range_limits() {
    let mut checked = 0;
    for (sys, tree, elements) in muscle_systems() {
        let n = sys.n_q();
        let n_m = sys.muscle_names().len();
        let mut ws = RbdWorkspace::new(&tree);
        let (mut length, mut speed) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
        for (m, muscle) in elements.muscles.iter().enumerate() {
            for p in &muscle.points {
                let Some(range) = p.active_when else { continue };
                for (limit, outward) in [(range.min, -1.0), (range.max, 1.0)] {
                    let mut q = vec![0.0; n];
                    // At the limit the point is active; a hair beyond, it is not.
                    q[range.coordinate] = limit;
                    assert!(range.contains(&q));
                    sys.muscle_paths(&q, &vec![0.0; n], &mut length, &mut speed, &mut lines);
                    let inside = length[m];
                    assert!(
                        (inside - reference_lengths(&tree, &elements, &mut ws, &q)[m]).abs()
                            < 1e-12
                    );
                    q[range.coordinate] = limit + outward * 1e-12;
                    assert!(!range.contains(&q));
                    sys.muscle_paths(&q, &vec![0.0; n], &mut length, &mut speed, &mut lines);
                    let outside = length[m];
                    assert!(
                        (outside - reference_lengths(&tree, &elements, &mut ws, &q)[m]).abs()
                            < 1e-12
                    );
                    // A via point off the straight line makes the path longer while active.
                    assert!(inside >= outside - 1e-9, "{}: {}", sys.name(), muscle.name);
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 0, "no conditional via point in any model");
}

/// The possible path segments of `elements` in the generated models' order (muscle by muscle,
/// then by first and last point): points `i < j` of one muscle on two different links with only
/// conditional via points between them. (muscle, i, j).
fn possible_segments(elements: &ForceElements) -> Vec<(usize, usize, usize)> {
    let mut out = Vec::new();
    for (m, muscle) in elements.muscles.iter().enumerate() {
        let points = &muscle.points;
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                let between_conditional = points[i + 1..j].iter().all(|p| p.active_when.is_some());
                if between_conditional && points[i].link != points[j].link {
                    out.push((m, i, j));
                }
            }
        }
    }
    out
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[test]
fn lines_are_the_unit_directions_of_the_active_segments_and_their_moments() {
    let mut active_segments = 0;
    for (sys, tree, elements) in muscle_systems() {
        let segments = possible_segments(&elements);
        assert_eq!(sys.muscle_segments(), segments.len(), "{}", sys.name());
        let n_m = sys.muscle_names().len();
        let mut ws = RbdWorkspace::new(&tree);
        let mut rng = ChaCha8Rng::seed_from_u64(24);
        let (mut length, mut speed) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[f64::NAN; 6]; segments.len()];
        for _ in 0..30 {
            let (q, u) = random_state(&tree, &mut rng);
            sys.muscle_paths(&q, &u, &mut length, &mut speed, &mut lines);
            rbd::forward_kinematics(&tree, &mut ws, &q);
            for (s, &(m, i, j)) in segments.iter().enumerate() {
                let muscle = &elements.muscles[m];
                let ground = |k: usize| {
                    let p = &muscle.points[k];
                    let pose = ws.link_pose(p.link);
                    [0, 1, 2].map(|r| {
                        pose.origin[r]
                            + (0..3)
                                .map(|c| pose.rotation[r][c] * p.position[c])
                                .sum::<f64>()
                    })
                };
                // Part of the path: i and j are consecutive active points.
                let active: Vec<usize> = muscle.active_points(&q).collect();
                let on_path = active.windows(2).any(|w| w == [i, j]);
                let line = lines[s];
                let (force, moment) = ([line[0], line[1], line[2]], [line[3], line[4], line[5]]);
                if !on_path {
                    assert_eq!(line, [0.0; 6], "{}: inactive segment {s}", sys.name());
                    continue;
                }
                active_segments += 1;
                let (pi, pj) = (ground(i), ground(j));
                let d = [0, 1, 2].map(|c| pj[c] - pi[c]);
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let e = d.map(|c| c / l);
                let norm = (force[0].powi(2) + force[1].powi(2) + force[2].powi(2)).sqrt();
                assert!((norm - 1.0).abs() < 1e-12, "{}: |e| = {norm}", sys.name());
                assert!(relative_difference(&force, &e) < 1e-12, "{}: e", sys.name());
                let f_dot_m: f64 = (0..3).map(|c| force[c] * moment[c]).sum();
                assert!(f_dot_m.abs() < 1e-12, "{}: e · (p × e)", sys.name());
                // The moment about the origin is the same from either end of the segment.
                for p in [pi, pj] {
                    assert!(
                        relative_difference(&moment, &cross(p, e)) < 1e-12,
                        "{}: segment {s}: moment {moment:?} vs p × e {:?}",
                        sys.name(),
                        cross(p, e)
                    );
                }
            }
        }
    }
    assert!(active_segments > 0);
}

#[test]
fn accelerations_along_the_lines_equal_the_self_contained_forcing_solved() {
    for (sys, tree, _) in muscle_systems() {
        let n = sys.n_q();
        let n_m = sys.muscle_names().len();
        let n_force = sys.force_points().len();
        let parents = sys.coordinate_parents();
        let mut rng = ChaCha8Rng::seed_from_u64(25);
        let (mut length, mut speed) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
        let no_lines = vec![[0.0; 6]; sys.muscle_segments()];
        let no_tensions = vec![0.0; n_m];
        let mut m = vec![0.0; n * n];
        let (mut udot, mut reference, mut unloaded) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut worst = 0.0f64;
        for trial in 0..50 {
            let (q, u) = random_state(&tree, &mut rng);
            let tau: Vec<f64> = (0..n).map(|_| rng.gen_range(-10.0..10.0)).collect();
            let forces: Vec<[f64; 3]> = (0..n_force)
                .map(|_| [0, 1, 2].map(|_| rng.gen_range(-100.0..100.0)))
                .collect();
            let tensions: Vec<f64> = (0..n_m)
                .map(|i| {
                    if (i + trial) % 7 == 0 {
                        0.0
                    } else {
                        rng.gen_range(0.0..2000.0)
                    }
                })
                .collect();
            sys.muscle_paths(&q, &u, &mut length, &mut speed, &mut lines);
            sys.accelerations(&q, &u, &tau, &forces, &tensions, &lines, &mut udot);
            sys.mass_matrix(&q, &mut m);
            sys.forcing_with_tensions(&q, &u, &tau, &forces, &tensions, &mut reference);
            let d = backward_error(&m, &udot, &reference);
            worst = worst.max(d);
            assert!(
                d <= 1e-12,
                "{}: accelerations' backward error {d:e}",
                sys.name()
            );
            ltdl_factor(&mut m, n, parents).unwrap();
            ltdl_solve(&m, n, parents, &mut reference);
            let d = relative_difference(&udot, &reference);
            assert!(d <= 1e-8, "{}: accelerations differ by {d:e}", sys.name());

            // The tensions act through the lines alone: without lines, no muscle force.
            sys.accelerations(&q, &u, &tau, &forces, &tensions, &no_lines, &mut udot);
            sys.accelerations(&q, &u, &tau, &forces, &no_tensions, &lines, &mut unloaded);
            assert!(relative_difference(&udot, &unloaded) <= 1e-12);
        }
        eprintln!("{:<12} worst backward error {worst:e}", sys.name());
    }
}

#[test]
fn the_passive_ode_applies_its_tensions_along_the_lines_at_each_state() {
    use runtime::dynamics::{Data, PassiveOde};
    use runtime::integrate::Ode;
    for (sys, tree, _) in muscle_systems() {
        let n = sys.n_q();
        let parents = sys.coordinate_parents();
        let mut rng = ChaCha8Rng::seed_from_u64(26);
        let mut data = Data::new(sys);
        for t in data.tensions.iter_mut() {
            *t = rng.gen_range(0.0..1000.0);
        }
        let tensions = data.tensions.clone();
        let (tau, forces) = (data.tau.clone(), data.point_forces.clone());
        let mut ode = PassiveOde::new(sys, &mut data);
        let mut m = vec![0.0; n * n];
        let mut reference = vec![0.0; n];
        let mut dx = vec![0.0; 2 * n];
        for _ in 0..10 {
            let (q, u) = random_state(&tree, &mut rng);
            let x: Vec<f64> = q.iter().chain(&u).copied().collect();
            ode.derivative(0.0, &x, &mut dx).unwrap();
            sys.mass_matrix(&q, &mut m);
            sys.forcing_with_tensions(&q, &u, &tau, &forces, &tensions, &mut reference);
            let d = backward_error(&m, &dx[n..], &reference);
            assert!(
                d <= 1e-12,
                "{}: accelerations' backward error {d:e}",
                sys.name()
            );
            ltdl_factor(&mut m, n, parents).unwrap();
            ltdl_solve(&m, n, parents, &mut reference);
            let d = relative_difference(&dx[n..], &reference);
            assert!(d <= 1e-8, "{}: accelerations differ by {d:e}", sys.name());
        }
    }
}

#[test]
fn the_staged_derivative_kinematics_agree_with_the_separate_functions() {
    // `kinematics` computes paths and contacts in one pass and stores what
    // `accelerations_from_kinematics` reuses: its contacts must equal the self-contained
    // `contact_kinematics`, and the accelerations from its stored values the forcing solved.
    for (sys, tree, _) in muscle_systems() {
        let n = sys.n_q();
        let (n_m, n_c) = (sys.muscle_names().len(), sys.contact_points().len());
        let parents = sys.coordinate_parents();
        let mut rng = ChaCha8Rng::seed_from_u64(27);
        let (mut length, mut speed) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
        let (mut positions, mut velocities) = (vec![[0.0; 3]; n_c], vec![[0.0; 3]; n_c]);
        let (mut p_ref, mut v_ref) = (vec![[0.0; 3]; n_c], vec![[0.0; 3]; n_c]);
        let mut shared = vec![0.0; sys.n_shared()];
        let mut m = vec![0.0; n * n];
        let (mut udot, mut reference) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..20 {
            let (q, u) = random_state(&tree, &mut rng);
            let tau: Vec<f64> = (0..n).map(|_| rng.gen_range(-10.0..10.0)).collect();
            let forces: Vec<[f64; 3]> = (0..sys.force_points().len())
                .map(|_| [0, 1, 2].map(|_| rng.gen_range(-100.0..100.0)))
                .collect();
            let tensions: Vec<f64> = (0..n_m).map(|_| rng.gen_range(0.0..2000.0)).collect();
            sys.kinematics(
                &q,
                &u,
                &mut length,
                &mut speed,
                &mut lines,
                &mut positions,
                &mut velocities,
                &mut shared,
            );
            sys.contact_kinematics(&q, &u, &mut p_ref, &mut v_ref);
            let flat = |v: &[[f64; 3]]| v.iter().flatten().copied().collect::<Vec<f64>>();
            assert!(relative_difference(&flat(&positions), &flat(&p_ref)) <= 1e-14);
            assert!(relative_difference(&flat(&velocities), &flat(&v_ref)) <= 1e-14);
            sys.accelerations_from_kinematics(
                &shared, &q, &u, &tau, &forces, &tensions, &lines, &mut udot,
            );
            sys.mass_matrix(&q, &mut m);
            sys.forcing_with_tensions(&q, &u, &tau, &forces, &tensions, &mut reference);
            assert!(udot.iter().all(|v| v.is_finite()), "{}", sys.name());
            let d = backward_error(&m, &udot, &reference);
            assert!(
                d <= 1e-12,
                "{}: staged accelerations' backward error {d:e}",
                sys.name()
            );
            ltdl_factor(&mut m, n, parents).unwrap();
            ltdl_solve(&m, n, parents, &mut reference);
            let d = relative_difference(&udot, &reference);
            assert!(
                d <= 1e-8,
                "{}: staged accelerations differ by {d:e}",
                sys.name()
            );
            // Stale shared values are used as given (the contract says so): zeros change the
            // result (or make it non-finite) wherever the stage shares work.
            if !shared.is_empty() {
                let zeros = vec![0.0; shared.len()];
                sys.accelerations_from_kinematics(
                    &zeros, &q, &u, &tau, &forces, &tensions, &lines, &mut udot,
                );
                let changed = udot.iter().any(|v| !v.is_finite())
                    || relative_difference(&udot, &reference) > 1e-6;
                assert!(changed, "{}: the shared values are not used", sys.name());
            }
        }
    }
}

#[test]
fn velocities_from_the_basis_are_the_kinematics_bit_for_bit() {
    // The Jacobian's probes: one `velocity_basis` at `q`, then `muscle_speeds_from_basis` and
    // `contact_velocities_from_basis` for several `u` (unit speeds and random ones) must give
    // the muscle speeds and contact velocities that `kinematics` gives at `(q, u)`, to the
    // bit; a basis from another `q` must not.
    for (sys, tree, _) in muscle_systems() {
        let n = sys.n_q();
        let (n_m, n_c) = (sys.muscle_names().len(), sys.contact_points().len());
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let (mut length, mut speed) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
        let (mut positions, mut velocities) = (vec![[0.0; 3]; n_c], vec![[0.0; 3]; n_c]);
        let mut shared = vec![0.0; sys.n_shared()];
        let n_basis = sys
            .n_velocity_basis()
            .unwrap_or_else(|| panic!("{}: generated models have a velocity basis", sys.name()));
        let mut basis = vec![0.0; n_basis];
        let (mut probe_speed, mut probe_velocities) = (vec![0.0; n_m], vec![[0.0; 3]; n_c]);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let flat = |v: &[[f64; 3]]| v.iter().flatten().copied().collect::<Vec<f64>>();
        for trial in 0..10 {
            let (q, random_u) = random_state(&tree, &mut rng);
            sys.velocity_basis(&q, &mut basis);
            for k in 0..=n {
                let u: Vec<f64> = if k < n {
                    (0..n).map(|j| if j == k { 1.0 } else { 0.0 }).collect()
                } else {
                    random_u.clone()
                };
                sys.kinematics(
                    &q,
                    &u,
                    &mut length,
                    &mut speed,
                    &mut lines,
                    &mut positions,
                    &mut velocities,
                    &mut shared,
                );
                sys.muscle_speeds_from_basis(&basis, &u, &mut probe_speed);
                sys.contact_velocities_from_basis(&basis, &u, &mut probe_velocities);
                assert_eq!(
                    bits(&probe_speed),
                    bits(&speed),
                    "{} speeds, u {k}",
                    sys.name()
                );
                assert_eq!(
                    bits(&flat(&probe_velocities)),
                    bits(&flat(&velocities)),
                    "{} contact velocities, u {k}",
                    sys.name()
                );
            }
            if trial == 0 && !basis.is_empty() {
                let (q2, _) = random_state(&tree, &mut rng);
                sys.velocity_basis(&q2, &mut basis);
                sys.muscle_speeds_from_basis(&basis, &random_u, &mut probe_speed);
                sys.contact_velocities_from_basis(&basis, &random_u, &mut probe_velocities);
                let moved = relative_difference(&probe_speed, &speed) > 1e-6
                    || relative_difference(&flat(&probe_velocities), &flat(&velocities)) > 1e-6;
                assert!(moved, "{}: the basis is not used", sys.name());
            }
        }
    }
}
