//! The 33 segment Euler angles of the thesis's RMS_ang (6.2.1.1, equation 6.1), and target
//! motions of them over normalised time.
//!
//! **Segments** ([`SEGMENTS`]): thorax, abdomen, pelvis, right and left thigh, shank, hind foot
//! and fore foot: 11 segments × 3 angles = 33.
//!
//! **Sequence**: each segment's orientation relative to the ground frame (x forward, y up,
//! z right) as body-fixed Z-X'-Y'' angles, `R = Rz(a)·Rx(b)·Ry(c)`: `a` flexion-extension
//! (about z), then `b` lateral bending / obliquity (about the once-rotated x), then `c` axial
//! rotation (about the twice-rotated y). This is the trunk's joint sequence of DESIGN.md
//! (flexion-extension, lateral bending, axial rotation: the thesis's Y-X-Z in its z-up marker
//! frame) and gait2392's pelvis sequence, so the pelvis's angles are exactly `pelvis_tilt`,
//! `pelvis_list`, `pelvis_rotation`. The decomposition is singular at `b = ±90°` (a segment
//! lying on its side), far from walking.
//!
//! Angles are kept in radians; [`SegmentAngles`] is `[[a, b, c]; 11]` in [`SEGMENTS`] order.

use model_ir::tree::Mat3;

/// The segments of RMS_ang, in the order of [`SegmentAngles`].
pub const SEGMENTS: [&str; 11] = [
    "thorax",
    "abdomen",
    "pelvis",
    "thigh_r",
    "thigh_l",
    "shank_r",
    "shank_l",
    "hindfoot_r",
    "hindfoot_l",
    "forefoot_r",
    "forefoot_l",
];

/// Names of the three angles of each segment, in order: about z, then x, then y.
pub const AXES: [&str; 3] = ["z", "x", "y"];

/// Number of angles in RMS_ang.
pub const N_ANGLES: usize = 3 * SEGMENTS.len();

/// Z-X-Y Euler angles (rad) of every segment of [`SEGMENTS`].
pub type SegmentAngles = [[f64; 3]; 11];

/// Body-fixed Z-X'-Y'' angles `[a, b, c]` (rad) of a rotation `R = Rz(a)·Rx(b)·Ry(c)`
/// (row-major, body to ground). `b` is in `[−π/2, π/2]`, `a` and `c` in `(−π, π]`.
///
/// From `R = Rz Rx Ry`: `R[2][1] = sin b`, `R[0][1] = −sin a cos b`, `R[1][1] = cos a cos b`,
/// `R[2][0] = −cos b sin c`, `R[2][2] = cos b cos c`.
pub fn euler_zxy(r: &Mat3) -> [f64; 3] {
    let b = r[2][1].clamp(-1.0, 1.0).asin();
    let a = (-r[0][1]).atan2(r[1][1]);
    let c = (-r[2][0]).atan2(r[2][2]);
    [a, b, c]
}

/// The rotation `Rz(a)·Rx(b)·Ry(c)` (row-major).
pub fn rotation_zxy(angles: [f64; 3]) -> Mat3 {
    let (sa, ca) = angles[0].sin_cos();
    let (sb, cb) = angles[1].sin_cos();
    let (sc, cc) = angles[2].sin_cos();
    [
        [ca * cc - sa * sb * sc, -sa * cb, ca * sc + sa * sb * cc],
        [sa * cc + ca * sb * sc, ca * cb, sa * sc - ca * sb * cc],
        [-cb * sc, sb, cb * cc],
    ]
}

