//! Sparse factorisation and solve of the tree-structured mass matrix.
//!
//! For a kinematic tree, `M[i][j]` can be nonzero only when one of the coordinates `i`, `j` is
//! an ancestor of the other in Featherstone's parent array `λ`
//! ([`crate::system::System::coordinate_parents`]). Numbering parents before children
//! (`λ(i) < i`), the factorisation `M = Lᵀ D L` with `L` unit lower triangular fills in nothing
//! outside that pattern (Featherstone, *Rigid Body Dynamics Algorithms*, §6.5), so it costs
//! `O(n d²)` for depth `d` instead of `O(n³)`, and needs no storage beyond `M` itself.
//!
//! Only the lower triangle on the ancestor pattern is read or written: after
//! [`ltdl_factor`], `m[k*n + k]` holds `D[k]` and `m[k*n + i]` for each ancestor `i` of `k`
//! holds `L[k][i]`. The upper triangle is left untouched.

/// Why the factorisation failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A pivot `D[index]` was zero, negative or not finite: the matrix is not positive definite
    /// (or holds NaN).
    #[error("mass matrix is not positive definite: pivot {pivot} at coordinate {index}")]
    NonPositivePivot { index: usize, pivot: f64 },
    /// The parent array is not numbered parents-before-children.
    #[error(
        "coordinate parent array is not topological: parent of {index} is {parent}, not below it"
    )]
    ParentNotBefore { index: usize, parent: usize },
}

fn check_parents(n: usize, parents: &[Option<usize>]) -> Result<(), SolveError> {
    assert!(
        parents.len() == n,
        "solve: parent array has length {}, expected {n}",
        parents.len()
    );
    for (index, parent) in parents.iter().enumerate() {
        if let Some(parent) = *parent {
            if parent >= index {
                return Err(SolveError::ParentNotBefore { index, parent });
            }
        }
    }
    Ok(())
}

/// Factor the symmetric positive-definite `n × n` row-major matrix `m` in place as `Lᵀ D L`
/// (Featherstone's LTDL), using only the entries the parent array `parents` allows.
///
/// On error, `m` is partly overwritten.
///
/// # Panics
/// If `m.len() != n * n` or `parents.len() != n` (a caller contract).
pub fn ltdl_factor(m: &mut [f64], n: usize, parents: &[Option<usize>]) -> Result<(), SolveError> {
    assert!(
        m.len() == n * n,
        "solve: matrix has length {}, expected {n}×{n}",
        m.len()
    );
    check_parents(n, parents)?;
    for k in (0..n).rev() {
        let pivot = m[k * n + k];
        if !(pivot > 0.0 && pivot.is_finite()) {
            return Err(SolveError::NonPositivePivot { index: k, pivot });
        }
        let mut i_opt = parents[k];
        while let Some(i) = i_opt {
            let a = m[k * n + i] / pivot;
            let mut j_opt = Some(i);
            while let Some(j) = j_opt {
                m[i * n + j] -= a * m[k * n + j];
                j_opt = parents[j];
            }
            m[k * n + i] = a;
            i_opt = parents[i];
        }
    }
    Ok(())
}

/// Solve `M x = b` in place (`x` holds `b` on entry) with the factor from [`ltdl_factor`].
///
/// # Panics
/// If the lengths do not match `n` (a caller contract).
pub fn ltdl_solve(m: &[f64], n: usize, parents: &[Option<usize>], x: &mut [f64]) {
    assert!(
        m.len() == n * n && parents.len() == n && x.len() == n,
        "solve: lengths {}, {}, {} do not fit n = {n}",
        m.len(),
        parents.len(),
        x.len()
    );
    if let Err(e) = check_parents(n, parents) {
        panic!("solve: {e}; ltdl_solve needs the parent array ltdl_factor accepted");
    }
    // Lᵀ y = b, from the leaves up.
    for i in (0..n).rev() {
        let xi = x[i];
        let mut j_opt = parents[i];
        while let Some(j) = j_opt {
            x[j] -= m[i * n + j] * xi;
            j_opt = parents[j];
        }
    }
    // D z = y.
    for (i, xi) in x.iter_mut().enumerate() {
        *xi /= m[i * n + i];
    }
    // L x = z, from the root down.
    for i in 0..n {
        let mut j_opt = parents[i];
        let mut xi = x[i];
        while let Some(j) = j_opt {
            xi -= m[i * n + j] * x[j];
            j_opt = parents[j];
        }
        x[i] = xi;
    }
}
