//! Per-frame least-squares fitting of a linked-rigid-body trunk model to the 70-marker grid.
//!
//! # The model
//!
//! The model is built from a **template**: the 70 grid positions in a reference posture (a
//! static trial, or the first frame of the trial). From the template each segment gets its
//! frame as in section 3.2.4: the origin is the mean of the markers (back and front) on the
//! segment's lower bound row; z points from there to the mean of the upper bound row; x is
//! perpendicular to the plane of z and the line from the origin to the mean of the segment's
//! column-1 markers, pointing anteriorly (towards the front markers); y = z × x points left.
//!
//! The lowest segment (the root, next to the pelvis) has 6 parameters: the position of its
//! origin and three Y-X-Z Euler angles of its rotation from the template orientation,
//! `R_0 = R_0^ref · Ry(a) Rx(b) Rz(c)`. Each segment above hangs on a ball joint at the
//! template origin of that segment (the centroid of the bound row) with three Y-X-Z Euler
//! angles relative to the template posture: `R_i = R_{i-1} (R_{i-1}^ref)^T R_i^ref · Ry Rx Rz`.
//! In the segment frames Y is flexion (+) / extension (−), X lateral bending and Z axial
//! rotation. All angles are zero in the template posture.
//!
//! A marker on a bound row belongs to both segments that meet there; its modelled position
//! is the mean of the two positions the segments carry it to. This keeps every segment's
//! marker count equal (chapter 4) and makes the models nested where their bounds are (M1 ⊂
//! M2 ⊂ M6 and M1 ⊂ M3 ⊂ M6; M2 and M3 are not nested).
//!
//! # The fit
//!
//! Each frame is a nonlinear least-squares problem, the sum over markers of the squared
//! distance between modelled and measured positions, solved by Levenberg–Marquardt with an
//! analytic Jacobian (each parameter is a rotation about a known axis through a known point,
//! or a translation), assembled straight into the normal equations and solved by Cholesky. Frame 0 starts from a closed-form rigid (Kabsch) fit of the whole grid;
//! every later frame starts from the previous frame's solution. Missing markers (`NaN`) are
//! left out of that frame's sum.

use super::models::ModelKind;
use crate::layout::{grid_index, Side, N_COL, N_ROW};
#[cfg(test)]
use nalgebra::{DMatrix, DVector};
use nalgebra::{Matrix3, Vector3};

/// Errors of model construction and fitting.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The template is unusable (wrong size, missing markers, degenerate geometry).
    #[error("bad template: {0}")]
    BadTemplate(String),
    /// A frame has too few markers to determine the model's parameters.
    #[error("frame {frame}: only {n_valid} of 70 grid markers are present, the model {model} needs at least {needed}")]
    TooFewMarkers {
        /// Frame index.
        frame: usize,
        /// Markers present.
        n_valid: usize,
        /// Model name.
        model: ModelKind,
        /// Markers needed.
        needed: usize,
    },
}

/// Settings of the Levenberg–Marquardt solver.
#[derive(Debug, Clone, Copy)]
pub struct FitOptions {
    /// Largest number of iterations per frame.
    pub max_iterations: usize,
    /// Stop when the step is shorter than this (relative to the parameter norm plus this).
    pub step_tolerance: f64,
    /// Stop when the largest gradient component is below this (m²).
    pub gradient_tolerance: f64,
    /// Stop when an accepted step lowers the cost by less than this fraction of it.
    pub relative_cost_tolerance: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iterations: 200,
            step_tolerance: 1e-13,
            gradient_tolerance: 1e-16,
            relative_cost_tolerance: 1e-12,
        }
    }
}

/// One marker's attachment to one segment.
#[derive(Debug, Clone, Copy)]
struct Link {
    marker: usize,
    segment: usize,
    /// Position in the segment frame.
    local: Vector3<f64>,
    /// 1 / (number of segments that carry the marker).
    weight: f64,
}

