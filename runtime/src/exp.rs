//! The exponential function, one value at a time or a batch at once, for the contact and
//! passive-moment laws (thesis 5.12 and 5.3).
//!
//! A state derivative of kudo2seg takes about 56 exponentials (two per contact point, two per
//! passive joint moment). A call of libm's `exp` cannot be vectorised and costs a function
//! call each; [`exp_in_place`] is written without branches per value, so that the compiler
//! runs a batch over SIMD lanes (8 values per instruction with AVX-512), and [`exp`] is the
//! same arithmetic for one value, so a batch and a loop of [`exp`] give the same bits.
//!
//! The method is fdlibm's (FreeBSD `e_exp.c`): `x = k·ln2 + r` with `k` the nearest integer to
//! `x/ln2` and `r = hi − lo` kept as the pair (`ln2` in two parts, the first with 32
//! significant bits so that `k·ln2_hi` is exact), then fdlibm's minimax rational form
//! `exp(r) = 1 + 2r / (2 − R(r))` with its degree-10 polynomial, and the scaling by `2^k` in
//! two exact steps (so that results down to the subnormal range are rounded once). Within one
//! unit in the last place of the correctly rounded value (tested against `f64::exp` over the
//! whole range). Overflow gives `+∞` (above 709.78), underflow `0` (below −745.13), NaN stays
//! NaN. The arithmetic is fixed (Rust never contracts `a·b + c` into a fused multiply-add),
//! so the results are the same bits on every x86-64 CPU and with any libm.

// The constants are fdlibm's decimal literals, digit for digit; they round to the doubles
// fdlibm lists in hex (tested below).
#![allow(clippy::excessive_precision)]

/// Above this, `exp` overflows to `+∞` (fdlibm's `o_threshold`).
const OVERFLOW: f64 = 7.097_827_128_933_839_730_96e+02;
/// Below this, `exp` underflows to `0` (fdlibm's `u_threshold`).
const UNDERFLOW: f64 = -7.451_332_191_019_411_084_20e+02;
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
// fdlibm's invln2, 1.44269504088896338700e+00: the double nearest log2(e).
const INV_LN2: f64 = std::f64::consts::LOG2_E;
const P1: f64 = 1.666_666_666_666_660_190_37e-01;
const P2: f64 = -2.777_777_777_701_559_338_42e-03;
const P3: f64 = 6.613_756_321_437_934_361_17e-05;
const P4: f64 = -1.653_390_220_546_525_153_90e-06;
const P5: f64 = 4.138_136_797_057_238_460_39e-08;
/// 1.5 · 2⁵²: adding it rounds a double of magnitude below 2⁵¹ to the nearest integer, which
/// then sits in the low bits of the sum's significand.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// Values per block: one AVX-512 register.
const LANES: usize = 8;

/// `eˣ`, bit for bit what [`exp_in_place`] gives for `x`.
///
/// ```
/// assert_eq!(runtime::exp::exp(0.0), 1.0);
/// let e = std::f64::consts::E;
/// assert!((runtime::exp::exp(1.0) - e).abs() <= e * f64::EPSILON);
/// assert_eq!(runtime::exp::exp(-800.0), 0.0);
/// assert_eq!(runtime::exp::exp(710.0), f64::INFINITY);
/// ```
#[inline]
pub const fn exp(x: f64) -> f64 {
    exp_branch_free(x)
}

/// Replace every value of `x` by its exponential: [`exp`] of each, in blocks that run over
/// SIMD lanes.
#[inline]
pub fn exp_in_place(x: &mut [f64]) {
    let mut blocks = x.chunks_exact_mut(LANES);
    for block in &mut blocks {
        let block: &mut [f64; LANES] = block.try_into().expect("a whole block");
        for v in block.iter_mut() {
            *v = exp_branch_free(*v);
        }
    }
    for v in blocks.into_remainder() {
        *v = exp_branch_free(*v);
    }
}

/// `2^k` for an integral `k` in `[−1022, 1023]`, from the exponent bits.
#[inline(always)]
const fn pow2(k: f64) -> f64 {
    let n = (k + ROUND_MAGIC)
        .to_bits()
        .wrapping_sub(ROUND_MAGIC.to_bits());
    f64::from_bits(n.wrapping_add(1023) << 52)
}

