//! Muscle energy expenditure after Umberger, Gerritsen and Martin (2003), "A model of human
//! muscle energy expenditure", Comput Methods Biomech Biomed Engin 6:99-111, the model the
//! thesis names for its whole-body energy (6.2.1.2, "WBE_meter: section 5.2.2.2"; it also
//! cites Nagano 2001 for the same model).
//!
//! The rate of metabolic energy use of one muscle of mass `m` is, per kilogram of muscle,
//!
//! ```text
//! Ė / m = max(H_MIN, Ḣ_AM + Ḣ_SL) + Ẇ_CE / m
//! ```
//!
//! * Activation and maintenance heat, `Ḣ_AM = S · h_AM · A^0.6` with
//!   `h_AM = 1.28·%FT + 25` W/kg (25 W/kg for slow-twitch, 153 W/kg for fast-twitch fibres,
//!   after Bolstad and Ersland); on the descending limb (`L_CE > L_CEopt`) `h_AM` becomes
//!   `(0.4 + 0.6·F_isom)·h_AM`.
//! * Shortening heat (`V_CE ≤ 0`), with `v = V_CE / L_CEopt` (optimal lengths per second):
//!   `Ḣ_S = S · A² · (min(−α_ST·v, α_ST·V_max,ST)·(1 − FT) − α_FT·v·FT)`, where
//!   `α_ST = 4·25 / V_max,ST` and `α_FT = 1·153 / V_max,FT` (slow fibres give 4×, fast fibres 1×
//!   their activation heat at their maximal velocity), `V_max,FT = B_rel / A_rel = 12 L_CEopt/s`
//!   (the thesis's `V_CEmax`, 5.3.5.2) and `V_max,ST = V_max,FT / 2.5`. The slow-twitch part
//!   stops growing at `V_max,ST` (100 W/kg before `S·A²`), as in OpenSim's implementation.
//! * Lengthening heat (`V_CE > 0`): `Ḣ_L = S · A · α_L · v` with `α_L = 4·α_ST` (2003;
//!   Umberger 2010 lowered it to `0.3·α_ST`: [`EnergyParams::lengthening_heat`]).
//! * On the descending limb both shortening and lengthening heat are multiplied by `F_isom`.
//! * `A = STIM` when `STIM > q`, else `(STIM + q)/2`: heat follows a rising stimulation at
//!   once and a falling one half-way. `STIM` and `q` are the values the muscle dynamics use
//!   (both clamped to `[ACTIVATION_MIN, 1]`, [`super::activation`]).
//! * `S = 1.5` for mainly aerobic activity such as walking (1.0 for anaerobic), on both heat
//!   terms.
//! * Minimum heat rate `H_MIN = 1 W/kg` on the sum `Ḣ_AM + Ḣ_SL` (Umberger et al. 2003, p. 104,
//!   as OpenSim's `enforce_minimum_heat_rate_per_muscle`); [`MusclePower::heat_floor`] is what
//!   the floor adds.
//! * CE work rate `Ẇ_CE = −F_CE · V_CE` (W), positive when the CE shortens under load, with the
//!   active CE force `F_CE` (the PEE's force does no metabolic work), never below zero (the CE
//!   only pulls; OpenSim clamps the same way). **Net work**: the 2003 model counts negative
//!   work (a lengthening CE lowers the total), Umberger (2010) sets it to zero;
//!   [`EnergyParams::include_negative_work`] chooses, and the default is the 2003 rule the
//!   thesis cites.
//!
//! Whole body: the sum over muscles plus a basal rate [`EnergyParams::basal_rate`] W per kg
//! of body mass for the tissue the model does not contain (1.2 W/kg, OpenSim's default basal
//! coefficient; the thesis gives no value). Energy per metre: [`energy_per_metre`].
//!
//! Masses: the model files carry appendix B's muscle masses (0.01 kg resolution); appendix B
//! rounds QUADLUMB_MID to 0.00 kg, for which [`energy_mass`] uses [`mass_from_fmax`].

use super::activation::{effective_activation, effective_stimulation};
use super::hill::{Contraction, MuscleParams, V_MAX_REL};