/// A linked-rigid-body model built from a template posture.
#[derive(Debug, Clone)]
pub struct LrbModel {
    /// Which of M1, M2, M3, M6.
    pub kind: ModelKind,
    /// Segments bottom-up as `(top_row, bottom_row)`.
    pub segments: Vec<(usize, usize)>,
    /// Template rotation of each segment frame (columns: x, y, z axes in the data frame).
    pub segment_rotation_ref: Vec<Matrix3<f64>>,
    /// Template origin of each segment frame (for i ≥ 1 this is the joint centre below it).
    pub segment_origin_ref: Vec<Vector3<f64>>,
    /// `C_i = (R_{i-1}^ref)^T R_i^ref`, index 0 unused (identity).
    joint_rotation_ref: Vec<Matrix3<f64>>,
    /// Joint centre `i` in the frame of segment `i-1`, index 0 unused.
    joint_offset: Vec<Vector3<f64>>,
    links: Vec<Link>,
    n_marker: usize,
}

/// Poses of every segment for one parameter vector.
#[derive(Debug, Clone)]
pub struct Pose {
    /// World rotation of each segment (bottom-up).
    pub rotations: Vec<Matrix3<f64>>,
    /// World origin of each segment.
    pub origins: Vec<Vector3<f64>>,
    /// World rotation axes of each parameter's three Euler angles (root, then joints).
    axes: Vec<[Vector3<f64>; 3]>,
}

/// Rotation about x.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
/// Rotation about y.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
/// Rotation about z.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The Y-X-Z Euler rotation `Ry(y) Rx(x) Rz(z)` for angles `[y, x, z]`.
pub fn euler_yxz(angles: [f64; 3]) -> Matrix3<f64> {
    rot_y(angles[0]) * rot_x(angles[1]) * rot_z(angles[2])
}

/// Y-X-Z Euler angles `[y, x, z]` of a rotation matrix (x in [-π/2, π/2]).
pub fn euler_yxz_of(r: &Matrix3<f64>) -> [f64; 3] {
    let x = (-r[(1, 2)]).clamp(-1.0, 1.0).asin();
    let y = r[(0, 2)].atan2(r[(2, 2)]);
    let z = r[(1, 0)].atan2(r[(1, 1)]);
    [y, x, z]
}

fn mean_of(points: &[Vector3<f64>], indices: impl Iterator<Item = usize>) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    let mut n = 0usize;
    for i in indices {
        sum += points[i];
        n += 1;
    }
    sum / n.max(1) as f64
}

fn row_indices(row: usize) -> impl Iterator<Item = usize> {
    (0..N_COL).flat_map(move |c| {
        [
            grid_index(Side::Back, row, c),
            grid_index(Side::Front, row, c),
        ]
    })
}