/// `x − y` wrapped into `(−π, π]`.
#[inline]
pub fn angle_difference(x: f64, y: f64) -> f64 {
    let d = (x - y).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// The 33 wrapped differences `θ − θ_target` (rad), angle by angle.
pub fn angle_differences(angles: &SegmentAngles, target: &SegmentAngles) -> SegmentAngles {
    std::array::from_fn(|s| std::array::from_fn(|k| angle_difference(angles[s][k], target[s][k])))
}

/// RMS (rad) of 33 differences, as [`angle_differences`] gives them.
pub fn rms_of(differences: &SegmentAngles) -> f64 {
    let mut sum = 0.0;
    for d in differences.iter().flatten() {
        sum += d * d;
    }
    (sum / N_ANGLES as f64).sqrt()
}

/// RMS (rad) of the 33 wrapped differences `θ − θ_target` (equation 6.1).
pub fn rms_difference(angles: &SegmentAngles, target: &SegmentAngles) -> f64 {
    rms_of(&angle_differences(angles, target))
}

/// The segment angles of the left-right mirror image of a posture: reflecting through the
/// sagittal (x-y) plane keeps rotations about z and negates those about x and y, and the
/// right and left segments swap.
pub fn mirrored(angles: &SegmentAngles) -> SegmentAngles {
    let mut out = *angles;
    for (i, name) in SEGMENTS.iter().enumerate() {
        let from = match name.strip_suffix("_r") {
            Some(base) => index_of(&format!("{base}_l")),
            None => match name.strip_suffix("_l") {
                Some(base) => index_of(&format!("{base}_r")),
                None => i,
            },
        };
        let a = angles[from];
        out[i] = [a[0], -a[1], -a[2]];
    }
    out
}

fn index_of(name: &str) -> usize {
    SEGMENTS
        .iter()
        .position(|s| *s == name)
        .expect("every side has its counterpart")
}

/// Segment angles over normalised time `τ ∈ [0, 1]` (0 at the start of the simulation, 1 at
/// its final toe-off), linearly interpolated between rows and held constant outside them.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetMotion {
    phases: Vec<f64>,
    angles: Vec<SegmentAngles>,
}

/// A target motion that cannot be used, with where and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{place}: {message}")]
pub struct TargetError {
    /// `file`, `file:line` or `file:line:column`.
    pub place: String,
    pub message: String,
}

impl TargetMotion {
    /// The rows' phases.
    pub fn phases(&self) -> &[f64] {
        &self.phases
    }

    /// The rows' segment angles (rad).
    pub fn angles(&self) -> &[SegmentAngles] {
        &self.angles
    }

    /// One posture at every phase.
    pub fn constant(angles: SegmentAngles) -> Self {
        TargetMotion {
            phases: vec![0.0],
            angles: vec![angles],
        }
    }

    /// Rows of `(phase, angles)`: phases finite, in `[0, 1]` and strictly increasing, angles
    /// finite; at least one row.
    pub fn new(phases: Vec<f64>, angles: Vec<SegmentAngles>) -> Result<Self, String> {
        if phases.is_empty() || phases.len() != angles.len() {
            return Err(format!(
                "expected one row of angles per phase and at least one row, got {} phases and {} rows",
                phases.len(),
                angles.len()
            ));
        }
        for (i, p) in phases.iter().enumerate() {
            if !(p.is_finite() && (0.0..=1.0).contains(p)) {
                return Err(format!("phase {p} of row {} is not in [0, 1]", i + 1));
            }
            if i > 0 && *p <= phases[i - 1] {
                return Err(format!(
                    "phase {p} of row {} does not increase (previous {})",
                    i + 1,
                    phases[i - 1]
                ));
            }
        }
        if angles.iter().flatten().flatten().any(|a| !a.is_finite()) {
            return Err("the angles must be finite".to_string());
        }
        Ok(TargetMotion { phases, angles })
    }

    /// The angles at phase `tau` (clamped to the rows' range).
    pub fn at(&self, tau: f64) -> SegmentAngles {
        let p = &self.phases;
        if tau.is_nan() || tau <= p[0] {
            return self.angles[0];
        }
        let last = p.len() - 1;
        if tau >= p[last] {
            return self.angles[last];
        }
        let k = p.partition_point(|&x| x <= tau) - 1;
        let w = (tau - p[k]) / (p[k + 1] - p[k]);
        let (a0, a1) = (&self.angles[k], &self.angles[k + 1]);
        let mut out = [[0.0; 3]; 11];
        for s in 0..SEGMENTS.len() {
            for j in 0..3 {
                out[s][j] = a0[s][j] + w * angle_difference(a1[s][j], a0[s][j]);
            }
        }
        out
    }

