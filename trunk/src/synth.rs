//! Synthetic walking trunks with a known truth.
//!
//! Axes and units are OpenSim's: x forward, y up, z to the right, metres. The neutral trunk
//! is a 7 × 5 grid on the back and on the front at the levels C7…S1 ([`neutral_grid`]), on a
//! sagittally curved spine (thoracic kyphosis, lumbar lordosis), with pelvis markers (`R.ASIS`,
//! `L.ASIS`, `R.PSIS`, `L.PSIS`, `V.Sacral`) and foot markers (`R.Heel`, `R.Midfoot.Sup`,
//! `R.Toe.Tip` and the left ones).
//!
//! Two kinds of truth:
//! * [`Truth::Rigid`]: the grid moves exactly as the linked-rigid-body model M1, M2, M3 or M6
//!   built from the neutral grid (see [`crate::lrb::fit`]), with gait-like joint angles; the
//!   parameters of every frame are returned, so a fit can be checked against them.
//! * [`Truth::Deformable`]: an 18-joint vertebral chain (S1 to C7, three intervertebral joints
//!   between adjacent grid rows) with trunk flexion, lateral bending and axial twist spread over
//!   the joints (bending mostly lumbar, twist mostly thoracic). Each grid row rides on the
//!   vertebra at its level, so no rigid model fits exactly.
//!
//! The gait pattern: walking at `speed` with a stride of `stride_period`; right heel strike at
//! `t = first_heel_strike + k·stride_period`, left half a stride later, toe-off at
//! `stance_fraction` of the stride after each heel strike. The pelvis progresses, bobs at
//! step frequency and rotates a few degrees; the trunk twists against the pelvis at stride
//! frequency, bends laterally at stride frequency and flexes at step frequency.
//!
//! Measurement noise: white Gaussian noise of SD `noise_sd` per coordinate on every marker,
//! plus an optional smooth soft-tissue artefact (`soft_tissue_sd`: per marker and axis, a sum
//! of the first two stride harmonics with random phases, scaled to that SD).

use crate::layout::{fitting_grid_names, grid_index, Side, N_COL, N_ROW};
use crate::lrb::fit::{euler_yxz, LrbModel};
use crate::lrb::ModelKind;
use crate::markers::MarkerData;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// What generates the synthetic markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Truth {
    /// A linked-rigid-body model.
    Rigid(ModelKind),
    /// The deformable vertebral chain.
    Deformable,
}

impl FromStr for Truth {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("deformable") {
            Ok(Truth::Deformable)
        } else {
            s.parse::<ModelKind>()
                .map(Truth::Rigid)
                .map_err(|_| format!("unknown truth {s:?} (expected M1, M2, M3, M6 or deformable)"))
        }
    }
}

impl fmt::Display for Truth {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Truth::Rigid(k) => write!(f, "{k}"),
            Truth::Deformable => f.write_str("deformable"),
        }
    }
}

/// Settings of the generator.
#[derive(Debug, Clone)]
pub struct SynthConfig {
    /// The generating truth.
    pub truth: Truth,
    /// SD of white noise per coordinate (m).
    pub noise_sd: f64,
    /// SD of the smooth soft-tissue artefact per coordinate (m).
    pub soft_tissue_sd: f64,
    /// Seed of the random numbers (noise, artefact phases).
    pub seed: u64,
    /// Sampling rate (Hz).
    pub rate: f64,
    /// Number of frames.
    pub n_frame: usize,
    /// Stride period (s).
    pub stride_period: f64,
    /// Walking speed (m/s).
    pub speed: f64,
    /// Time of the first right heel strike (s).
    pub first_heel_strike: f64,
    /// Stance duration as a fraction of the stride.
    pub stance_fraction: f64,
    /// Amplitudes of flexion, lateral bending and axial rotation (rad): per joint for a rigid
    /// truth, for the whole spine for the deformable one.
    pub amplitudes: [f64; 3],
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            truth: Truth::Deformable,
            noise_sd: 0.0,
            soft_tissue_sd: 0.0,
            seed: 1,
            rate: 100.0,
            n_frame: 400,
            stride_period: 1.1,
            speed: 1.3,
            first_heel_strike: 0.2,
            stance_fraction: 0.62,
            amplitudes: [3f64.to_radians(), 4f64.to_radians(), 6f64.to_radians()],
        }
    }
}