impl LrbModel {
    /// Builds the model from a template: the 70 grid positions in [`crate::layout`] order.
    pub fn new(kind: ModelKind, template: &[Vector3<f64>]) -> Result<LrbModel, FitError> {
        let n_marker = 2 * N_ROW * N_COL;
        if template.len() != n_marker {
            return Err(FitError::BadTemplate(format!(
                "expected {n_marker} grid positions, got {}",
                template.len()
            )));
        }
        if let Some(i) = template
            .iter()
            .position(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(FitError::BadTemplate(format!(
                "grid marker {} is missing in the template frame",
                crate::layout::fitting_grid_names()[i]
            )));
        }
        let segments = kind.segments_bottom_up();
        let mut segment_rotation_ref = Vec::new();
        let mut segment_origin_ref = Vec::new();
        for &(top, bottom) in &segments {
            let origin = mean_of(template, row_indices(bottom));
            let upper = mean_of(template, row_indices(top));
            let z = upper - origin;
            if z.norm() < 1e-9 {
                return Err(FitError::BadTemplate(format!(
                    "rows {} and {} of the template coincide",
                    top + 1,
                    bottom + 1
                )));
            }
            let z = z.normalize();
            let col1 = mean_of(
                template,
                (top..=bottom)
                    .flat_map(|r| [grid_index(Side::Back, r, 0), grid_index(Side::Front, r, 0)]),
            );
            let v = col1 - origin;
            let mut x = v.cross(&z);
            if x.norm() < 1e-9 {
                return Err(FitError::BadTemplate(format!(
                    "column 1 of segment rows {}-{} lies on its long axis",
                    top + 1,
                    bottom + 1
                )));
            }
            x.normalize_mut();
            let front = mean_of(
                template,
                (top..=bottom).flat_map(|r| (0..N_COL).map(move |c| grid_index(Side::Front, r, c))),
            );
            let back = mean_of(
                template,
                (top..=bottom).flat_map(|r| (0..N_COL).map(move |c| grid_index(Side::Back, r, c))),
            );
            if x.dot(&(front - back)) < 0.0 {
                x = -x;
            }
            let y = z.cross(&x);
            segment_rotation_ref.push(Matrix3::from_columns(&[x, y, z]));
            segment_origin_ref.push(origin);
        }
        let n_segment = segments.len();
        let mut joint_rotation_ref = vec![Matrix3::identity(); n_segment];
        let mut joint_offset = vec![Vector3::zeros(); n_segment];
        for i in 1..n_segment {
            joint_rotation_ref[i] =
                segment_rotation_ref[i - 1].transpose() * segment_rotation_ref[i];
            joint_offset[i] = segment_rotation_ref[i - 1].transpose()
                * (segment_origin_ref[i] - segment_origin_ref[i - 1]);
        }
        let mut links = Vec::new();
        for marker in 0..n_marker {
            let row = (marker % (N_ROW * N_COL)) / N_COL;
            let owners: Vec<usize> = segments
                .iter()
                .enumerate()
                .filter(|(_, (top, bottom))| (*top..=*bottom).contains(&row))
                .map(|(s, _)| s)
                .collect();
            let weight = 1.0 / owners.len() as f64;
            for s in owners {
                links.push(Link {
                    marker,
                    segment: s,
                    local: segment_rotation_ref[s].transpose()
                        * (template[marker] - segment_origin_ref[s]),
                    weight,
                });
            }
        }
        Ok(LrbModel {
            kind,
            segments,
            segment_rotation_ref,
            segment_origin_ref,
            joint_rotation_ref,
            joint_offset,
            links,
            n_marker,
        })
    }

    /// Number of parameters (the model's DOF).
    pub fn n_param(&self) -> usize {
        self.kind.dof()
    }

    /// Number of markers modelled (70).
    pub fn n_marker(&self) -> usize {
        self.n_marker
    }