/// Activation-maintenance heat rate of pure slow-twitch muscle (W/kg).
pub const H_AM_SLOW: f64 = 25.0;
/// Increase of the activation-maintenance heat rate per percent fast-twitch fibres (W/kg).
pub const H_AM_PER_PCT_FT: f64 = 1.28;
/// Shortening heat of slow-twitch fibres at their maximal velocity, relative to their
/// activation-maintenance heat.
pub const SHORTENING_HEAT_SLOW: f64 = 4.0;
/// Shortening heat of fast-twitch fibres at their maximal velocity, relative to their
/// activation-maintenance heat (153 W/kg at 100 % FT).
pub const SHORTENING_HEAT_FAST: f64 = 1.0;
/// Ratio of the fast- to slow-twitch maximal shortening velocity.
pub const FAST_TO_SLOW_VMAX: f64 = 2.5;
/// Lengthening heat coefficient relative to the slow-twitch shortening coefficient (2003).
pub const LENGTHENING_HEAT_2003: f64 = 4.0;
/// The same in Umberger (2010).
pub const LENGTHENING_HEAT_2010: f64 = 0.3;
/// Floor of the total heat rate of one muscle (W/kg of muscle).
pub const H_MIN: f64 = 1.0;
/// Basal rate of the tissue the model does not contain (W per kg of body mass): OpenSim's
/// default `basal_coefficient`.
pub const BASAL_RATE: f64 = 1.2;

/// Settings of the energy model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyParams {
    /// Aerobic scaling factor `S` (1.5 aerobic, 1.0 anaerobic).
    pub scaling: f64,
    /// Lengthening heat coefficient `α_L / α_ST` (4 in 2003, 0.3 in 2010).
    pub lengthening_heat: f64,
    /// Whether negative CE work (a lengthening CE) lowers the total, as in the 2003 model.
    pub include_negative_work: bool,
    /// Floor of each muscle's total heat rate (W/kg); 0 turns it off.
    pub min_heat_rate: f64,
    /// Basal rate of the tissue not modelled, W per kg of body mass.
    pub basal_rate: f64,
}

impl Default for EnergyParams {
    /// Umberger et al. (2003) for walking: `S = 1.5`, `α_L = 4 α_ST`, negative work counted,
    /// heat at least 1 W/kg, basal 1.2 W/kg.
    fn default() -> Self {
        EnergyParams {
            scaling: 1.5,
            lengthening_heat: LENGTHENING_HEAT_2003,
            include_negative_work: true,
            min_heat_rate: H_MIN,
            basal_rate: BASAL_RATE,
        }
    }
}

impl EnergyParams {
    /// Umberger (2010): lengthening heat `0.3 α_ST`, no negative work, otherwise as 2003
    /// (OpenSim's `Umberger2010MuscleMetabolicsProbe` with
    /// `include_negative_mechanical_work = false`, no Bhargava recruitment).
    pub fn umberger2010() -> Self {
        EnergyParams {
            lengthening_heat: LENGTHENING_HEAT_2010,
            include_negative_work: false,
            ..Default::default()
        }
    }
}

/// Metabolic power of one muscle, split into its parts (W).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MusclePower {
    /// `m · Ḣ_AM`.
    pub activation_maintenance: f64,
    /// `m · Ḣ_SL` (shortening heat when `V_CE ≤ 0`, lengthening heat when `V_CE > 0`).
    pub shortening_lengthening: f64,
    /// Heat the minimum heat rate adds: `m · max(0, H_MIN − Ḣ_AM − Ḣ_SL)`.
    pub heat_floor: f64,
    /// CE work rate `−F_CE · V_CE` (after the negative-work choice).
    pub work: f64,
}

impl MusclePower {
    /// Total metabolic power (W).
    #[inline]
    pub fn total(&self) -> f64 {
        self.heat() + self.work
    }

    /// Heat rate (W), the total without the work, floor included.
    #[inline]
    pub fn heat(&self) -> f64 {
        self.activation_maintenance + self.shortening_lengthening + self.heat_floor
    }

    /// Component-wise sum.
    #[inline]
    pub fn add(&mut self, other: &MusclePower) {
        self.activation_maintenance += other.activation_maintenance;
        self.shortening_lengthening += other.shortening_lengthening;
        self.heat_floor += other.heat_floor;
        self.work += other.work;
    }
}

