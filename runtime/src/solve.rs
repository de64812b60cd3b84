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
        // One reciprocal per pivot and multiplications (as the generated solve does).
        let inverse_pivot = 1.0 / pivot;
        let mut i_opt = parents[k];
        while let Some(i) = i_opt {
            let a = m[k * n + i] * inverse_pivot;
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
    // D z = y, by the reciprocals (as `ltdl_factor` and the generated solve use them).
    for (i, xi) in x.iter_mut().enumerate() {
        *xi *= 1.0 / m[i * n + i];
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
///
/// # Panics
/// If `a.len() != n * n` or `pivots.len() != n` (a caller contract).
pub fn lu_factor(a: &mut [f64], n: usize, pivots: &mut [usize]) -> Result<(), usize> {
    assert!(a.len() == n * n && pivots.len() == n, "lu_factor: sizes");
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        pivots[k] = p;
        if best == 0.0 || best.is_nan() {
            return Err(k);
        }
        if p != k {
            let (upper, lower) = a.split_at_mut(p * n);
            upper[k * n..(k + 1) * n].swap_with_slice(&mut lower[..n]);
        }
        let (top, bottom) = a.split_at_mut((k + 1) * n);
        let pivot_row = &top[k * n..];
        let inv = 1.0 / pivot_row[k];
        for row in bottom.chunks_exact_mut(n) {
            let l = row[k] * inv;
            row[k] = l;
            if l != 0.0 {
                for (x, &u) in row[k + 1..].iter_mut().zip(&pivot_row[k + 1..]) {
                    *x = (-l).mul_add(u, *x);
                }
            }
        }
    }
    Ok(())
}

/// `Σ_j a_j·b_j` in index order from −0.0, each term one fused multiply-add: the dot product
/// the substitutions here take (and the order the column-wise ones reproduce).
pub fn fused_dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(-0.0, |s, (x, y)| x.mul_add(*y, s))
}

/// Solve `A x = b` in place with the factors of [`lu_factor`].
pub fn lu_solve(lu: &[f64], n: usize, pivots: &[usize], b: &mut [f64]) {
    for (k, &p) in pivots.iter().enumerate() {
        b.swap(k, p);
    }
    for i in 1..n {
        let row = &lu[i * n..i * n + i];
        b[i] -= fused_dot(row, &b[..i]);
    }
    for i in (0..n).rev() {
        let row = &lu[i * n..(i + 1) * n];
        b[i] = (b[i] - fused_dot(&row[i + 1..], &b[i + 1..])) / row[i];
    }
}

/// [`lu_solve`] with the factors of [`lu_factor`] given by columns
/// (`lu_columns[j·n + i] = lu[i·n + j]`), both substitutions taken column by column so that
/// their inner loops run in SIMD lanes.
///
/// Row `i` of `L y = b` subtracts `Σ_{j<i} L_ij·y_j`. Here each row keeps its running sum in
/// `sums[i]` and, as soon as `y_j` is known, every later row adds its term `L_ij·y_j`: the
/// same fused multiply-adds in the same order per row as [`lu_solve`] (from −0.0), so the
/// same `y`; but one `j`'s additions are independent of each other, where a row's dot
/// product is one chain of dependent additions. `U x = y` likewise, from the last row up: row
/// `i`'s sum `Σ_{j>i} U_ij·x_j` is then taken in decreasing `j`, so `x` can differ from
/// [`lu_solve`]'s in the last bits. `sums` is scratch of `n`.
///
/// # Panics
/// If the slices are shorter than `n × n` and `n` (a caller contract).
pub fn lu_solve_by_columns(
    lu_columns: &[f64],
    n: usize,
    pivots: &[usize],
    b: &mut [f64],
    sums: &mut [f64],
) {
    for (k, &p) in pivots.iter().enumerate() {
        b.swap(k, p);
    }
    let sums = &mut sums[..n];
    sums.fill(-0.0);
    for j in 0..n {
        if j > 0 {
            b[j] -= sums[j];
        }
        let bj = b[j];
        let column = &lu_columns[j * n + j + 1..(j + 1) * n];
        for (s, l) in sums[j + 1..].iter_mut().zip(column) {
            *s = l.mul_add(bj, *s);
        }
    }
    sums.fill(-0.0);
    for j in (0..n).rev() {
        let column = &lu_columns[j * n..j * n + j + 1];
        let xj = (b[j] - sums[j]) / column[j];
        b[j] = xj;
        for (s, u) in sums[..j].iter_mut().zip(column) {
            *s = u.mul_add(xj, *s);
        }
    }
}

/// `out = aᵀ` for a square row-major `n × n` matrix `a`.
pub fn transpose(a: &[f64], n: usize, out: &mut [f64]) {
    for r in 0..n {
        for j in 0..n {
            out[j * n + r] = a[r * n + j];
        }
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

    #[test]
    fn lu_solve_by_columns_agrees_with_lu_solve() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut bits_equal = 0;
        let mut cases = 0;
        for n in [1, 2, 3, 8, 17, 24, 31] {
            for trial in 0..20 {
                // Random entries over many magnitudes, some exact zeros (and negative zeros
                // on the right-hand side), diagonally weak so that rows get swapped.
                let mut entry = |zero_every: usize| {
                    if rng.gen_range(0..zero_every) == 0 {
                        if rng.gen_bool(0.5) {
                            0.0
                        } else {
                            -0.0
                        }
                    } else {
                        rng.gen_range(-1.0..1.0) * 10f64.powi(rng.gen_range(-6..6))
                    }
                };
                let mut a: Vec<f64> = (0..n * n).map(|_| entry(7)).collect();
                for i in 0..n {
                    a[i * n + i] += if trial % 2 == 0 { 1e-3 } else { 10.0 };
                }
                let original = a.clone();
                let b: Vec<f64> = (0..n).map(|_| entry(4)).collect();
                let mut pivots = vec![0; n];
                if lu_factor(&mut a, n, &mut pivots).is_err() {
                    continue;
                }
                let mut columns = vec![0.0; n * n];
                transpose(&a, n, &mut columns);
                let (mut x, mut y) = (b.clone(), b.clone());
                lu_solve(&a, n, &pivots, &mut x);
                let mut sums = vec![1.0; n + 3];
                lu_solve_by_columns(&columns, n, &pivots, &mut y, &mut sums);
                // Both solve the system to rounding: residuals relative to |A|·|x| + |b|.
                for (label, sol) in [("rows", &x), ("columns", &y)] {
                    for i in 0..n {
                        let row = &original[i * n..(i + 1) * n];
                        let r: f64 = row.iter().zip(sol.iter()).map(|(a, x)| a * x).sum();
                        let scale: f64 = row
                            .iter()
                            .zip(sol.iter())
                            .map(|(a, x)| (a * x).abs())
                            .sum::<f64>()
                            + b[i].abs();
                        assert!(
                            (r - b[i]).abs() <= 1e-9 * scale.max(1e-300),
                            "{label}, n {n} trial {trial} row {i}: residual {} of {scale}",
                            r - b[i]
                        );
                    }
                }
                for (p, q) in x.iter().zip(&y) {
                    assert!(
                        (p - q).abs() <= 1e-8 * p.abs().max(q.abs()),
                        "{x:?} vs {y:?}"
                    );
                }
                cases += 1;
                bits_equal +=
                    usize::from(x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits()));
            }
        }
        assert!(cases > 100, "{cases} cases");
        // The forward substitution is bit for bit the same; the back substitution's order of
        // summation differs, and that shows in some results.
        assert!(bits_equal < cases, "{bits_equal} of {cases} identical");
    }
}