    /// The parameter vector of the template posture.
    pub fn reference_params(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.n_param()];
        q[..3].copy_from_slice(self.segment_origin_ref[0].as_slice());
        q
    }

    /// Segment poses for parameters `q`.
    pub fn pose(&self, q: &[f64]) -> Pose {
        let n_segment = self.segments.len();
        let mut rotations = Vec::with_capacity(n_segment);
        let mut origins = Vec::with_capacity(n_segment);
        let mut axes = Vec::with_capacity(n_segment);
        for i in 0..n_segment {
            let a = &q[3 + 3 * i..6 + 3 * i];
            let (base, origin) = if i == 0 {
                (self.segment_rotation_ref[0], Vector3::new(q[0], q[1], q[2]))
            } else {
                (
                    rotations[i - 1] * self.joint_rotation_ref[i],
                    origins[i - 1] + rotations[i - 1] * self.joint_offset[i],
                )
            };
            let ry = rot_y(a[0]);
            let ryx = ry * rot_x(a[1]);
            let rotation = base * ryx * rot_z(a[2]);
            axes.push([
                base * Vector3::y(),
                base * ry * Vector3::x(),
                rotation * Vector3::z(),
            ]);
            rotations.push(rotation);
            origins.push(origin);
        }
        Pose {
            rotations,
            origins,
            axes,
        }
    }

    /// Modelled marker positions for parameters `q`, written into `out` (70 entries).
    pub fn marker_positions(&self, q: &[f64], out: &mut [Vector3<f64>]) {
        let pose = self.pose(q);
        self.positions_from_pose(&pose, out);
    }

    fn positions_from_pose(&self, pose: &Pose, out: &mut [Vector3<f64>]) {
        for p in out.iter_mut() {
            *p = Vector3::zeros();
        }
        for link in &self.links {
            let s = link.segment;
            out[link.marker] += link.weight * (pose.origins[s] + pose.rotations[s] * link.local);
        }
    }

    /// Residuals (modelled − measured) of the markers with `use_marker[m]` and their
    /// Jacobian, rows `3k..3k+3` for the k-th used marker. The solver uses the equivalent
    /// [`LrbModel::normal_equations`]; this dense form is kept to check it.
    #[cfg(test)]
    fn residual_and_jacobian(
        &self,
        q: &[f64],
        measured: &[Vector3<f64>],
        row_of_marker: &[Option<usize>],
        residual: &mut DVector<f64>,
        jacobian: &mut DMatrix<f64>,
    ) {
        let pose = self.pose(q);
        residual.fill(0.0);
        jacobian.fill(0.0);
        for link in &self.links {
            let Some(k) = row_of_marker[link.marker] else {
                continue;
            };
            let s = link.segment;
            let w = link.weight;
            let p = pose.origins[s] + pose.rotations[s] * link.local;
            for d in 0..3 {
                residual[3 * k + d] += w * p[d];
                jacobian[(3 * k + d, d)] += w;
            }
            // Rotations of the root and of every joint at or below this segment move it.
            for j in 0..=s {
                let pivot = pose.origins[j];
                let arm = p - pivot;
                for (e, axis) in pose.axes[j].iter().enumerate() {
                    let dp = axis.cross(&arm) * w;
                    let col = 3 + 3 * j + e;
                    for d in 0..3 {
                        jacobian[(3 * k + d, col)] += dp[d];
                    }
                }
            }
        }
        for (m, row) in row_of_marker.iter().enumerate() {
            if let Some(k) = row {
                for d in 0..3 {
                    residual[3 * k + d] -= measured[m][d];
                }
            }
        }
    }

    /// A closed-form rigid fit of the whole grid (Kabsch): parameters with zero joint angles
    /// whose root pose best carries the template onto `measured` (valid markers only).
    pub fn rigid_start(&self, template: &[Vector3<f64>], measured: &[Vector3<f64>]) -> Vec<f64> {
        let valid: Vec<usize> = (0..self.n_marker)
            .filter(|&m| measured[m].iter().all(|v| v.is_finite()))
            .collect();
        let mut q = self.reference_params();
        if valid.len() < 3 {
            return q;
        }
        let (rotation, translation) = kabsch(
            &valid.iter().map(|&m| template[m]).collect::<Vec<_>>(),
            &valid.iter().map(|&m| measured[m]).collect::<Vec<_>>(),
        );
        let r0 = self.segment_rotation_ref[0];
        let euler = euler_yxz_of(&(r0.transpose() * rotation * r0));
        let origin = rotation * self.segment_origin_ref[0] + translation;
        q[..3].copy_from_slice(origin.as_slice());
        q[3..6].copy_from_slice(&euler);
        q
    }

    /// Gauss–Newton normal equations at `q` for the markers with `valid[m]`: writes
    /// `normal = JᵀJ` (row-major, `n_param²`) and `gradient = Jᵀr`, returns `½|r|²`.
    ///
    /// Each marker's 3 × n_param Jacobian block is built and folded in at once, and only
    /// its non-zero columns (the root and the joints at or below its segments) are visited,
    /// so the dense Jacobian is never stored.
    pub fn normal_equations(
        &self,
        q: &[f64],
        measured: &[Vector3<f64>],
        valid: &[bool],
        normal: &mut [f64],
        gradient: &mut [f64],
    ) -> f64 {
        let n_param = self.n_param();
        let pose = self.pose(q);
        normal.iter_mut().for_each(|v| *v = 0.0);
        gradient.iter_mut().for_each(|v| *v = 0.0);
        let mut cost = 0.0;
        let mut block = [[0.0f64; 3]; 21];
        let mut start = 0;
        while start < self.links.len() {
            let marker = self.links[start].marker;
            let mut end = start;
            while end < self.links.len() && self.links[end].marker == marker {
                end += 1;
            }
            if !valid[marker] {
                start = end;
                continue;
            }
            let top_segment = self.links[start..end]
                .iter()
                .map(|l| l.segment)
                .max()
                .unwrap_or(0);
            let n_col = 6 + 3 * top_segment;
            for col in block.iter_mut().take(n_col) {
                *col = [0.0; 3];
            }
            let mut residual = -measured[marker];
            for link in &self.links[start..end] {
                let s = link.segment;
                let w = link.weight;
                let p = pose.origins[s] + pose.rotations[s] * link.local;
                residual += w * p;
                for d in 0..3 {
                    block[d][d] += w;
                }
                for j in 0..=s {
                    let arm = p - pose.origins[j];
                    for (e, axis) in pose.axes[j].iter().enumerate() {
                        let dp = axis.cross(&arm) * w;
                        let col = &mut block[3 + 3 * j + e];
                        col[0] += dp.x;
                        col[1] += dp.y;
                        col[2] += dp.z;
                    }
                }
            }
            cost += 0.5 * residual.norm_squared();
            for a in 0..n_col {
                let ba = block[a];
                gradient[a] += ba[0] * residual.x + ba[1] * residual.y + ba[2] * residual.z;
                for b in 0..=a {
                    let bb = block[b];
                    normal[a * n_param + b] += ba[0] * bb[0] + ba[1] * bb[1] + ba[2] * bb[2];
                }
            }
            start = end;
        }
        for a in 0..n_param {
            for b in 0..a {
                normal[b * n_param + a] = normal[a * n_param + b];
            }
        }
        cost
    }

    /// Fits one frame by Levenberg–Marquardt, starting from and overwriting `q`.
    pub fn fit_frame(
        &self,
        measured: &[Vector3<f64>],
        q: &mut [f64],
        options: &FitOptions,
    ) -> FrameFit {
        let valid: Vec<bool> = measured
            .iter()
            .map(|p| p.iter().all(|v| v.is_finite()))
            .collect();
        let n_valid = valid.iter().filter(|v| **v).count();
        let n = self.n_param();
        let mut normal = vec![0.0; n * n];
        let mut gradient = vec![0.0; n];
        let mut trial_normal = vec![0.0; n * n];
        let mut trial_gradient = vec![0.0; n];
        let mut damped = vec![0.0; n * n];
        let mut step = vec![0.0; n];
        let mut trial = vec![0.0; n];
        let mut cost = self.normal_equations(q, measured, &valid, &mut normal, &mut gradient);
        let max_diag = (0..n).map(|i| normal[i * n + i]).fold(0.0, f64::max);
        let mut mu = 1e-6 * max_diag.max(1e-12);
        let mut nu = 2.0;
        let mut iterations = 0;
        let mut converged = false;
        while iterations < options.max_iterations {
            if gradient.iter().fold(0.0f64, |m, g| m.max(g.abs())) <= options.gradient_tolerance {
                converged = true;
                break;
            }
            iterations += 1;
            damped.copy_from_slice(&normal);
            for i in 0..n {
                damped[i * n + i] += mu * normal[i * n + i].max(1e-12);
            }
            for i in 0..n {
                step[i] = -gradient[i];
            }
            if !cholesky_solve(&mut damped, &mut step, n) {
                mu *= nu;
                nu *= 2.0;
                continue;
            }
            let q_norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            let step_norm = step.iter().map(|v| v * v).sum::<f64>().sqrt();
            if step_norm <= options.step_tolerance * (q_norm + options.step_tolerance) {
                converged = true;
                break;
            }
            for i in 0..n {
                trial[i] = q[i] + step[i];
            }
            let trial_cost = self.normal_equations(
                &trial,
                measured,
                &valid,
                &mut trial_normal,
                &mut trial_gradient,
            );
            let mut predicted = 0.0;
            for i in 0..n {
                predicted +=
                    0.5 * step[i] * (mu * normal[i * n + i].max(1e-12) * step[i] - gradient[i]);
            }
            let rho = (cost - trial_cost) / predicted.max(1e-300);
            if trial_cost < cost && rho > 0.0 {
                q.copy_from_slice(&trial);
                std::mem::swap(&mut normal, &mut trial_normal);
                std::mem::swap(&mut gradient, &mut trial_gradient);
                let improvement = cost - trial_cost;
                cost = trial_cost;
                mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
                if improvement <= options.relative_cost_tolerance * cost {
                    converged = true;
                    break;
                }
            } else {
                mu *= nu;
                nu *= 2.0;
                if mu > 1e30 {
                    // No step reduces the cost: we are at a minimum to rounding error.
                    converged = true;
                    break;
                }
            }
        }
        FrameFit {
            iterations,
            cost,
            converged,
            n_valid,
        }
    }

    /// Fits every frame of a trial. `frames[f]` holds the 70 measured positions of frame `f`
    /// (metres, `NaN` if missing). `template` is the posture the model was built from.
    pub fn fit_trial(
        &self,
        template: &[Vector3<f64>],
        frames: &[Vec<Vector3<f64>>],
        options: &FitOptions,
    ) -> Result<TrialFit, FitError> {
        let needed = self.n_param().div_ceil(3) + 1;
        let mut params = Vec::with_capacity(frames.len());
        let mut errors = Vec::with_capacity(frames.len());
        let mut iterations = Vec::with_capacity(frames.len());
        let mut q = Vec::new();
        let mut modelled = vec![Vector3::zeros(); self.n_marker];
        for (f, measured) in frames.iter().enumerate() {
            let n_valid = measured
                .iter()
                .filter(|p| p.iter().all(|v| v.is_finite()))
                .count();
            if n_valid < needed {
                return Err(FitError::TooFewMarkers {
                    frame: f,
                    n_valid,
                    model: self.kind,
                    needed,
                });
            }
            if f == 0 {
                q = self.rigid_start(template, measured);
            }
            let fit = self.fit_frame(measured, &mut q, options);
            iterations.push(fit.iterations);
            self.marker_positions(&q, &mut modelled);
            errors.push(
                modelled
                    .iter()
                    .zip(measured)
                    .map(|(a, b)| (a - b).norm())
                    .collect::<Vec<f64>>(),
            );
            params.push(q.clone());
        }
        Ok(TrialFit {
            kind: self.kind,
            params,
            errors,
            iterations,
        })
    }
}

