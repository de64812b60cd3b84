//! Muscle energy expenditure after Umberger, Gerritsen and Martin (2003), "A model of human
//! muscle energy expenditure", Comput Methods Biomech Biomed Engin 6:99-111 (thesis
//! 6.2.1.2; the thesis also cites Nagano 2001 for the same model).
//!
//! The rate of metabolic energy use of one muscle is the sum of four terms, the heat rates in
//! W per kg of muscle and the CE work rate in W:
//!
//! ```text
//! Ė = m · S · (max(1, Ḣ_AM) + Ḣ_SL) + Ẇ_CE
//! ```
//!
//! * Activation and maintenance heat, `Ḣ_AM = h_AM · A^0.6`, with
//!   `h_AM = 1.28·%FT + 25` W/kg (Bolstad and Ersland); on the descending limb
//!   (`L_CE > L_CEopt`) `h_AM` becomes `(0.4 + 0.6·F_isom)·h_AM`. It is floored at 1 W/kg, the
//!   muscle's own basal rate, as in Umberger's code.
//! * Shortening heat (`V_CE ≤ 0`): `Ḣ_S = −(α_ST·v·(1 − FT) + α_FT·v·FT) · A²`, with `v` in
//!   optimal lengths per second, `α_ST = 4·25 / V_max,ST`, `α_FT = 1·153 / V_max,FT`
//!   (4× resp. 1× the activation heat of the fibre type at its maximal velocity, after Barclay
//!   et al.), `V_max,FT = B_rel / A_rel = 12 L_CEopt/s` and `V_max,ST = V_max,FT / 2.5`. The
//!   slow-twitch part is capped at `α_ST · V_max,ST · A² = 100·A²` W/kg.
//! * Lengthening heat (`V_CE > 0`): `Ḣ_L = α_L · v · A`, `α_L = 4·α_ST` (the 2003 value;
//!   Umberger 2010 lowered it to 0.3·α_ST).
//! * Both shortening and lengthening heat are multiplied by `F_isom` on the descending limb.
//! * `A = STIM` when `STIM > q`, else `(STIM + q)/2`: heat rises with the stimulation and
//!   falls with the slower decay of activation.
//! * `S = 1.5` for mainly aerobic activity such as walking (1.0 for anaerobic).
//! * CE work rate `Ẇ_CE = −F_CE · V_CE` (W): positive when the CE shortens under load. The
//!   2003 model counts negative work too (a lengthening CE lowers the total); Umberger (2010)
//!   drops it. [`EnergyParams::include_negative_work`] chooses; the default is the 2003 model.
//!
//! `V_max,ST`: Umberger's Fortran takes `V_max,FT·0.05^0.3 = 0.407·V_max,FT`, the paper and
//! later implementations `V_max,FT / 2.5 = 0.4·V_max,FT`; the difference is under 2 %.
//!
//! Whole body: the sum over muscles plus a basal rate for the tissue the model does not
//! contain, [`EnergyParams::basal_rate`] W per kg of body mass (default 1.2 W/kg, the common
//! choice in walking simulations and OpenSim's default basal coefficient; the thesis gives no
//! value). Energy per metre: [`energy_per_metre`].

use super::activation::effective_activation;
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
pub const LENGTHENING_HEAT: f64 = 4.0;
/// Floor of the activation-maintenance heat rate (W/kg of muscle).
pub const H_AM_FLOOR: f64 = 1.0;

/// Settings of the energy model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyParams {
    /// Aerobic scaling factor `S` (1.5 aerobic, 1.0 anaerobic).
    pub scaling: f64,
    /// Whether negative CE work (a lengthening CE) lowers the total, as in the 2003 model.
    pub include_negative_work: bool,
    /// Basal rate of the tissue not modelled, W per kg of body mass.
    pub basal_rate: f64,
}

impl Default for EnergyParams {
    /// Umberger et al. (2003) for walking: `S = 1.5`, negative work counted, basal 1.2 W/kg.
    fn default() -> Self {
        EnergyParams {
            scaling: 1.5,
            include_negative_work: true,
            basal_rate: 1.2,
        }
    }
}

/// Metabolic power of one muscle, split into its parts (W).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MusclePower {
    /// `m · S · max(1, Ḣ_AM)`.
    pub activation_maintenance: f64,
    /// `m · S · Ḣ_SL` (shortening or lengthening heat).
    pub shortening_lengthening: f64,
    /// CE work rate `−F_CE · V_CE` (after the negative-work choice).
    pub work: f64,
}

