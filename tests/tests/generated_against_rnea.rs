//! Every generated model against the runtime's recursive algorithms (which read the same
//! model file at run time), and its point velocities against finite differences.

use integration_tests::{random_state, relative_difference, tree_of};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use runtime::rbd::{self, RbdWorkspace};

#[test]
fn mass_matrix_and_forcing_equal_the_recursive_algorithm_at_100_random_states() {
    assert!(!generated::systems().is_empty(), "no generated models");
    for sys in generated::systems() {
        let tree = tree_of(*sys);
        let n = sys.n_q();
        assert_eq!(tree.n_q(), n, "{}: coordinate count", sys.name());
        let mut ws = RbdWorkspace::new(&tree);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n_force = sys.force_points().len();
        let (mut m_gen, mut m_ref) = (vec![0.0; n * n], vec![0.0; n * n]);
        let (mut f_gen, mut f_ref) = (vec![0.0; n], vec![0.0; n]);
        let mut worst = 0.0f64;
        for _ in 0..100 {
            let (q, u) = random_state(&tree, &mut rng);
            let tau: Vec<f64> = (0..n).map(|_| rng.gen_range(-10.0..10.0)).collect();
            let forces: Vec<[f64; 3]> = (0..n_force)
                .map(|_| [0, 1, 2].map(|_| rng.gen_range(-100.0..100.0)))
                .collect();
            sys.mass_matrix(&q, &mut m_gen);
            rbd::mass_matrix(&tree, &mut ws, &q, &mut m_ref);
            sys.forcing(&q, &u, &tau, &forces, &mut f_gen);
            rbd::forcing(&tree, &mut ws, &q, &u, &tau, &forces, &mut f_ref);
            let dm = relative_difference(&m_gen, &m_ref);
            let df = relative_difference(&f_gen, &f_ref);
            assert!(dm <= 1e-10, "{}: mass matrix differs by {dm:e}", sys.name());
            assert!(df <= 1e-10, "{}: forcing differs by {df:e}", sys.name());
            worst = worst.max(dm).max(df);

            let e_gen = sys.energy(&q, &u);
            let e_ref = rbd::energy(&tree, &mut ws, &q, &u);
            let de = relative_difference(
                &[e_gen.kinetic, e_gen.potential],
                &[e_ref.kinetic, e_ref.potential],
            );
            assert!(de <= 1e-10, "{}: energy differs by {de:e}", sys.name());
            let com = sys.center_of_mass(&q);
            let com_ref = rbd::center_of_mass(&tree, &mut ws, &q);
            assert!(
                relative_difference(&com, &com_ref) <= 1e-12,
                "{}: com",
                sys.name()
            );
        }
        eprintln!("{:<16} worst relative difference {worst:e}", sys.name());
    }
}

#[test]
fn point_velocities_equal_finite_differences_of_positions() {
    for sys in generated::systems() {
        let tree = tree_of(*sys);
        let n_points = sys.point_names().len();
        if n_points == 0 {
            continue;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut v = vec![[0.0; 3]; n_points];
        let (mut p_plus, mut p_minus) = (v.clone(), v.clone());
        for _ in 0..20 {
            let (q, u) = random_state(&tree, &mut rng);
            sys.point_velocities(&q, &u, &mut v);
            // Central difference along the motion: p(q + h u) − p(q − h u) over 2h.
            let h = 1e-6;
            let qp: Vec<f64> = q.iter().zip(&u).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&u).map(|(a, b)| a - h * b).collect();
            sys.point_positions(&qp, &mut p_plus);
            sys.point_positions(&qm, &mut p_minus);
            for p in 0..n_points {
                for c in 0..3 {
                    let fd = (p_plus[p][c] - p_minus[p][c]) / (2.0 * h);
                    assert!(
                        (fd - v[p][c]).abs() <= 1e-6 * (1.0 + v[p][c].abs()),
                        "{}: point {} velocity {c}: {} vs finite difference {fd}",
                        sys.name(),
                        sys.point_names()[p],
                        v[p][c]
                    );
                }
            }
        }
    }
}

#[test]
fn body_poses_match_the_recursive_forward_kinematics() {
    for sys in generated::systems() {
        let tree = tree_of(*sys);
        let mut ws = RbdWorkspace::new(&tree);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut poses = vec![Default::default(); sys.body_names().len()];
        for _ in 0..20 {
            let (q, _) = random_state(&tree, &mut rng);
            sys.body_poses(&q, &mut poses);
            rbd::forward_kinematics(&tree, &mut ws, &q);
            for (b, body) in tree.bodies.iter().enumerate() {
                let reference = ws.link_pose(body.link);
                let a: Vec<f64> = poses[b]
                    .rotation
                    .iter()
                    .flatten()
                    .chain(&poses[b].origin)
                    .copied()
                    .collect();
                let r: Vec<f64> = reference
                    .rotation
                    .iter()
                    .flatten()
                    .chain(&reference.origin)
                    .copied()
                    .collect();
                assert!(
                    relative_difference(&a, &r) <= 1e-12,
                    "{}: pose of {}",
                    sys.name(),
                    body.name
                );
            }
        }
    }
}
