//! The tree-sparse LTDL factorisation against a dense Cholesky solve.
#![allow(clippy::needless_range_loop)] // Index loops read like the formulas they check.

mod common;

use common::*;
use runtime::rbd::{coordinate_parents, mass_matrix, RbdWorkspace};
use runtime::solve::{ltdl_factor, ltdl_solve, SolveError};

fn is_ancestor(parents: &[Option<usize>], ancestor: usize, mut i: usize) -> bool {
    while let Some(p) = parents[i] {
        if p == ancestor {
            return true;
        }
        i = p;
    }
    false
}

#[test]
fn ltdl_solve_matches_dense_cholesky_on_random_trees() {
    let mut rng = rng(11);
    let mut worst: f64 = 0.0;
    for trial in 0..40 {
        let tree = random_tree(&mut rng, 1 + trial % 12, [0.0, -9.81, 0.0]);
        let n = tree.n_q();
        let parents = coordinate_parents(&tree);
        let mut ws = RbdWorkspace::new(&tree);
        let q = random_state(&mut rng, n, 3.0);
        let mut m = vec![0.0; n * n];
        mass_matrix(&tree, &mut ws, &q, &mut m);
        let b = random_state(&mut rng, n, 1.0);
        let expected = dense_solve(&m, n, &b);

        // Poison everything the factorisation must not read: the upper triangle and the lower
        // entries off the ancestor pattern.
        let mut factor = m.clone();
        for i in 0..n {
            for j in 0..n {
                if j > i || (j < i && !is_ancestor(&parents, j, i)) {
                    factor[i * n + j] = f64::NAN;
                }
            }
        }
        ltdl_factor(&mut factor, n, &parents).unwrap();
        let mut x = b.clone();
        ltdl_solve(&factor, n, &parents, &mut x);
        let diff = rel_diff(&x, &expected);
        worst = worst.max(diff);
        assert!(diff < 1e-10, "trial {trial}: {x:?} vs {expected:?}");
        // The poisoned entries are untouched (still NaN), the pattern entries finite.
        for i in 0..n {
            for j in 0..n {
                let on_pattern = j == i || (j < i && is_ancestor(&parents, j, i));
                assert_eq!(factor[i * n + j].is_finite(), on_pattern, "({i}, {j})");
            }
        }
    }
    eprintln!("worst relative difference to dense Cholesky: {worst:e}");
}

#[test]
fn factor_reconstructs_the_matrix() {
    let mut rng = rng(12);
    let tree = random_tree(&mut rng, 8, [0.0, -9.81, 0.0]);
    let n = tree.n_q();
    let parents = coordinate_parents(&tree);
    let mut ws = RbdWorkspace::new(&tree);
    let q = random_state(&mut rng, n, 3.0);
    let mut m = vec![0.0; n * n];
    mass_matrix(&tree, &mut ws, &q, &mut m);
    let mut f = m.clone();
    ltdl_factor(&mut f, n, &parents).unwrap();
    // L unit lower triangular on the pattern, D on the diagonal: M = Lᵀ D L.
    let l = |i: usize, j: usize| {
        if i == j {
            1.0
        } else if j < i && is_ancestor(&parents, j, i) {
            f[i * n + j]
        } else {
            0.0
        }
    };
    for i in 0..n {
        for j in 0..n {
            let ltdl: f64 = (0..n).map(|k| l(k, i) * f[k * n + k] * l(k, j)).sum();
            assert!((ltdl - m[i * n + j]).abs() < 1e-12 * (1.0 + m[i * n + j].abs()));
        }
    }
}

#[test]
fn dense_chain_and_diagonal_patterns() {
    // A chain (every coordinate the parent of the next) is the dense case.
    let n = 5;
    let mut rng = rng(13);
    let a: Vec<f64> = random_state(&mut rng, n * n, 1.0);
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            m[i * n + j] = (0..n).map(|k| a[k * n + i] * a[k * n + j]).sum::<f64>()
                + if i == j { 0.5 } else { 0.0 };
        }
    }
    let chain: Vec<Option<usize>> = (0..n).map(|i| i.checked_sub(1)).collect();
    let b = random_state(&mut rng, n, 1.0);
    let expected = dense_solve(&m, n, &b);
    let mut f = m.clone();
    ltdl_factor(&mut f, n, &chain).unwrap();
    let mut x = b.clone();
    ltdl_solve(&f, n, &chain, &mut x);
    assert!(rel_diff(&x, &expected) < 1e-12);
    // No parents at all: a diagonal matrix.
    let mut d = vec![0.0; 9];
    d[0] = 2.0;
    d[4] = 4.0;
    d[8] = 0.5;
    ltdl_factor(&mut d, 3, &[None, None, None]).unwrap();
    let mut x = [1.0, 1.0, 1.0];
    ltdl_solve(&d, 3, &[None, None, None], &mut x);
    assert_eq!(x, [0.5, 0.25, 2.0]);
    // Empty system.
    ltdl_factor(&mut [], 0, &[]).unwrap();
}

#[test]
fn non_positive_pivots_and_bad_parents_are_errors() {
    // Indefinite 2 × 2 chain: [[1, 2], [2, 1]].
    let parents = [None, Some(0)];
    let mut m = vec![1.0, 2.0, 2.0, 1.0];
    assert!(matches!(
        ltdl_factor(&mut m, 2, &parents),
        Err(SolveError::NonPositivePivot { index: 0, .. })
    ));
    let mut m = vec![1.0, 0.0, 0.0, -3.0];
    assert_eq!(
        ltdl_factor(&mut m, 2, &parents),
        Err(SolveError::NonPositivePivot {
            index: 1,
            pivot: -3.0
        })
    );
    let mut m = vec![f64::NAN, 0.0, 0.0, 1.0];
    assert!(ltdl_factor(&mut m, 2, &parents).is_err());
    let mut m = vec![1.0, 0.0, 0.0, 1.0];
    assert_eq!(
        ltdl_factor(&mut m, 2, &[Some(1), None]),
        Err(SolveError::ParentNotBefore {
            index: 0,
            parent: 1
        })
    );
}
