//! Force elements of a musculoskeletal model as plain numbers: muscle paths, ground-contact
//! points and passive joint moments. The companion of [`crate::tree::Tree`]: `modelc` lowers a
//! model's `[[muscles]]`, `[[contacts]]` and `[[passive_moments]]` tables to this, generates
//! the path kinematics from it, and tests and exporters read it without the symbolic path.
//!
//! The parameters are plain numbers; the laws that use them (the Hill model, equation 5.3)
//! are the runtime's (`runtime::muscle::MuscleParams`, `runtime::passive::PassiveMoment`),
//! which the generated code builds from these values.

use crate::tree::Vec3;

/// Parameters of one muscle-tendon unit, in SI units (the fields of the runtime's
/// `MuscleParams`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuscleParameters {
    /// Maximal isometric force `F_max` (N).
    pub fmax: f64,
    /// Optimal CE length `L_CEopt` (m).
    pub l_ce_opt: f64,
    /// Tendon slack length `L_slack` (m).
    pub l_slack: f64,
    /// Length whose 4 % stretch gives `F_max` in the tendon law (m), the model file's
    /// `tendon_reference_length`; `None` for `l_slack`.
    pub see_reference_length: Option<f64>,
    /// Pennation angle `α` (rad), constant.
    pub pennation: f64,
    /// Fraction of fast-twitch fibres, `%FT / 100`, in `[0, 1]`.
    pub fast_twitch_fraction: f64,
    /// Muscle mass (kg), for the energy model.
    pub mass: f64,
}

/// Constants of one passive joint moment `M = k0 + k1 exp(k2 (q − θ)) + k3 exp(k4 (q − φ))
/// − c q̇` (thesis equation 5.3; the runtime's `PassiveMoment`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassiveParameters {
    /// N·m.
    pub k0: f64,
    /// N·m.
    pub k1: f64,
    /// rad⁻¹.
    pub k2: f64,
    /// N·m.
    pub k3: f64,
    /// rad⁻¹.
    pub k4: f64,
    /// Upper limit `θ` (rad).
    pub theta: f64,
    /// Lower limit `φ` (rad).
    pub phi: f64,
    /// Viscous damping `c` (N·m·s/rad).
    pub damping: f64,
}

/// While a conditional via point is part of its path: `min ≤ q[coordinate] ≤ max` (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveRange {
    pub coordinate: usize,
    pub min: f64,
    pub max: f64,
}

impl ActiveRange {
    /// Whether the point is active at coordinates `q`.
    pub fn contains(&self, q: &[f64]) -> bool {
        let x = q[self.coordinate];
        self.min <= x && x <= self.max
    }
}

/// One point of a muscle path, fixed in a link of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct PathPoint {
    /// Link (of the [`crate::tree::Tree`]) the point is fixed in.
    pub link: usize,
    /// Position in the link frame (m).
    pub position: Vec3,
    /// For a conditional via point, when it is part of the path.
    pub active_when: Option<ActiveRange>,
}

/// A musculotendon unit along a path of points, origin first.
#[derive(Clone, Debug, PartialEq)]
pub struct MusclePath {
    pub name: String,
    pub params: MuscleParameters,
    pub points: Vec<PathPoint>,
}

impl MusclePath {
    /// Indices of the points active at coordinates `q`, in path order.
    pub fn active_points(&self, q: &[f64]) -> impl Iterator<Item = usize> + '_ {
        let q = q.to_vec();
        (0..self.points.len()).filter(move |&i| {
            self.points[i]
                .active_when
                .is_none_or(|range| range.contains(&q))
        })
    }
}

/// A passive joint moment on one coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct PassiveElement {
    pub coordinate: usize,
    /// `M = k0 + k1 exp(k2 (q − θ)) + k3 exp(k4 (q − φ)) − c q̇`.
    pub moment: PassiveParameters,
}

/// All force elements of a model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForceElements {
    pub muscles: Vec<MusclePath>,
    /// Contact points: indices into the tree's points (each has `accepts_force`).
    pub contacts: Vec<usize>,
    pub passive: Vec<PassiveElement>,
}
