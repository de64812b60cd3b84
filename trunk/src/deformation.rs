//! Chapter 2's deformation measures of a back-marker grid.
//!
//! For a grid of `n_row × n_col` markers (`B.R{r}C{c}`, see [`crate::layout`]):
//!
//! * **Translational deformation**: for each horizontal pair (row r, columns c and c+1; there
//!   are `n_row × (n_col − 1)`) and each vertical pair (rows r and r+1, column c;
//!   `(n_row − 1) × n_col`), the coefficient of variation of the Euclidean distance over the
//!   gait cycle, `CV = 100 · SD / mean` (%; SD with the n − 1 divisor, as MATLAB's `std`).
//! * **Angular deformation**: each grid cell is split into two triangles,
//!   `(r,c)–(r+1,c)–(r,c+1)` and `(r,c+1)–(r+1,c)–(r+1,c+1)`, giving `(n_row − 1)` rows by
//!   `2 (n_col − 1)` columns of triangles (7 × 8 = 56 for the thesis's 8 × 5 grid). The unit
//!   normal of each triangle (oriented to point posteriorly in the first frame) is expressed
//!   in the pelvic frame and projected on its transverse (x–y), sagittal (x–z) and frontal
//!   (y–z) planes; the angle of each projection (`atan2`, unwrapped over the cycle) has an SD
//!   over the cycle, in radians.
//!
//! Pelvic frame (Leardini et al. 2011, as in 2.2.3): y from the right to the left ASIS; z
//! normal to the plane of the two ASIS and the PSIS midpoint (or sacral marker), upward;
//! x = y × z, anterior. The frontal-plane angle of a back triangle is ill-conditioned: its
//! normal points nearly along −x, so its projection on the y–z plane is short and its angle
//! swings widely. This is the likely reason for the thesis's frontal SDs of up to 1.36 rad.
//!
//! Every measure is computed per gait cycle and then averaged over the cycles.

use crate::layout::{pelvis_indices, BackGrid};
use crate::markers::{MarkerData, MarkerError};
use nalgebra::{Matrix3, Vector3};

/// The deformation measures of one trial, averaged over its cycles.
#[derive(Debug, Clone)]
pub struct Deformation {
    /// Grid rows.
    pub n_row: usize,
    /// Grid columns.
    pub n_col: usize,
    /// CV (%) of each horizontal distance, `[row * (n_col − 1) + col]`.
    pub horizontal_cv: Vec<f64>,
    /// CV (%) of each vertical distance, `[row * n_col + col]` (row = upper marker's row).
    pub vertical_cv: Vec<f64>,
    /// SD (rad) of the normal's angle in the transverse, sagittal and frontal planes, each
    /// `[row * 2 (n_col − 1) + triangle column]`.
    pub normal_sd: [Vec<f64>; 3],
    /// Cycles averaged.
    pub n_cycle: usize,
}

/// Names of the three planes, in [`Deformation::normal_sd`] order.
pub const PLANES: [&str; 3] = ["transverse", "sagittal", "frontal"];

/// Mean and SD (n − 1) of the finite values.
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = values.iter().cloned().filter(|x| x.is_finite()).collect();
    let n = v.len() as f64;
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, 0.0);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Unwraps a sequence of angles so that consecutive values differ by less than π.
pub fn unwrap(angles: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(angles.len());
    let mut offset = 0.0;
    let mut previous: Option<f64> = None;
    for &a in angles {
        if !a.is_finite() {
            out.push(a);
            continue;
        }
        if let Some(p) = previous {
            let mut d = a + offset - p;
            while d > std::f64::consts::PI {
                offset -= 2.0 * std::f64::consts::PI;
                d -= 2.0 * std::f64::consts::PI;
            }
            while d < -std::f64::consts::PI {
                offset += 2.0 * std::f64::consts::PI;
                d += 2.0 * std::f64::consts::PI;
            }
        }
        let v = a + offset;
        out.push(v);
        previous = Some(v);
    }
    out
}

/// The pelvic frame at one frame: columns x (anterior), y (left), z (up).
pub fn pelvic_frame(
    right_asis: Vector3<f64>,
    left_asis: Vector3<f64>,
    posterior: Vector3<f64>,
) -> Matrix3<f64> {
    let y = (left_asis - right_asis).normalize();
    let anterior = (right_asis + left_asis) * 0.5 - posterior;
    let z = anterior.cross(&y).normalize();
    let x = y.cross(&z);
    Matrix3::from_columns(&[x, y, z])
}