impl MusclePower {
    /// Total metabolic power (W).
    #[inline]
    pub fn total(&self) -> f64 {
        self.activation_maintenance + self.shortening_lengthening + self.work
    }

    /// Heat rate (W), the total without the work.
    #[inline]
    pub fn heat(&self) -> f64 {
        self.activation_maintenance + self.shortening_lengthening
    }
}

/// Metabolic power (W) of one muscle with stimulation `stim`, active state `activation`, CE
/// length `l_ce` and the contraction dynamics' output `c` at that state.
pub fn muscle_power(
    p: &MuscleParams,
    e: &EnergyParams,
    stim: f64,
    activation: f64,
    l_ce: f64,
    c: &Contraction,
) -> MusclePower {
    let stim = if stim.is_nan() {
        0.0
    } else {
        stim.clamp(0.0, 1.0)
    };
    let q = effective_activation(activation);
    let a = if stim > q { stim } else { 0.5 * (stim + q) };
    let pct_ft = 100.0 * p.fast_twitch_fraction.clamp(0.0, 1.0);
    let ft = pct_ft / 100.0;
    let descending = l_ce > p.l_ce_opt;
    let f_isom = c.f_isom;

    // Activation and maintenance heat.
    let mut h_am = H_AM_PER_PCT_FT * pct_ft + H_AM_SLOW;
    if descending {
        h_am *= 0.4 + 0.6 * f_isom;
    }
    let h_am = (h_am * a.powf(0.6)).max(H_AM_FLOOR);

    // Shortening and lengthening heat.
    let v = c.v_ce / p.l_ce_opt;
    let v_max_ft = V_MAX_REL;
    let v_max_st = v_max_ft / FAST_TO_SLOW_VMAX;
    let alpha_st = SHORTENING_HEAT_SLOW * H_AM_SLOW / v_max_st;
    let alpha_ft = SHORTENING_HEAT_FAST * (H_AM_PER_PCT_FT * 100.0 + H_AM_SLOW) / v_max_ft;
    let mut h_sl = if v <= 0.0 {
        let a2 = a * a;
        let slow = (-alpha_st * v * a2).min(alpha_st * v_max_st * a2);
        let fast = -alpha_ft * v * a2;
        slow * (1.0 - ft) + fast * ft
    } else {
        LENGTHENING_HEAT * alpha_st * v * a
    };
    if descending {
        h_sl *= f_isom;
    }

    let mut work = -c.ce_force * c.v_ce;
    if !e.include_negative_work && work < 0.0 {
        work = 0.0;
    }

    MusclePower {
        activation_maintenance: p.mass * e.scaling * h_am,
        shortening_lengthening: p.mass * e.scaling * h_sl,
        work,
    }
}

/// Basal metabolic power (W) of the tissue not modelled, for a body of `body_mass` kg.
#[inline]
pub fn basal_power(e: &EnergyParams, body_mass: f64) -> f64 {
    e.basal_rate * body_mass
}

/// Energy per kilogram of body mass and metre travelled, J/(kg·m) (thesis 6.2.1.2,
/// `WBE_travel`). Zero when the distance or the mass is not positive.
#[inline]
pub fn energy_per_metre(energy_j: f64, body_mass: f64, distance_m: f64) -> f64 {
    if body_mass > 0.0 && distance_m > 0.0 {
        energy_j / (body_mass * distance_m)
    } else {
        0.0
    }
}

/// Muscle mass (kg) from `F_max` and `L_CEopt`: `F_max / K · ρ · L_CEopt` with the thesis's
/// specific tension `K` = 46 N/cm² (equation 5.4) and muscle density `ρ` = 1059.7 kg/m³
/// (Umberger et al. 2003). Appendix B's masses follow this rule for about half of the
/// muscles; it is offered for muscles whose tabulated mass is missing or rounded to zero.
#[inline]
pub fn mass_from_fmax(fmax: f64, l_ce_opt: f64) -> f64 {
    const SPECIFIC_TENSION: f64 = 46.0e4; // N/m²
    const DENSITY: f64 = 1059.7; // kg/m³
    fmax / SPECIFIC_TENSION * DENSITY * l_ce_opt
}
