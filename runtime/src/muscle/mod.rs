//! Hill-type muscle-tendon model of the thesis (5.3): activation dynamics (5.5), contraction
//! dynamics (5.6 to 5.11) and the energy model of Umberger et al. (2003) (6.2.1.2).
//!
//! Each muscle has two states, the active state `q` and the CE length `L_CE`
//! ([`MuscleState`]). Given the stimulation and the muscle-tendon length from the path,
//! [`evaluate`] returns their rates and the tendon force ([`MuscleOutput`]); the generalised
//! forces follow from the tendon force and the path's moment arms, which the model code
//! computes. Everything here is allocation-free, plain `f64` arithmetic, and finite for
//! finite inputs.
//!
//! Parameters in appendix F's units: [`MuscleParams::from_appendix_f`].

pub mod activation;
pub mod batch;
pub mod energy;
pub mod hill;

pub use activation::{activation_rate, ACTIVATION_MIN, T_ACT, T_DEACT};
pub use batch::MuscleBatch;
pub use energy::{energy_mass, muscle_power, EnergyParams, MusclePower};
pub use hill::{
    contraction, contraction_at, contraction_velocity, isometric_fibre_length,
    isometric_force_factor, tendon_force, Contraction, MuscleParamError, MuscleParams,
};

/// The two states of one muscle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuscleState {
    /// Active state `q`, in `[ACTIVATION_MIN, 1]`.
    pub activation: f64,
    /// CE length `L_CE` (m).
    pub l_ce: f64,
}

/// Rates and forces of one muscle at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MuscleOutput {
    /// `q̇` (s⁻¹), equation 5.5.
    pub activation_rate: f64,
    /// Contraction dynamics: `dL_CE/dt` (= `v_ce`), tendon, CE and PEE forces, `F_isom`.
    pub contraction: Contraction,
}

impl MuscleOutput {
    /// `dL_CE/dt` (m/s).
    #[inline]
    pub fn l_ce_rate(&self) -> f64 {
        self.contraction.v_ce
    }

    /// Force along the path (N).
    #[inline]
    pub fn tendon_force(&self) -> f64 {
        self.contraction.tendon_force
    }
}

/// Rates and forces of one muscle with stimulation `stim` at MTU length `l_mtu` (m).
#[inline]
pub fn evaluate(p: &MuscleParams, state: &MuscleState, stim: f64, l_mtu: f64) -> MuscleOutput {
    MuscleOutput {
        activation_rate: activation_rate(stim, state.activation),
        contraction: contraction(p, state.activation, state.l_ce, l_mtu),
    }
}

/// [`evaluate`] with `cos α` given (see [`contraction_at`]).
#[inline]
pub fn evaluate_at(
    p: &MuscleParams,
    cos_pennation: f64,
    state: &MuscleState,
    stim: f64,
    l_mtu: f64,
) -> MuscleOutput {
    MuscleOutput {
        activation_rate: activation_rate(stim, state.activation),
        contraction: contraction_at(p, cos_pennation, state.activation, state.l_ce, l_mtu),
    }
}

/// Metabolic power of one muscle at `state` with stimulation `stim`, from the output of
/// [`evaluate`] at that state.
#[inline]
pub fn metabolic_power(
    p: &MuscleParams,
    e: &EnergyParams,
    state: &MuscleState,
    stim: f64,
    out: &MuscleOutput,
) -> MusclePower {
    muscle_power(p, e, stim, state.activation, state.l_ce, &out.contraction)
}
