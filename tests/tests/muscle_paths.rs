//! Muscle paths of every generated model with muscles: lengths against an independent
//! computation from the recursive forward kinematics, moment arms (the generalised force of a
//! unit tension, from the generated forcing) against finite differences of length, lengthening
//! speeds against moment arms, via points switching exactly at their range limits.

use integration_tests::{random_state, relative_difference, workspace_root};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use runtime::elements::ForceElements;
use runtime::rbd::{self, RbdWorkspace};
use runtime::system::System;
use runtime::tree::Tree;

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
        for _ in 0..50 {
            let (q, u) = random_state(&tree, &mut rng);
            sys.muscle_paths(&q, &u, &mut length, &mut speed);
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
                sys.muscle_paths(&qp, &vec![0.0; n], &mut lp, &mut speed);
                sys.muscle_paths(&qm, &vec![0.0; n], &mut lm, &mut speed);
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
        for _ in 0..30 {
            let (q, u) = random_state(&tree, &mut rng);
            sys.moment_arms(&q, &mut arms);
            sys.muscle_paths(&q, &u, &mut length, &mut speed);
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
        for (m, muscle) in elements.muscles.iter().enumerate() {
            for p in &muscle.points {
                let Some(range) = p.active_when else { continue };
                for (limit, outward) in [(range.min, -1.0), (range.max, 1.0)] {
                    let mut q = vec![0.0; n];
                    // At the limit the point is active; a hair beyond, it is not.
                    q[range.coordinate] = limit;
                    assert!(range.contains(&q));
                    sys.muscle_paths(&q, &vec![0.0; n], &mut length, &mut speed);
                    let inside = length[m];
                    assert!(
                        (inside - reference_lengths(&tree, &elements, &mut ws, &q)[m]).abs()
                            < 1e-12
                    );
                    q[range.coordinate] = limit + outward * 1e-12;
                    assert!(!range.contains(&q));
                    sys.muscle_paths(&q, &vec![0.0; n], &mut length, &mut speed);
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
