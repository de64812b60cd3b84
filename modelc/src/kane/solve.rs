//! The tree-sparse `LᵀDL` solve of `M u' = F` (Featherstone, RBDA §6.5) run on expressions,
//! so that the generated forward dynamics is one straight-line function: the factorisation
//! touches only the nonzeros the tree allows, with no loops, index arithmetic or bounds
//! checks, and shares subexpressions with the mass matrix and forcing it consumes.
//!
//! Mirrors `runtime::solve::{ltdl_factor, ltdl_solve}` step by step.

use crate::expr::{Graph, Id};

/// `u' = M⁻¹ F` for the row-major `mass_matrix` and `forcing`, with `parents` the nearest
/// ancestor coordinate of each coordinate (`λ(i) < i`).
pub fn accelerations(
    g: &mut Graph,
    mass_matrix: &[Id],
    forcing: &[Id],
    parents: &[Option<usize>],
) -> Vec<Id> {
    let n = forcing.len();
    let mut m = mass_matrix.to_vec();
    // Factor: M = Lᵀ D L, from the leaves up.
    // One reciprocal per pivot, reused by the factor's row and by `D z = y`: multiplications
    // instead of divisions.
    let one = g.one();
    for k in (0..n).rev() {
        let inverse_pivot = g.div(one, m[k * n + k]);
        let mut i_opt = parents[k];
        while let Some(i) = i_opt {
            let a = g.mul(m[k * n + i], inverse_pivot);
            let mut j_opt = Some(i);
            while let Some(j) = j_opt {
                let p = g.mul(a, m[k * n + j]);
                m[i * n + j] = g.sub(m[i * n + j], p);
                j_opt = parents[j];
            }
            m[k * n + i] = a;
            i_opt = parents[i];
        }
    }
    let mut x = forcing.to_vec();
    // Lᵀ y = F.
    for i in (0..n).rev() {
        let xi = x[i];
        let mut j_opt = parents[i];
        while let Some(j) = j_opt {
            let p = g.mul(m[i * n + j], xi);
            x[j] = g.sub(x[j], p);
            j_opt = parents[j];
        }
    }
    // D z = y (the same reciprocal nodes as in the factor).
    for (i, xi) in x.iter_mut().enumerate() {
        let inverse_pivot = g.div(one, m[i * n + i]);
        *xi = g.mul(*xi, inverse_pivot);
    }
    // L u' = z.
    for i in 0..n {
        let mut j_opt = parents[i];
        let mut xi = x[i];
        while let Some(j) = j_opt {
            let p = g.mul(m[i * n + j], x[j]);
            xi = g.sub(xi, p);
            j_opt = parents[j];
        }
        x[i] = xi;
    }
    x
}