/// `if c { a } else { b }`, kept free of branches so that the loops vectorise.
#[inline(always)]
const fn select(c: bool, a: f64, b: f64) -> f64 {
    if c {
        a
    } else {
        b
    }
}

#[inline(always)]
const fn exp_branch_free(x: f64) -> f64 {
    // Inside the thresholds every lane computes the same finite steps; outside, the clamped
    // argument keeps `k` in range and the result is selected at the end.
    let xc = select(x > OVERFLOW, OVERFLOW, select(x < UNDERFLOW, UNDERFLOW, x));
    let xc = select(xc.is_nan(), 0.0, xc);
    // k = nearest integer to x / ln2, |k| ≤ 1075.
    let k = (xc * INV_LN2 + ROUND_MAGIC) - ROUND_MAGIC;
    let hi = xc - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // y · 2^k in two exact scalings, k = k1 + k2 with |k1|, |k2| ≤ 538.
    let k1 = (k * 0.5 + ROUND_MAGIC) - ROUND_MAGIC;
    let k2 = k - k1;
    let e = y * pow2(k1) * pow2(k2);
    let e = select(x > OVERFLOW, f64::INFINITY, e);
    let e = select(x < UNDERFLOW, 0.0, e);
    select(x.is_nan(), x, e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place between two finite positive doubles (or equal
    /// special values).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b || (a.is_nan() && b.is_nan()) {
            return 0;
        }
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn constants_are_fdlibms() {
        assert_eq!(OVERFLOW.to_bits(), 0x40862E42_FEFA39EF);
        assert_eq!(UNDERFLOW.to_bits(), 0xC0874910_D52D3051);
        assert_eq!(LN2_HI.to_bits(), 0x3FE62E42_FEE00000);
        assert_eq!(LN2_LO.to_bits(), 0x3DEA39EF_35793C76);
        assert_eq!(INV_LN2.to_bits(), 0x3FF71547_652B82FE);
        assert_eq!(P1.to_bits(), 0x3FC55555_5555553E);
        assert_eq!(P2.to_bits(), 0xBF66C16C_16BEBD93);
        assert_eq!(P3.to_bits(), 0x3F11566A_AF25DE2C);
        assert_eq!(P4.to_bits(), 0xBEBBBD41_C5D26BF1);
        assert_eq!(P5.to_bits(), 0x3E663769_72BEA4D0);
    }

    #[test]
    fn within_one_ulp_of_libm_on_a_grid_and_at_the_edges() {
        let mut worst = 0;
        let mut x = -745.0;
        while x < 709.7 {
            worst = worst.max(ulps(exp(x), x.exp()));
            x += 0.0137;
        }
        for x in [
            0.0, -0.0, 1e-300, -1e-300, 1e-20, -1e-20, 3.7e-9, 0.5, -0.5, 0.3465, 1.0397, -1.0397,
            20.0, 30.0, -49.0, 72.0, 700.0, 709.78, -708.0, -740.0, -745.1,
        ] {
            worst = worst.max(ulps(exp(x), x.exp()));
        }
        assert!(worst <= 1, "worst {worst} ulp");
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
    }

    #[test]
    fn special_values() {
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(709.8), f64::INFINITY);
        assert_eq!(exp(-746.0), 0.0);
        assert_eq!(exp(f64::MAX), f64::INFINITY);
        assert_eq!(exp(f64::MIN), 0.0);
        // Subnormal results.
        for x in [-710.0, -720.0, -730.0, -740.0, -745.0] {
            assert!(ulps(exp(x), x.exp()) <= 1, "{x}: {} vs {}", exp(x), x.exp());
            assert!(exp(x) > 0.0 && exp(x) < f64::MIN_POSITIVE);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        #[test]
        fn within_one_ulp_of_libm(x in -745.0f64..709.7) {
            let (ours, libm) = (exp(x), x.exp());
            prop_assert!(ulps(ours, libm) <= 1, "exp({x}) = {ours} vs libm {libm}");
        }

        #[test]
        fn a_batch_is_the_scalar_function(x in prop::collection::vec(-800.0f64..800.0, 0..40)) {
            let mut batch = x.clone();
            exp_in_place(&mut batch);
            for (b, v) in batch.iter().zip(&x) {
                prop_assert_eq!(b.to_bits(), exp(*v).to_bits(), "exp({})", v);
            }
        }
    }
}