/// Metabolic power (W) of one muscle with stimulation `stim`, active state `activation`, CE
/// length `l_ce` and the contraction dynamics' output `c` at that state (its `v_ce`,
/// `ce_force` and `f_isom` are used). The muscle's mass is `p.mass`.
pub fn muscle_power(
    p: &MuscleParams,
    e: &EnergyParams,
    stim: f64,
    activation: f64,
    l_ce: f64,
    c: &Contraction,
) -> MusclePower {
    let stim = effective_stimulation(stim);
    let q = effective_activation(activation);
    let a = if stim > q { stim } else { 0.5 * (stim + q) };
    let ft = p.fast_twitch_fraction.clamp(0.0, 1.0);
    let descending = l_ce > p.l_ce_opt;
    let f_isom = c.f_isom;

    // Activation and maintenance heat (W/kg).
    let mut h_am = H_AM_PER_PCT_FT * 100.0 * ft + H_AM_SLOW;
    if descending {
        h_am *= 0.4 + 0.6 * f_isom;
    }
    let h_am = e.scaling * h_am * a.powf(0.6);

    // Shortening and lengthening heat (W/kg).
    let v = c.v_ce / p.l_ce_opt;
    let v_max_ft = V_MAX_REL;
    let v_max_st = v_max_ft / FAST_TO_SLOW_VMAX;
    let alpha_st = SHORTENING_HEAT_SLOW * H_AM_SLOW / v_max_st;
    let alpha_ft = SHORTENING_HEAT_FAST * (H_AM_PER_PCT_FT * 100.0 + H_AM_SLOW) / v_max_ft;
    let mut h_sl = if v <= 0.0 {
        let slow = (-alpha_st * v).min(alpha_st * v_max_st);
        let fast = -alpha_ft * v;
        e.scaling * a * a * (slow * (1.0 - ft) + fast * ft)
    } else {
        e.scaling * a * e.lengthening_heat * alpha_st * v
    };
    if descending {
        h_sl *= f_isom;
    }
    let floor = (e.min_heat_rate - h_am - h_sl).max(0.0);

    let mut work = -c.ce_force.max(0.0) * c.v_ce;
    if !e.include_negative_work && work < 0.0 {
        work = 0.0;
    }

    MusclePower {
        activation_maintenance: p.mass * h_am,
        shortening_lengthening: p.mass * h_sl,
        heat_floor: p.mass * floor,
        work,
    }
}

/// Basal metabolic power (W) of the tissue not modelled, for a body of `body_mass` kg.
#[inline]
pub fn basal_power(e: &EnergyParams, body_mass: f64) -> f64 {
    e.basal_rate * body_mass
}

/// Energy per kilogram of body mass and metre travelled, J/(kg·m) (thesis 6.2.1.2,
/// `WBE_travel`). `None` when the distance or the mass is not positive (no walking, no cost
/// per metre).
#[inline]
pub fn energy_per_metre(energy_j: f64, body_mass: f64, distance_m: f64) -> Option<f64> {
    if body_mass > 0.0 && distance_m > 0.0 && energy_j.is_finite() {
        Some(energy_j / (body_mass * distance_m))
    } else {
        None
    }
}

/// Muscle mass (kg) from `F_max` and `L_CEopt`: `F_max / K · ρ · L_CEopt` with the thesis's
/// specific tension `K` = 46 N/cm² (equation 5.4) and muscle density `ρ` = 1059.7 kg/m³
/// (Umberger et al. 2003). Appendix B's masses follow this rule for the leg muscles (to its
/// 0.01 kg rounding); for most trunk muscles they are 0.3 to 0.9 of it (appendix B lists
/// rounded trunk `L_CEopt` values). Used where the tabulated mass is zero.
#[inline]
pub fn mass_from_fmax(fmax: f64, l_ce_opt: f64) -> f64 {
    const SPECIFIC_TENSION: f64 = 46.0e4; // N/m²
    const DENSITY: f64 = 1059.7; // kg/m³
    fmax / SPECIFIC_TENSION * DENSITY * l_ce_opt
}

/// `params` with each muscle's mass replaced by [`energy_mass`]: the parameters the energy
/// model is evaluated with.
pub fn with_energy_masses(params: &[MuscleParams]) -> Vec<MuscleParams> {
    params
        .iter()
        .map(|p| MuscleParams {
            mass: energy_mass(p),
            ..*p
        })
        .collect()
}

/// The mass the energy model uses for a muscle: its tabulated mass (appendix B), or
/// [`mass_from_fmax`] where the table has zero (QUADLUMB_MID, 0.0043 kg by the rule).
#[inline]
pub fn energy_mass(p: &MuscleParams) -> f64 {
    if p.mass > 0.0 {
        p.mass
    } else {
        mass_from_fmax(p.fmax, p.l_ce_opt)
    }
}