/// Computes the deformation measures of `grid` over the cycles `cycles` (frame ranges
/// `[start, end)`). The pelvis markers are looked up in `data` (see
/// [`crate::layout::pelvis_indices`]).
pub fn deformation(
    data: &MarkerData,
    grid: &BackGrid,
    cycles: &[(usize, usize)],
) -> Result<Deformation, MarkerError> {
    let (r_asis, l_asis, posterior) = pelvis_indices(data)?;
    let (n_row, n_col) = (grid.n_row, grid.n_col);
    let at = |f: usize, r: usize, c: usize| data.position(f, grid.indices[r * n_col + c]);
    let n_h = n_row * (n_col - 1);
    let n_v = (n_row - 1) * n_col;
    let n_t = (n_row - 1) * 2 * (n_col - 1);
    let mut horizontal_cv = vec![0.0; n_h];
    let mut vertical_cv = vec![0.0; n_v];
    let mut normal_sd = [vec![0.0; n_t], vec![0.0; n_t], vec![0.0; n_t]];
    let triangles: Vec<[(usize, usize); 3]> = (0..n_row - 1)
        .flat_map(|r| {
            (0..n_col - 1).flat_map(move |c| {
                [
                    [(r, c), (r + 1, c), (r, c + 1)],
                    [(r, c + 1), (r + 1, c), (r + 1, c + 1)],
                ]
            })
        })
        .collect();
    let valid_cycles: Vec<(usize, usize)> = cycles
        .iter()
        .cloned()
        .filter(|(a, b)| b > a && *b <= data.n_frame())
        .collect();
    if valid_cycles.is_empty() {
        return Err(MarkerError::Malformed {
            path: data.source.clone(),
            place: "gait cycles".into(),
            message: format!(
                "no complete gait cycle within the {} frames",
                data.n_frame()
            ),
        });
    }
    for &(start, end) in &valid_cycles {
        let frames = start..end;
        for r in 0..n_row {
            for c in 0..n_col - 1 {
                let d: Vec<f64> = frames
                    .clone()
                    .map(|f| (at(f, r, c + 1) - at(f, r, c)).norm())
                    .collect();
                let (m, s) = mean_sd(&d);
                horizontal_cv[r * (n_col - 1) + c] += 100.0 * s / m;
            }
        }
        for r in 0..n_row - 1 {
            for c in 0..n_col {
                let d: Vec<f64> = frames
                    .clone()
                    .map(|f| (at(f, r + 1, c) - at(f, r, c)).norm())
                    .collect();
                let (m, s) = mean_sd(&d);
                vertical_cv[r * n_col + c] += 100.0 * s / m;
            }
        }
        let pelvis: Vec<Matrix3<f64>> = frames
            .clone()
            .map(|f| {
                let post = posterior
                    .iter()
                    .map(|&i| data.position(f, i))
                    .sum::<Vector3<f64>>()
                    / posterior.len() as f64;
                pelvic_frame(data.position(f, r_asis), data.position(f, l_asis), post)
            })
            .collect();
        for (t, tri) in triangles.iter().enumerate() {
            let mut angles = [Vec::new(), Vec::new(), Vec::new()];
            let mut sign = 0.0;
            for (k, f) in frames.clone().enumerate() {
                let [a, b, c] = tri.map(|(r, cc)| at(f, r, cc));
                let mut n = (b - a).cross(&(c - a));
                if n.norm() == 0.0 || !n.norm().is_finite() {
                    for plane in angles.iter_mut() {
                        plane.push(f64::NAN);
                    }
                    continue;
                }
                n.normalize_mut();
                let local = pelvis[k].transpose() * n;
                if !local.iter().all(|v| v.is_finite()) {
                    for plane in angles.iter_mut() {
                        plane.push(f64::NAN);
                    }
                    continue;
                }
                if sign == 0.0 {
                    // Orient the normal posteriorly (away from the pelvic x axis).
                    sign = if local.x > 0.0 { -1.0 } else { 1.0 };
                }
                let local = local * sign;
                angles[0].push(local.y.atan2(local.x));
                angles[1].push(local.z.atan2(local.x));
                angles[2].push(local.z.atan2(local.y));
            }
            for p in 0..3 {
                normal_sd[p][t] += mean_sd(&unwrap(&angles[p])).1;
            }
        }
    }
    let n_cycle = valid_cycles.len() as f64;
    for v in horizontal_cv
        .iter_mut()
        .chain(vertical_cv.iter_mut())
        .chain(normal_sd.iter_mut().flat_map(|p| p.iter_mut()))
    {
        *v /= n_cycle;
    }
    Ok(Deformation {
        n_row,
        n_col,
        horizontal_cv,
        vertical_cv,
        normal_sd,
        n_cycle: valid_cycles.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_removes_jumps() {
        let a = [3.1, -3.1, -3.0, 3.0];
        let u = unwrap(&a);
        for w in u.windows(2) {
            assert!((w[1] - w[0]).abs() < 0.3);
        }
    }

    #[test]
    fn mean_sd_uses_n_minus_one() {
        let (m, s) = mean_sd(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        assert!((s - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
    }
}

/// Deformation measures of a sparse set of named trunk markers (real marker sets without a
/// grid): the CV of every pairwise distance, the SD of the normal angles of every triangle
/// (pelvic frame, as for the grid), and per frame the RMS residual of a rigid (Kabsch) fit
/// of the set to its first-frame shape.
#[derive(Debug, Clone)]
pub struct MarkerSetDeformation {
    /// `(marker a, marker b, CV %)`, averaged over cycles.
    pub pairs: Vec<(String, String, f64)>,
    /// `([a, b, c], [transverse, sagittal, frontal] SD rad)`, averaged over cycles.
    pub triangles: Vec<([String; 3], [f64; 3])>,
    /// RMS distance (m) between the markers and the best rigid motion of their first-frame
    /// shape, per frame (`NaN` where a marker is missing).
    pub rigid_rms: Vec<f64>,
    /// Cycles averaged.
    pub n_cycle: usize,
}

/// Computes [`MarkerSetDeformation`] for the markers `names` over `cycles`.
pub fn marker_set_deformation(
    data: &MarkerData,
    names: &[String],
    cycles: &[(usize, usize)],
) -> Result<MarkerSetDeformation, MarkerError> {
    let idx = data.require(names)?;
    let (r_asis, l_asis, posterior) = pelvis_indices(data)?;
    let n = idx.len();
    let valid: Vec<(usize, usize)> = cycles
        .iter()
        .cloned()
        .filter(|(a, b)| b > a && *b <= data.n_frame())
        .collect();
    let mut pairs = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let mut cv = 0.0;
            for &(s, e) in &valid {
                let d: Vec<f64> = (s..e)
                    .map(|f| (data.position(f, idx[i]) - data.position(f, idx[j])).norm())
                    .collect();
                let (m, sd) = mean_sd(&d);
                cv += 100.0 * sd / m;
            }
            pairs.push((
                names[i].clone(),
                names[j].clone(),
                cv / valid.len().max(1) as f64,
            ));
        }
    }
    let mut triangles = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let mut sd = [0.0; 3];
                for &(s, e) in &valid {
                    let mut angles = [Vec::new(), Vec::new(), Vec::new()];
                    let mut sign = 0.0;
                    for f in s..e {
                        let post = posterior
                            .iter()
                            .map(|&p| data.position(f, p))
                            .sum::<Vector3<f64>>()
                            / posterior.len() as f64;
                        let frame =
                            pelvic_frame(data.position(f, r_asis), data.position(f, l_asis), post);
                        let (a, b, c) = (
                            data.position(f, idx[i]),
                            data.position(f, idx[j]),
                            data.position(f, idx[k]),
                        );
                        let normal = (b - a).cross(&(c - a));
                        let local = frame.transpose() * normal.normalize();
                        if !local.iter().all(|v| v.is_finite()) {
                            continue;
                        }
                        if sign == 0.0 {
                            sign = if local.x > 0.0 { -1.0 } else { 1.0 };
                        }
                        let l = local * sign;
                        angles[0].push(l.y.atan2(l.x));
                        angles[1].push(l.z.atan2(l.x));
                        angles[2].push(l.z.atan2(l.y));
                    }
                    for p in 0..3 {
                        sd[p] += mean_sd(&unwrap(&angles[p])).1;
                    }
                }
                for v in sd.iter_mut() {
                    *v /= valid.len().max(1) as f64;
                }
                triangles.push(([names[i].clone(), names[j].clone(), names[k].clone()], sd));
            }
        }
    }
    let first: Vec<Vector3<f64>> = idx.iter().map(|&m| data.position(0, m)).collect();
    let rigid_rms = (0..data.n_frame())
        .map(|f| {
            let now: Vec<Vector3<f64>> = idx.iter().map(|&m| data.position(f, m)).collect();
            if now
                .iter()
                .chain(&first)
                .any(|p| !p.iter().all(|v| v.is_finite()))
            {
                return f64::NAN;
            }
            let (r, t) = crate::lrb::fit::kabsch(&first, &now);
            let ss: f64 = first
                .iter()
                .zip(&now)
                .map(|(a, b)| (r * a + t - b).norm_squared())
                .sum();
            (ss / n as f64).sqrt()
        })
        .collect();
    Ok(MarkerSetDeformation {
        pairs,
        triangles,
        rigid_rms,
        n_cycle: valid.len(),
    })
}
