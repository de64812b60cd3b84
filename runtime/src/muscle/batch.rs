//! All muscles of a model at once: activation (5.5) and contraction dynamics (5.6 to 5.11) in
//! blocks of [`LANES`] muscles, bit for bit what [`super::evaluate_at`] and
//! [`super::contraction_at`] compute muscle by muscle.
//!
//! The per-muscle functions branch on the regime of each muscle (slack tendon, PEE in
//! tension, the four pieces of the inverse force-velocity relation). Here every piece is
//! computed for every muscle of a block and the regime *selects* among them, with the same
//! operations in the same order, so each lane's result is the same double; the loop over a
//! block's lanes has no branches and the compiler runs it in SIMD registers (8 muscles per
//! instruction with AVX-512, 4 with AVX2, 2 with the baseline SSE2). The parameters are stored
//! once, structure-of-arrays, with the products the formulas divide by (`u·L_slack`,
//! `0.47·L_CEopt`) formed as the scalar code forms them.
//!
//! The last block is padded with copies of the last muscle; padded lanes are computed and
//! dropped.

use super::activation::{ACTIVATION_MIN, T1, T2};
use super::hill::{
    Contraction, MuscleParams, ECCENTRIC_LINEAR_FROM, FACTOR_GAIN, F_ASYMPT, F_ISOM_MIN,
    PEE_ELONGATION_AT_FMAX, SEE_STRAIN_AT_FMAX, SLOPE_FACTOR, WIDTH,
};
use super::MuscleOutput;

/// Muscles per block: one AVX-512 register of doubles.
pub const LANES: usize = 8;

type Lanes = [f64; LANES];

/// One block's parameters, structure-of-arrays.
#[derive(Clone, Copy, Debug, Default)]
struct ParamBlock {
    fmax: Lanes,
    l_ce_opt: Lanes,
    l_slack: Lanes,
    /// `SEE_STRAIN_AT_FMAX · see_length` (m), the denominator of 5.10.
    see_scale: Lanes,
    /// `PEE_ELONGATION_AT_FMAX · L_CEopt` (m), the denominator of 5.7.
    pee_scale: Lanes,
    cos_pennation: Lanes,
    a_rel: Lanes,
    b_rel: Lanes,
}

/// One block's contraction dynamics, structure-of-arrays (the fields of [`Contraction`]).
#[derive(Clone, Copy, Debug, Default)]
struct ContractionBlock {
    v_ce: Lanes,
    tendon_force: Lanes,
    ce_force: Lanes,
    pee_force: Lanes,
    f_isom: Lanes,
}

impl ContractionBlock {
    #[inline(always)]
    fn lane(&self, k: usize) -> Contraction {
        Contraction {
            v_ce: self.v_ce[k],
            tendon_force: self.tendon_force[k],
            ce_force: self.ce_force[k],
            pee_force: self.pee_force[k],
            f_isom: self.f_isom[k],
        }
    }
}

/// The muscles of a model, laid out for evaluation in blocks of [`LANES`].
#[derive(Clone, Debug, Default)]
pub struct MuscleBatch {
    n: usize,
    blocks: Vec<ParamBlock>,
}

impl MuscleBatch {
    /// The batch of `params`, in their order.
    pub fn new(params: &[MuscleParams]) -> Self {
        let n = params.len();
        let mut blocks = vec![ParamBlock::default(); n.div_ceil(LANES)];
        for (b, block) in blocks.iter_mut().enumerate() {
            for k in 0..LANES {
                let p = &params[(b * LANES + k).min(n - 1)];
                block.fmax[k] = p.fmax;
                block.l_ce_opt[k] = p.l_ce_opt;
                block.l_slack[k] = p.l_slack;
                block.see_scale[k] = SEE_STRAIN_AT_FMAX * p.see_length();
                block.pee_scale[k] = PEE_ELONGATION_AT_FMAX * p.l_ce_opt;
                block.cos_pennation[k] = p.pennation.cos();
                block.a_rel[k] = p.a_rel();
                block.b_rel[k] = p.b_rel();
            }
        }
        MuscleBatch { n, blocks }
    }