/// Outcome of one frame's fit.
#[derive(Debug, Clone, Copy)]
pub struct FrameFit {
    /// Iterations used.
    pub iterations: usize,
    /// Half the sum of squared residuals (m²).
    pub cost: f64,
    /// Whether a stopping test was met before the iteration limit.
    pub converged: bool,
    /// Markers used.
    pub n_valid: usize,
}

/// Result of fitting a model to every frame of a trial.
#[derive(Debug, Clone)]
pub struct TrialFit {
    /// The model.
    pub kind: ModelKind,
    /// Parameters of each frame (see [`LrbModel`] for the layout).
    pub params: Vec<Vec<f64>>,
    /// Position error (distance between modelled and measured, metres) of each marker at
    /// each frame; `NaN` where the marker is missing.
    pub errors: Vec<Vec<f64>>,
    /// Solver iterations per frame.
    pub iterations: Vec<usize>,
}

impl TrialFit {
    /// Joint angles `[flexion (Y), lateral bending (X), axial rotation (Z)]` of each ball
    /// joint (bottom-up) at frame `f`, radians, relative to the template posture.
    pub fn joint_angles(&self, f: usize) -> Vec<[f64; 3]> {
        let q = &self.params[f];
        (1..self.kind.n_segment())
            .map(|i| [q[3 + 3 * i], q[4 + 3 * i], q[5 + 3 * i]])
            .collect()
    }