/// Generated data and its truth.
#[derive(Debug, Clone)]
pub struct Synthetic {
    /// The markers (grid, pelvis, feet), with noise.
    pub data: MarkerData,
    /// The neutral grid (70 positions, layout order): the natural template for fitting.
    pub template: Vec<Vector3<f64>>,
    /// For a rigid truth, the model parameters of every frame.
    pub truth_params: Option<Vec<Vec<f64>>>,
    /// Right heel-strike times (s).
    pub right_heel_strikes: Vec<f64>,
    /// Left heel-strike times (s).
    pub left_heel_strikes: Vec<f64>,
    /// Right toe-off times (s).
    pub right_toe_offs: Vec<f64>,
}

/// Height (y) of each grid row in the neutral posture, C7 first (m).
const ROW_HEIGHT: [f64; N_ROW] = [1.45, 1.39, 1.32, 1.25, 1.17, 1.08, 0.98];
/// Fore-aft position (x) of the back surface on the midline, per row (m).
const ROW_BACK_X: [f64; N_ROW] = [-0.060, -0.095, -0.115, -0.115, -0.100, -0.075, -0.090];
/// Trunk depth (front − back) per row (m).
const ROW_DEPTH: [f64; N_ROW] = [0.13, 0.21, 0.24, 0.25, 0.23, 0.21, 0.19];
/// Lateral positions (z) of the columns; column 1 is on the left (m).
const COLUMN_Z: [f64; N_COL] = [-0.08, -0.04, 0.0, 0.04, 0.08];

/// The 70 grid positions of the neutral posture, in [`crate::layout`] order.
pub fn neutral_grid() -> Vec<Vector3<f64>> {
    let mut out = vec![Vector3::zeros(); 2 * N_ROW * N_COL];
    for r in 0..N_ROW {
        for (c, &z) in COLUMN_Z.iter().enumerate() {
            let side = (z / 0.08) * (z / 0.08);
            let back_x = ROW_BACK_X[r] + 0.012 * side;
            let front_x = ROW_BACK_X[r] + ROW_DEPTH[r] - 0.025 * side;
            out[grid_index(Side::Back, r, c)] = Vector3::new(back_x, ROW_HEIGHT[r], z);
            out[grid_index(Side::Front, r, c)] = Vector3::new(front_x, ROW_HEIGHT[r] - 0.01, z);
        }
    }
    out
}

/// Maps a vector from the thesis's trunk axes (x forward, y left, z up) to OpenSim axes.
fn thesis_to_opensim() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)
}

/// Names of the non-grid markers, in output order.
const EXTRA_NAMES: [&str; 11] = [
    "R.ASIS",
    "L.ASIS",
    "R.PSIS",
    "L.PSIS",
    "V.Sacral",
    "R.Heel",
    "R.Midfoot.Sup",
    "R.Toe.Tip",
    "L.Heel",
    "L.Midfoot.Sup",
    "L.Toe.Tip",
];

fn pelvis_neutral() -> [Vector3<f64>; 5] {
    let s1 = ROW_BACK_X[6];
    [
        Vector3::new(s1 + 0.22, 0.95, 0.12),
        Vector3::new(s1 + 0.22, 0.95, -0.12),
        Vector3::new(s1 + 0.01, 1.00, 0.045),
        Vector3::new(s1 + 0.01, 1.00, -0.045),
        Vector3::new(s1 - 0.005, 0.97, 0.0),
    ]
}

/// Pelvis motion at time `t`: displacement of the S1 centre from neutral and the rotation
/// (thesis axes, Y-X-Z: tilt, obliquity, rotation) about it.
fn pelvis_motion(config: &SynthConfig, t: f64) -> (Vector3<f64>, [f64; 3]) {
    let phase = 2.0 * PI * (t - config.first_heel_strike) / config.stride_period;
    let displacement = Vector3::new(
        config.speed * t,
        0.015 * (2.0 * phase).cos(),
        0.02 * phase.sin(),
    );
    let angles = [
        1.5f64.to_radians() * (2.0 * phase + 0.4).sin(),
        3f64.to_radians() * (phase + 0.3).sin(),
        4f64.to_radians() * phase.sin(),
    ];
    (displacement, angles)
}

/// Trunk pattern (flexion, lateral bending, axial rotation) at time `t`, unit amplitudes
/// scaled by `amplitudes`; `lag` shifts the phase (rad).
fn trunk_pattern(config: &SynthConfig, t: f64, lag: f64) -> [f64; 3] {
    let phase = 2.0 * PI * (t - config.first_heel_strike) / config.stride_period - lag;
    [
        config.amplitudes[0] * (0.4 + (2.0 * phase + 1.0).sin()),
        config.amplitudes[1] * (phase + 0.5).sin(),
        -config.amplitudes[2] * phase.sin(),
    ]
}