    /// Number of muscles.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no muscles.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// [`super::evaluate_at`] of every muscle `i` with `stim[i]`, active state
    /// `activation[i]`, CE length `l_ce[i]` and MTU length `l_mtu[i]`, into `out[i]`. All
    /// slices have [`MuscleBatch::len`] entries.
    pub fn evaluate(
        &self,
        stim: &[f64],
        activation: &[f64],
        l_ce: &[f64],
        l_mtu: &[f64],
        out: &mut [MuscleOutput],
    ) {
        let n = self.n;
        assert!(
            stim.len() == n
                && activation.len() == n
                && l_ce.len() == n
                && l_mtu.len() == n
                && out.len() == n,
            "MuscleBatch::evaluate: {n} muscles"
        );
        for (b, p) in self.blocks.iter().enumerate() {
            let (s, a) = (block_of(stim, b), block_of(activation, b));
            let c = contraction_block(p, &a, &block_of(l_ce, b), &block_of(l_mtu, b));
            let rate = activation_rate_block(&s, &a);
            for k in 0..LANES.min(n - b * LANES) {
                out[b * LANES + k] = MuscleOutput {
                    activation_rate: rate[k],
                    contraction: c.lane(k),
                };
            }
        }
    }

    /// [`super::contraction_at`] of every muscle `i` at `(activation[i], l_ce[i],
    /// l_mtu[i])`, handed to `sink(i, contraction)` in order.
    pub fn contraction(
        &self,
        activation: &[f64],
        l_ce: &[f64],
        l_mtu: &[f64],
        mut sink: impl FnMut(usize, Contraction),
    ) {
        let n = self.n;
        assert!(
            activation.len() == n && l_ce.len() == n && l_mtu.len() == n,
            "MuscleBatch::contraction: {n} muscles"
        );
        for (b, p) in self.blocks.iter().enumerate() {
            let c = contraction_block(
                p,
                &block_of(activation, b),
                &block_of(l_ce, b),
                &block_of(l_mtu, b),
            );
            for k in 0..LANES.min(n - b * LANES) {
                sink(b * LANES + k, c.lane(k));
            }
        }
    }
}

/// Block `b` of `x`, the last block padded with copies of `x`'s last entry.
#[inline(always)]
fn block_of(x: &[f64], b: usize) -> Lanes {
    let start = b * LANES;
    match x.get(start..start + LANES) {
        Some(full) => full.try_into().expect("LANES entries"),
        None => {
            let last = x[x.len() - 1];
            std::array::from_fn(|k| x.get(start + k).copied().unwrap_or(last))
        }
    }
}

/// `if c { a } else { b }`, written so that the lane loops stay free of branches.
#[inline(always)]
fn select(c: bool, a: f64, b: f64) -> f64 {
    if c {
        a
    } else {
        b
    }
}

/// [`super::activation::effective_activation`] and
/// [`super::activation::effective_stimulation`]: NaN to the floor, then clamped to
/// `[ACTIVATION_MIN, 1]`.
#[inline(always)]
fn clamp_activation(x: f64) -> f64 {
    let x = select(x.is_nan(), ACTIVATION_MIN, x);
    let x = select(x < ACTIVATION_MIN, ACTIVATION_MIN, x);
    select(x > 1.0, 1.0, x)
}

/// [`super::activation_rate`] lane by lane.
#[inline(always)]
fn activation_rate_block(stim: &Lanes, activation: &Lanes) -> Lanes {
    let mut rate = [0.0; LANES];
    for k in 0..LANES {
        let s = clamp_activation(stim[k]);
        rate[k] = (s - activation[k]) * (T1 * s + T2);
    }
    rate
}