    /// The mirror image of every row ([`mirrored`]).
    pub fn mirrored(&self) -> Self {
        TargetMotion {
            phases: self.phases.clone(),
            angles: self.angles.iter().map(mirrored).collect(),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.phases.len()
    }

    /// Whether there are no rows (never true for a constructed motion).
    pub fn is_empty(&self) -> bool {
        self.phases.is_empty()
    }

    /// Read a target motion from CSV text: a header `phase,<segment>_<axis>,...` with all 33
    /// angle columns of [`SEGMENTS`] × [`AXES`] in any order (for example `thorax_z`,
    /// `thigh_r_x`), then one row per phase, angles in degrees. Blank lines and lines starting
    /// with `#` are skipped. `file` names the source in errors.
    pub fn parse_csv(text: &str, file: &str) -> Result<Self, TargetError> {
        let err = |place: String, message: String| TargetError { place, message };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (header_no, header) = lines.next().ok_or_else(|| {
            err(
                file.to_string(),
                "empty: expected a header `phase,thorax_z,thorax_x,...`".to_string(),
            )
        })?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        if names.first() != Some(&"phase") {
            return Err(err(
                format!("{file}:{}:1", header_no + 1),
                format!(
                    "expected the first column to be `phase`, found `{}`",
                    names.first().unwrap_or(&"")
                ),
            ));
        }
        // Column of each (segment, axis).
        let mut column = [[usize::MAX; 3]; 11];
        for (c, name) in names.iter().enumerate().skip(1) {
            let slot = SEGMENTS.iter().enumerate().find_map(|(s, seg)| {
                let axis = name.strip_prefix(seg)?.strip_prefix('_')?;
                AXES.iter().position(|a| *a == axis).map(|k| (s, k))
            });
            match slot {
                Some((s, k)) if column[s][k] == usize::MAX => column[s][k] = c,
                Some(_) => {
                    return Err(err(
                        format!("{file}:{}:{}", header_no + 1, c + 1),
                        format!("column `{name}` appears twice"),
                    ))
                }
                None => {
                    return Err(err(
                        format!("{file}:{}:{}", header_no + 1, c + 1),
                        format!(
                            "unknown column `{name}`; expected <segment>_<axis> with segment one of {} and axis z, x or y",
                            SEGMENTS.join(", ")
                        ),
                    ))
                }
            }
        }
        let missing: Vec<String> = SEGMENTS
            .iter()
            .enumerate()
            .flat_map(|(s, seg)| {
                let column = &column;
                AXES.iter()
                    .enumerate()
                    .filter(move |(k, _)| column[s][*k] == usize::MAX)
                    .map(move |(_, a)| format!("{seg}_{a}"))
            })
            .collect();
        if !missing.is_empty() {
            return Err(err(
                format!("{file}:{}", header_no + 1),
                format!("missing angle columns: {}", missing.join(", ")),
            ));
        }
        let (mut phases, mut rows) = (Vec::new(), Vec::new());
        for (no, line) in lines {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() != names.len() {
                return Err(err(
                    format!("{file}:{}", no + 1),
                    format!(
                        "expected {} values as in the header, found {}",
                        names.len(),
                        cells.len()
                    ),
                ));
            }
            let value = |c: usize| -> Result<f64, TargetError> {
                cells[c]
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        err(
                            format!("{file}:{}:{}", no + 1, c + 1),
                            format!("expected a finite number, found `{}`", cells[c]),
                        )
                    })
            };
            phases.push(value(0)?);
            let mut a = [[0.0; 3]; 11];
            for s in 0..SEGMENTS.len() {
                for k in 0..3 {
                    a[s][k] = value(column[s][k])?.to_radians();
                }
            }
            rows.push(a);
        }
        TargetMotion::new(phases, rows).map_err(|m| err(file.to_string(), m))
    }
}