/// Foot marker positions (heel, midfoot, toe) of one side at time `t`. `offset` is the
/// side's first heel strike.
///
/// The foot is a rigid triangle in its own sagittal frame (heel at the origin, midfoot
/// 9 cm forward and 4 cm up, toe 20 cm forward and 1 cm down). Stance: the heel lands toes-up
/// (15°) and the foot rotates flat about the heel over the first 10 % of the stride, stays
/// flat, then rotates about the toe (heel rise, up to 34°) over the last 20 % of stance.
/// Swing: the heel travels one stride length; it rises and falls back over the first 55 % of
/// swing (peak clearance early, as in real walking) while the foot pitches from toes-down to
/// toes-up, so the midfoot's fastest drop is the foot slap just after heel strike.
fn foot_markers(config: &SynthConfig, t: f64, offset: f64, z: f64) -> [Vector3<f64>; 3] {
    let period = config.stride_period;
    let k = ((t - offset) / period).floor();
    let s = (t - offset) / period - k; // 0 at heel strike
    let stance = config.stance_fraction;
    let heel_strike_x = |k: f64| config.speed * (offset + k * period) + 0.25;
    let points = [(0.0, 0.0), (0.09, 0.04), (0.2, -0.01)];
    let toe_local = points[2];
    let rotate = |p: f64, dx: f64, dy: f64| {
        let (sp, cp) = p.sin_cos();
        (dx * cp - dy * sp, dx * sp + dy * cp)
    };
    let ground = 0.03;
    let max_heel_rise = -0.6;
    // Heel position at toe-off (foot pitched about the toe) for the stance at `x`.
    let heel_at_toe_off = |x: f64| {
        let toe = (x + toe_local.0, ground + toe_local.1);
        let (dx, dy) = rotate(max_heel_rise, -toe_local.0, -toe_local.1);
        (toe.0 + dx, toe.1 + dy)
    };
    let place = |heel: (f64, f64), pitch: f64| -> [Vector3<f64>; 3] {
        points.map(|(dx, dy)| {
            let (rx, ry) = rotate(pitch, dx, dy);
            Vector3::new(heel.0 + rx, heel.1 + ry, z)
        })
    };
    if s < stance {
        let x = heel_strike_x(k);
        if s < 0.1 {
            place((x, ground), 0.26 * (1.0 - s / 0.1).powi(2))
        } else if s > stance - 0.2 {
            let pitch = max_heel_rise * ((s - (stance - 0.2)) / 0.2).powi(2);
            let toe = (x + toe_local.0, ground + toe_local.1);
            points.map(|(dx, dy)| {
                let (rx, ry) = rotate(pitch, dx - toe_local.0, dy - toe_local.1);
                Vector3::new(toe.0 + rx, toe.1 + ry, z)
            })
        } else {
            place((x, ground), 0.0)
        }
    } else {
        let u = (s - stance) / (1.0 - stance);
        let start = heel_at_toe_off(heel_strike_x(k));
        let end = (heel_strike_x(k + 1.0), ground);
        let w = 0.5 - 0.5 * (PI * u).cos();
        let bump = if u < 0.55 {
            0.08 * (PI * u / 0.55).sin().powi(2)
        } else {
            0.0
        };
        let heel = (
            start.0 + (end.0 - start.0) * w,
            start.1 + (end.1 - start.1) * w + bump,
        );
        place(heel, max_heel_rise + (0.26 - max_heel_rise) * u)
    }
}