/// [`super::contraction_at`] lane by lane: the same operations in the same order, every
/// branch computed and selected.
#[inline(always)]
fn contraction_block(
    p: &ParamBlock,
    activation: &Lanes,
    l_ce: &Lanes,
    l_mtu: &Lanes,
) -> ContractionBlock {
    let mut out = ContractionBlock::default();
    let parabola = -1.0 / (WIDTH * WIDTH);
    let lin_from = 1.0 + ECCENTRIC_LINEAR_FROM * (F_ASYMPT - 1.0);
    for k in 0..LANES {
        let q = clamp_activation(activation[k]);
        let (l_ce, l_mtu) = (l_ce[k], l_mtu[k]);
        let (fmax, l_ce_opt, cos_a) = (p.fmax[k], p.l_ce_opt[k], p.cos_pennation[k]);
        // 5.6, clamped at zero.
        let x = l_ce / l_ce_opt;
        let f = parabola * (x - 1.0) * (x - 1.0) + 1.0;
        let f_isom_clamped = select(f > 0.0, f, 0.0);
        // 5.10.
        let stretch = l_mtu - l_ce * cos_a - p.l_slack[k];
        let r = stretch / p.see_scale[k];
        let tendon = select(stretch > 0.0, fmax * r * r, 0.0);
        // 5.7.
        let stretch = l_ce - l_ce_opt;
        let r = stretch / p.pee_scale[k];
        let pee = select(stretch > 0.0, fmax * r * r * r, 0.0);
        let ce = tendon / cos_a - pee;
        // ForceVelocity::new.
        let q = clamp_activation(q);
        let f_isom = select(f_isom_clamped > F_ISOM_MIN, f_isom_clamped, F_ISOM_MIN);
        let a_rel = p.a_rel[k];
        let gained = FACTOR_GAIN * q;
        let factor = select(gained < 1.0, gained, 1.0);
        let b_eff = factor * p.b_rel[k];
        let c2 = -F_ASYMPT * f_isom;
        let d = f_isom + c2;
        let c1 = b_eff * d * d / ((f_isom + a_rel) * SLOPE_FACTOR);
        let c3 = c1 / d;
        let f_lin = f_isom * lin_from;
        let v_lin = c3 - c1 / (f_lin + c2);
        let slope_lin = c1 / ((f_lin + c2) * (f_lin + c2));
        let v_zero = -b_eff * f_isom / a_rel;
        let slope_zero = b_eff * (f_isom + a_rel) / (a_rel * a_rel);
        // ForceVelocity::velocity.
        let f = ce / (fmax * q);
        let concentric = -b_eff * (f_isom - f) / (f + a_rel);
        let below_zero = v_zero + slope_zero * f;
        let eccentric = c3 - c1 / (f + c2);
        let beyond = v_lin + slope_lin * (f - f_lin);
        let v = select(
            f <= f_isom,
            select(f >= 0.0, concentric, below_zero),
            select(f <= f_lin, eccentric, beyond),
        );
        out.v_ce[k] = v * l_ce_opt;
        out.tendon_force[k] = tendon;
        out.ce_force[k] = ce;
        out.pee_force[k] = pee;
        out.f_isom[k] = f_isom_clamped;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::{contraction_at, evaluate_at, MuscleState};
    use proptest::prelude::*;

    fn muscles() -> Vec<MuscleParams> {
        // 19 muscles: two full blocks and a padded one; pennations, fibre types and tendon
        // references of every kind.
        (0..19)
            .map(|i| {
                let f = i as f64;
                let mut p = MuscleParams::from_appendix_f(
                    300.0 + 97.0 * f,
                    0.05 + 0.007 * f,
                    0.02 + 0.013 * f,
                    (7.0 * f) % 100.0,
                    (3.0 * f) % 30.0,
                    0.1 + 0.05 * f,
                );
                if i % 5 == 2 {
                    p.see_reference_length = Some(0.04 + 0.003 * f);
                }
                p
            })
            .collect()
    }

    /// Batch and scalar results of the same inputs, compared as bits.
    fn check(
        params: &[MuscleParams],
        stim: &[f64],
        activation: &[f64],
        l_ce: &[f64],
        l_mtu: &[f64],
    ) -> Result<(), TestCaseError> {
        let batch = MuscleBatch::new(params);
        let mut out = vec![MuscleOutput::default(); params.len()];
        batch.evaluate(stim, activation, l_ce, l_mtu, &mut out);
        let mut from_sink = vec![Contraction::default(); params.len()];
        batch.contraction(activation, l_ce, l_mtu, |i, c| from_sink[i] = c);
        let bits = |c: &Contraction| {
            [c.v_ce, c.tendon_force, c.ce_force, c.pee_force, c.f_isom].map(f64::to_bits)
        };
        for (i, p) in params.iter().enumerate() {
            let state = MuscleState {
                activation: activation[i],
                l_ce: l_ce[i],
            };
            let cos = p.pennation.cos();
            let expected = evaluate_at(p, cos, &state, stim[i], l_mtu[i]);
            prop_assert_eq!(
                expected.activation_rate.to_bits(),
                out[i].activation_rate.to_bits(),
                "muscle {}: activation rate {} vs {}",
                i,
                expected.activation_rate,
                out[i].activation_rate
            );
            prop_assert_eq!(
                bits(&expected.contraction),
                bits(&out[i].contraction),
                "muscle {}: {:?} vs {:?}",
                i,
                expected.contraction,
                out[i].contraction
            );
            let c = contraction_at(p, cos, activation[i], l_ce[i], l_mtu[i]);
            prop_assert_eq!(bits(&c), bits(&from_sink[i]), "muscle {}", i);
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// Lengths around every regime: slack and taut tendons, PEE in and out of tension,
        /// `F_isom` clamped and floored, concentric, eccentric and both linear
        /// continuations; activations and stimulations inside and outside `[0.01, 1]`.
        #[test]
        fn batch_is_the_scalar_code_bit_for_bit(
            x in prop::collection::vec((-0.2f64..1.3, 0.2f64..1.8, 0.0f64..2.5, -0.2f64..1.2), 19)
        ) {
            let params = muscles();
            let stim: Vec<f64> = x.iter().map(|v| v.0).collect();
            let activation: Vec<f64> = x.iter().map(|v| v.3).collect();
            let l_ce: Vec<f64> = params.iter().zip(&x).map(|(p, v)| v.1 * p.l_ce_opt).collect();
            // MTU lengths from slack to a tendon well past F_max.
            let l_mtu: Vec<f64> = params
                .iter()
                .zip(&x)
                .zip(&l_ce)
                .map(|((p, v), l)| p.l_slack * (0.98 + 0.04 * v.2) + l * p.pennation.cos())
                .collect();
            check(&params, &stim, &activation, &l_ce, &l_mtu)?;
        }
    }

    #[test]
    fn special_values_give_the_scalar_results() {
        let params = muscles();
        let n = params.len();
        let specials = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-300,
            ACTIVATION_MIN,
            1.0,
            1.0 / 3.33,
        ];
        for (j, &s) in specials.iter().enumerate() {
            let stim = vec![s; n];
            let activation: Vec<f64> = (0..n).map(|i| specials[(i + j) % specials.len()]).collect();
            let l_ce: Vec<f64> = params.iter().map(|p| p.l_ce_opt).collect();
            let l_mtu: Vec<f64> = params
                .iter()
                .enumerate()
                .map(|(i, p)| match (i + j) % 4 {
                    0 => p.slack_mtu_length(p.l_ce_opt),
                    1 => f64::NAN,
                    2 => specials[i % specials.len()],
                    _ => 2.0 * p.slack_mtu_length(p.l_ce_opt),
                })
                .collect();
            check(&params, &stim, &activation, &l_ce, &l_mtu).unwrap();
        }
    }

    #[test]
    fn one_muscle_and_exact_blocks() {
        for n in [1, LANES, 2 * LANES] {
            let params: Vec<MuscleParams> = muscles().into_iter().take(n).collect();
            let l_ce: Vec<f64> = params.iter().map(|p| 0.9 * p.l_ce_opt).collect();
            let l_mtu: Vec<f64> = params
                .iter()
                .map(|p| 1.02 * p.slack_mtu_length(p.l_ce_opt))
                .collect();
            check(&params, &vec![0.5; n], &vec![0.3; n], &l_ce, &l_mtu).unwrap();
        }
        let empty = MuscleBatch::new(&[]);
        assert!(empty.is_empty());
        empty.evaluate(&[], &[], &[], &[], &mut []);
    }
}
