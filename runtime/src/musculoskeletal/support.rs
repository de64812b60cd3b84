//! A supporting spring-damper on chosen coordinates: an external aid (a harness, an
//! experimenter's hand) for simulations that are not meant to balance by themselves.
//!
//! Each [`SupportSpring`] adds the generalised force `τ_k = −K (q_k − q_k⁰) − C u_k` to its
//! coordinate. On a coordinate next to the ground this is an external load on the body that
//! coordinate moves: a force along the axis of a ground-frame translation, a pure moment
//! about the axis of a rotation. On any other coordinate it acts between two bodies, like a
//! joint spring (a weak "postural" PD, say). [`Support::pelvis_except_height`] builds the one
//! the quiet-standing test uses.

use crate::system::System;

/// Spring-damper on one coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportSpring {
    /// Coordinate index.
    pub coordinate: usize,
    /// Rest value `q⁰` (m or rad).
    pub target: f64,
    /// Stiffness `K` (N/m or N·m/rad).
    pub stiffness: f64,
    /// Damping `C` (N·s/m or N·m·s/rad).
    pub damping: f64,
}

impl SupportSpring {
    /// `−K (q − q⁰) − C u` for this spring's coordinate.
    #[inline]
    pub fn force(&self, q: &[f64], u: &[f64]) -> f64 {
        let k = self.coordinate;
        -self.stiffness * (q[k] - self.target) - self.damping * u[k]
    }
}

/// A set of supporting spring-dampers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Support {
    pub springs: Vec<SupportSpring>,
}

/// A support that names coordinates the model does not have, or bad gains.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SupportError {
    #[error("model `{model}` has no coordinate `{coordinate}` to support")]
    UnknownCoordinate { model: String, coordinate: String },
    #[error("support of `{coordinate}`: {what} is {value}; expected a non-negative finite number")]
    Gain {
        coordinate: String,
        what: &'static str,
        value: f64,
    },
}

/// Gains of [`Support::pelvis_except_height`]: critically damped for the whole body's mass on
/// the translations (`C = 2√(K m)`), and for an inertia of 10 kg·m² on the rotations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PelvisSupportGains {
    /// Translational stiffness (N/m).
    pub translation_stiffness: f64,
    /// Rotational stiffness (N·m/rad).
    pub rotation_stiffness: f64,
}

impl Default for PelvisSupportGains {
    /// 20 kN/m (a 1 cm drift takes 200 N) and 2000 N·m/rad (1° takes 35 N·m).
    fn default() -> Self {
        PelvisSupportGains {
            translation_stiffness: 2.0e4,
            rotation_stiffness: 2.0e3,
        }
    }
}

/// Moment of inertia (kg·m²) the rotational damping of [`Support::pelvis_except_height`] is
/// made critical for: roughly the whole body about a horizontal axis through the pelvis.
pub const PELVIS_SUPPORT_INERTIA: f64 = 10.0;

impl Support {
    /// Add the support's generalised forces to `tau` (one per coordinate).
    #[inline]
    pub fn add_to(&self, q: &[f64], u: &[f64], tau: &mut [f64]) {
        for s in &self.springs {
            tau[s.coordinate] += s.force(q, u);
        }
    }

    /// A spring on each named coordinate, at rest at its value in `q0`, with the given gains.
    pub fn on_coordinates(
        sys: &dyn System,
        names: &[&str],
        q0: &[f64],
        stiffness: f64,
        damping: f64,
    ) -> Result<Self, SupportError> {
        let mut springs = Vec::with_capacity(names.len());
        for name in names {
            let Some(k) = sys.coordinate_names().iter().position(|c| c == name) else {
                return Err(SupportError::UnknownCoordinate {
                    model: sys.name().to_string(),
                    coordinate: name.to_string(),
                });
            };
            for (what, value) in [("stiffness", stiffness), ("damping", damping)] {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(SupportError::Gain {
                        coordinate: name.to_string(),
                        what,
                        value,
                    });
                }
            }
            springs.push(SupportSpring {
                coordinate: k,
                target: q0[k],
                stiffness,
                damping,
            });
        }
        Ok(Support { springs })
    }

    /// The quiet-standing support: springs on the pelvis's horizontal translations
    /// (`pelvis_tx`, `pelvis_tz`) and its three rotations (`pelvis_tilt`, `pelvis_list`,
    /// `pelvis_rotation`), at rest at `q0`, and nothing on its height `pelvis_ty`.
    ///
    /// The pelvis translations of the gait2392 naming are ground-frame translations next to
    /// the ground, so this support applies only a horizontal force and a moment to the pelvis:
    /// **no vertical force**. The body's weight must go through the legs to the feet, and at
    /// rest the vertical contact forces sum to the body weight exactly. What it takes away is
    /// balance (the pelvis cannot tip or drift sideways), not load bearing.
    pub fn pelvis_except_height(
        sys: &dyn System,
        q0: &[f64],
        gains: PelvisSupportGains,
    ) -> Result<Self, SupportError> {
        let m = sys.total_mass();
        let kt = gains.translation_stiffness;
        let kr = gains.rotation_stiffness;
        let mut support = Support::on_coordinates(
            sys,
            &["pelvis_tx", "pelvis_tz"],
            q0,
            kt,
            2.0 * (kt * m).sqrt(),
        )?;
        support.springs.extend(
            Support::on_coordinates(
                sys,
                &["pelvis_tilt", "pelvis_list", "pelvis_rotation"],
                q0,
                kr,
                2.0 * (kr * PELVIS_SUPPORT_INERTIA).sqrt(),
            )?
            .springs,
        );
        Ok(support)
    }
}