/// Generates a synthetic trial.
pub fn generate(config: &SynthConfig) -> Synthetic {
    let template = neutral_grid();
    let p = thesis_to_opensim();
    let pelvis0 = pelvis_neutral();
    let n_grid = template.len();
    let mut names = fitting_grid_names();
    names.extend(EXTRA_NAMES.iter().map(|s| s.to_string()));
    let n_marker = names.len();
    let times: Vec<f64> = (0..config.n_frame)
        .map(|f| f as f64 / config.rate)
        .collect();
    let mut positions = Vec::with_capacity(config.n_frame * n_marker);
    let mut truth_params = Vec::new();
    // Spine line: vertebral centres 5 cm in front of the back midline, 19 vertebrae S1..C7.
    let row_centre = |r: usize| -> Vector3<f64> {
        template[grid_index(Side::Back, r, 2)] + Vector3::new(0.05, 0.0, 0.0)
    };
    let n_vertebra = 3 * (N_ROW - 1) + 1;
    let vertebra_centre: Vec<Vector3<f64>> = (0..n_vertebra)
        .map(|v| {
            let lower_row = N_ROW - 1 - v / 3;
            let frac = (v % 3) as f64 / 3.0;
            if frac == 0.0 {
                row_centre(lower_row)
            } else {
                row_centre(lower_row) * (1.0 - frac) + row_centre(lower_row - 1) * frac
            }
        })
        .collect();
    // Distribution of each motion over the 18 joints (bottom-up): flexion and lateral bending
    // mostly lumbar, axial twist mostly thoracic. Each column sums to 1.
    let n_joint = n_vertebra - 1;
    let weights: Vec<[f64; 3]> = {
        let raw: Vec<[f64; 3]> = (0..n_joint)
            .map(|j| {
                let u = (j as f64 + 0.5) / n_joint as f64; // 0 at S1, 1 at C7
                [
                    1.0 + 1.5 * (-((u - 0.15) / 0.2).powi(2)).exp(),
                    1.0 + 1.0 * (-((u - 0.2) / 0.25).powi(2)).exp(),
                    0.5 + 2.0 * (-((u - 0.65) / 0.25).powi(2)).exp(),
                ]
            })
            .collect();
        let mut sums = [0.0; 3];
        for w in &raw {
            for k in 0..3 {
                sums[k] += w[k];
            }
        }
        raw.iter()
            .map(|w| [w[0] / sums[0], w[1] / sums[1], w[2] / sums[2]])
            .collect()
    };
    let rigid_model = match config.truth {
        Truth::Rigid(kind) => {
            Some(LrbModel::new(kind, &template).expect("the neutral grid is valid"))
        }
        Truth::Deformable => None,
    };
    let mut frame = vec![Vector3::zeros(); n_marker];
    let mut grid = vec![Vector3::zeros(); n_grid];
    for &t in &times {
        let (displacement, pelvis_angles) = pelvis_motion(config, t);
        let pelvis_rotation = p * euler_yxz(pelvis_angles) * p.transpose();
        let s1 = row_centre(N_ROW - 1);
        // Affine map of the pelvis (and root): x -> a x + b.
        let (pelvis_a, pelvis_b) = match &rigid_model {
            Some(model) => {
                let mut q = model.reference_params();
                for k in 0..3 {
                    q[k] += displacement[k];
                }
                q[3..6].copy_from_slice(&pelvis_angles);
                for j in 1..model.kind.n_segment() {
                    let a = trunk_pattern(config, t, 0.3 * j as f64);
                    q[3 + 3 * j..6 + 3 * j].copy_from_slice(&a);
                }
                model.marker_positions(&q, &mut grid);
                let pose = model.pose(&q);
                let a = pose.rotations[0] * model.segment_rotation_ref[0].transpose();
                let b = pose.origins[0] - a * model.segment_origin_ref[0];
                truth_params.push(q);
                (a, b)
            }
            None => {
                let a = pelvis_rotation;
                let b = s1 + displacement - a * s1;
                let total = trunk_pattern(config, t, 0.0);
                // Vertebra transforms, bottom-up.
                let mut va = vec![a; n_vertebra];
                let mut vb = vec![b; n_vertebra];
                for j in 0..n_joint {
                    let angles = [
                        weights[j][0] * total[0],
                        weights[j][1] * total[1],
                        weights[j][2] * total[2],
                    ];
                    let r = p * euler_yxz(angles) * p.transpose();
                    let pivot = (vertebra_centre[j] + vertebra_centre[j + 1]) * 0.5;
                    va[j + 1] = va[j] * r;
                    vb[j + 1] = va[j] * (pivot - r * pivot) + vb[j];
                }
                for (m, g) in grid.iter_mut().enumerate() {
                    let row = (m % (N_ROW * N_COL)) / N_COL;
                    let v = 3 * (N_ROW - 1 - row);
                    *g = va[v] * template[m] + vb[v];
                }
                (a, b)
            }
        };
        frame[..n_grid].copy_from_slice(&grid);
        for (k, p0) in pelvis0.iter().enumerate() {
            frame[n_grid + k] = pelvis_a * p0 + pelvis_b;
        }
        let right = foot_markers(config, t, config.first_heel_strike, 0.09);
        let left = foot_markers(
            config,
            t,
            config.first_heel_strike + 0.5 * config.stride_period,
            -0.09,
        );
        frame[n_grid + 5..n_grid + 8].copy_from_slice(&right);
        frame[n_grid + 8..n_grid + 11].copy_from_slice(&left);
        positions.extend_from_slice(&frame);
    }
    add_noise(config, &times, n_marker, &mut positions);
    let end = times.last().copied().unwrap_or(0.0);
    let events = |offset: f64| -> Vec<f64> {
        let mut out = Vec::new();
        let mut k = ((0.0 - offset) / config.stride_period).ceil();
        loop {
            let t = offset + k * config.stride_period;
            if t > end {
                break;
            }
            if t >= 0.0 {
                out.push(t);
            }
            k += 1.0;
        }
        out
    };
    let hs = config.first_heel_strike;
    Synthetic {
        data: MarkerData {
            names,
            rate: config.rate,
            times,
            positions,
            source: format!("synthetic ({} truth)", config.truth),
        },
        template,
        truth_params: rigid_model.map(|_| truth_params),
        right_heel_strikes: events(hs),
        left_heel_strikes: events(hs + 0.5 * config.stride_period),
        right_toe_offs: events(hs + config.stance_fraction * config.stride_period),
    }
}