    /// Mean position error over the markers present at frame `f` (metres).
    pub fn mean_error(&self, f: usize) -> f64 {
        let (sum, n) = self.errors[f]
            .iter()
            .filter(|e| e.is_finite())
            .fold((0.0, 0usize), |(s, n), e| (s + e, n + 1));
        sum / n.max(1) as f64
    }

    /// Sum of the position errors at frame `f` (metres).
    pub fn summed_error(&self, f: usize) -> f64 {
        self.errors[f].iter().filter(|e| e.is_finite()).sum()
    }

    /// Total angular displacement at frame `f`: per axis `[Y, X, Z]`, the sum over joints of
    /// the absolute joint angle (radians). `[flexion sum, extension sum]` split of Y is given
    /// by [`TrialFit::flexion_extension`].
    pub fn total_angular_displacement(&self, f: usize) -> [f64; 3] {
        let mut total = [0.0; 3];
        for a in self.joint_angles(f) {
            for k in 0..3 {
                total[k] += a[k].abs();
            }
        }
        total
    }

    /// Sums over joints of the positive (flexion) and negative (extension) parts of the Y
    /// angle at frame `f`, both as non-negative radians.
    pub fn flexion_extension(&self, f: usize) -> [f64; 2] {
        let mut out = [0.0; 2];
        for a in self.joint_angles(f) {
            out[0] += a[0].max(0.0);
            out[1] += (-a[0]).max(0.0);
        }
        out
    }
}

