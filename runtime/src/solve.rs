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

/// Dense in-place LU factorisation of the row-major `n × n` matrix `a` with partial pivoting
/// (row `k` swapped with row `pivots[k]`), for matrices without the tree pattern (the
/// implicit integrators' iteration matrices). `Err(column)` when a pivot is exactly zero.
#[allow(clippy::needless_range_loop)]
pub fn lu_factor(a: &mut [f64], n: usize, pivots: &mut [usize]) -> Result<(), usize> {
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        pivots[k] = p;
        if a[p * n + k] == 0.0 {
            return Err(k);
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        for i in k + 1..n {
            let l = a[i * n + k] / a[k * n + k];
            a[i * n + k] = l;
            for j in k + 1..n {
                a[i * n + j] -= l * a[k * n + j];
            }
        }
    }
    Ok(())
}

/// Solve `A x = b` in place with the factors of [`lu_factor`].
#[allow(clippy::needless_range_loop)]
pub fn lu_solve(lu: &[f64], n: usize, pivots: &[usize], b: &mut [f64]) {
    for k in 0..n {
        b.swap(k, pivots[k]);
    }
    for i in 0..n {
        let s: f64 = (0..i).map(|j| lu[i * n + j] * b[j]).sum();
        b[i] -= s;
    }
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| lu[i * n + j] * b[j]).sum();
        b[i] = (b[i] - s) / lu[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_a_system_that_needs_pivoting() {
        let mut a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let orig = a.clone();
        let mut p = vec![0; 3];
        lu_factor(&mut a, 3, &mut p).unwrap();
        let mut b = vec![1.0, 2.0, 3.0];
        lu_solve(&a, 3, &p, &mut b);
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| orig[i * 3 + j] * b[j]).sum();
            assert!((r - [1.0, 2.0, 3.0][i]).abs() < 1e-12);
        }
        let mut singular = vec![1.0, 2.0, 2.0, 4.0];
        assert_eq!(lu_factor(&mut singular, 2, &mut p[..2]), Err(1));
    }
}