/// A standard normal sample (Box–Muller).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn add_noise(config: &SynthConfig, times: &[f64], n_marker: usize, positions: &mut [Vector3<f64>]) {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    if config.soft_tissue_sd > 0.0 {
        // Per marker and axis: a1 sin(ωt + φ1) + a2 sin(2ωt + φ2) with a1² + a2² = 2 sd².
        let omega = 2.0 * PI / config.stride_period;
        let params: Vec<[f64; 4]> = (0..3 * n_marker)
            .map(|_| {
                let share: f64 = rng.gen();
                let a1 = config.soft_tissue_sd * (2.0 * share).sqrt();
                let a2 = config.soft_tissue_sd * (2.0 * (1.0 - share)).sqrt();
                [
                    a1,
                    rng.gen::<f64>() * 2.0 * PI,
                    a2,
                    rng.gen::<f64>() * 2.0 * PI,
                ]
            })
            .collect();
        for (f, &t) in times.iter().enumerate() {
            for m in 0..n_marker {
                for d in 0..3 {
                    let [a1, p1, a2, p2] = params[3 * m + d];
                    positions[f * n_marker + m][d] +=
                        a1 * (omega * t + p1).sin() + a2 * (2.0 * omega * t + p2).sin();
                }
            }
        }
    }
    if config.noise_sd > 0.0 {
        for p in positions.iter_mut() {
            for d in 0..3 {
                p[d] += config.noise_sd * standard_normal(&mut rng);
            }
        }
    }
}

/// The grid frames (70 positions each, layout order) of marker data, or an error naming the
/// missing grid markers.
pub fn grid_frames(
    data: &MarkerData,
) -> Result<Vec<Vec<Vector3<f64>>>, crate::markers::MarkerError> {
    let indices = data.require(&fitting_grid_names())?;
    Ok((0..data.n_frame())
        .map(|f| indices.iter().map(|&i| data.position(f, i)).collect())
        .collect())
}

/// A static standing trial: the neutral posture (grid, pelvis, feet flat) held for
/// `config.n_frame` frames, with the configured noise. Its mean grid is a near noise-free
/// template for fitting the walking trial generated with the same settings.
pub fn generate_static(config: &SynthConfig) -> MarkerData {
    let template = neutral_grid();
    let mut names = fitting_grid_names();
    names.extend(EXTRA_NAMES.iter().map(|s| s.to_string()));
    let mut frame: Vec<Vector3<f64>> = template.clone();
    frame.extend(pelvis_neutral());
    for z in [0.09, -0.09] {
        for (dx, dy) in [(0.0, 0.0), (0.09, 0.04), (0.2, -0.01)] {
            frame.push(Vector3::new(0.25 + dx, 0.03 + dy, z));
        }
    }
    let n_marker = names.len();
    let times: Vec<f64> = (0..config.n_frame)
        .map(|f| f as f64 / config.rate)
        .collect();
    let mut positions = Vec::with_capacity(config.n_frame * n_marker);
    for _ in 0..config.n_frame {
        positions.extend_from_slice(&frame);
    }
    // A different stream from the walking trial's noise.
    let noise_config = SynthConfig {
        seed: config.seed ^ 0x5eed_57a7,
        ..config.clone()
    };
    add_noise(&noise_config, &times, n_marker, &mut positions);
    MarkerData {
        names,
        rate: config.rate,
        times,
        positions,
        source: "synthetic static trial".into(),
    }
}