/// Solves `A x = b` in place for a symmetric positive-definite `A` (row-major `n × n`,
/// overwritten by its Cholesky factor; `b` becomes `x`). Returns false if `A` is not
/// positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = v / d;
        }
    }
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= a[i * n + k] * b[k];
        }
        b[i] = v / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= a[k * n + i] * b[k];
        }
        b[i] = v / a[i * n + i];
    }
    true
}

/// Best rotation `R` and translation `t` with `R a_i + t ≈ b_i` (Kabsch, via SVD).
pub fn kabsch(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> (Matrix3<f64>, Vector3<f64>) {
    let n = a.len().max(1) as f64;
    let ca = a.iter().sum::<Vector3<f64>>() / n;
    let cb = b.iter().sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::zeros();
    for (p, q) in a.iter().zip(b) {
        h += (p - ca) * (q - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return (Matrix3::identity(), cb - ca);
    };
    let v = v_t.transpose();
    let mut d = Matrix3::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = v * d * u.transpose();
    (r, cb - r * ca)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::neutral_grid;

    #[test]
    fn euler_round_trip() {
        let angles = [0.3, -0.2, 1.1];
        let back = euler_yxz_of(&euler_yxz(angles));
        for k in 0..3 {
            assert!((angles[k] - back[k]).abs() < 1e-14);
        }
    }

    #[test]
    fn template_params_reproduce_the_template() {
        let template = neutral_grid();
        for kind in ModelKind::ALL {
            let model = LrbModel::new(kind, &template).unwrap();
            let mut out = vec![Vector3::zeros(); 70];
            model.marker_positions(&model.reference_params(), &mut out);
            for (a, b) in out.iter().zip(&template) {
                assert!((a - b).norm() < 1e-12, "{kind}");
            }
        }
    }

    #[test]
    fn segment_frames_point_forward_left_up() {
        let template = neutral_grid();
        let model = LrbModel::new(ModelKind::M1, &template).unwrap();
        let r = model.segment_rotation_ref[0];
        // The synthetic data are OpenSim-style: x forward, y up, z right.
        assert!(r.column(0).dot(&Vector3::x()) > 0.9);
        assert!(r.column(1).dot(&-Vector3::z()) > 0.9);
        assert!(r.column(2).dot(&Vector3::y()) > 0.9);
    }

    #[test]
    fn normal_equations_match_the_dense_jacobian() {
        let template = neutral_grid();
        for kind in ModelKind::ALL {
            let model = LrbModel::new(kind, &template).unwrap();
            let mut q = model.reference_params();
            for (i, v) in q.iter_mut().enumerate() {
                *v += 0.03 * ((i as f64) * 1.3).cos();
            }
            let measured: Vec<Vector3<f64>> = template
                .iter()
                .enumerate()
                .map(|(m, p)| p + Vector3::new(0.001 * (m as f64).sin(), 0.0, 0.002))
                .collect();
            let mut valid = vec![true; 70];
            valid[5] = false;
            let mut k = 0;
            let rows: Vec<Option<usize>> = valid
                .iter()
                .map(|&v| {
                    if v {
                        k += 1;
                        Some(k - 1)
                    } else {
                        None
                    }
                })
                .collect();
            let p = model.n_param();
            let mut r = DVector::zeros(3 * 69);
            let mut jac = DMatrix::zeros(3 * 69, p);
            model.residual_and_jacobian(&q, &measured, &rows, &mut r, &mut jac);
            let jtj = jac.tr_mul(&jac);
            let jtr = jac.tr_mul(&r);
            let mut normal = vec![0.0; p * p];
            let mut gradient = vec![0.0; p];
            let cost = model.normal_equations(&q, &measured, &valid, &mut normal, &mut gradient);
            assert!((cost - 0.5 * r.norm_squared()).abs() < 1e-15);
            for a in 0..p {
                assert!((gradient[a] - jtr[a]).abs() < 1e-13, "{kind}");
                for b in 0..p {
                    assert!((normal[a * p + b] - jtj[(a, b)]).abs() < 1e-12, "{kind}");
                }
            }
        }
    }

    #[test]
    fn cholesky_solves_a_small_system() {
        let mut a = vec![4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let mut b = vec![
            4.0 * x[0] + 2.0 * x[1] + 0.6 * x[2],
            2.0 * x[0] + 5.0 * x[1] + 1.0 * x[2],
            0.6 * x[0] + 1.0 * x[1] + 3.0 * x[2],
        ];
        assert!(cholesky_solve(&mut a, &mut b, 3));
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
        let mut singular = vec![1.0, 1.0, 1.0, 1.0];
        assert!(!cholesky_solve(&mut singular, &mut [1.0, 1.0], 2));
    }

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let template = neutral_grid();
        let model = LrbModel::new(ModelKind::M3, &template).unwrap();
        let mut q = model.reference_params();
        for (i, v) in q.iter_mut().enumerate().skip(3) {
            *v += 0.05 * ((i as f64) * 0.7).sin();
        }
        let measured = vec![Vector3::zeros(); 70];
        let rows: Vec<Option<usize>> = (0..70).map(Some).collect();
        let mut r = DVector::zeros(210);
        let mut jac = DMatrix::zeros(210, model.n_param());
        model.residual_and_jacobian(&q, &measured, &rows, &mut r, &mut jac);
        let h = 1e-6;
        for p in 0..model.n_param() {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[p] += h;
            qm[p] -= h;
            let mut rp = DVector::zeros(210);
            let mut rm = DVector::zeros(210);
            let mut scratch = DMatrix::zeros(210, model.n_param());
            model.residual_and_jacobian(&qp, &measured, &rows, &mut rp, &mut scratch);
            model.residual_and_jacobian(&qm, &measured, &rows, &mut rm, &mut scratch);
            let fd = (rp - rm) / (2.0 * h);
            let err = (fd - jac.column(p)).amax();
            assert!(err < 1e-8, "parameter {p}: {err}");
        }
    }
}
