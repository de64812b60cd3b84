//! Sines and cosines of a batch of angles at once, for the generated code.
//!
//! Every generated function that needs the trigonometry of its joint angles (the mass matrix,
//! the kinematics stage, body poses, …) computes all of them first, in one call of
//! [`sin_cos`]. A call of libm's `sin` or `cos` takes about 12 ns each here and cannot be
//! vectorised; [`sin_cos`] is written without branches per angle so that the compiler runs it
//! over SIMD lanes (4 or 8 angles per instruction with AVX2 or AVX-512).
//!
//! The method is fdlibm's (FreeBSD `k_sin.c`, `k_cos.c`, `e_rem_pio2.c`): the angle is reduced
//! to `r ∈ [−π/4, π/4]` by the nearest multiple `k π/2` (Cody–Waite, π/2 in three parts of 33
//! bits so that each product `k · part` is exact), then fdlibm's minimax polynomials of degree
//! 13 (sine) and 14 (cosine) on `r`, and the quadrant `k mod 4` picks and signs them. The
//! result is within one unit in the last place of the correctly rounded value for every angle
//! of magnitude up to [`REDUCTION_LIMIT`] (tested against `f64::sin_cos`); a batch holding a
//! larger, infinite or NaN angle is computed by `f64::sin_cos` instead, angle by angle.
//!
//! The arithmetic is fixed (no fused multiply-adds, no reassociation: Rust never contracts
//! `a * b + c` on its own), so the results are the same bits on every x86-64 CPU and with any
//! libm, unlike libm's `sin`/`cos`, which select code by CPU features at load time.

// The constants are fdlibm's decimal literals, digit for digit, so that they can be checked
// against its sources; they round to the doubles fdlibm lists in hex (tested below).
#![allow(clippy::excessive_precision)]

/// Angles up to this magnitude are reduced by the three-part Cody–Waite scheme; beyond it,
/// `f64::sin_cos` does the batch.
pub const REDUCTION_LIMIT: f64 = 1.0e5;

// π/2 in three parts of 33 significant bits (fdlibm's pio2_1, pio2_2, pio2_3).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
// π/2 − PIO2_1 − PIO2_2 − PIO2_3 (fdlibm's pio2_3t).
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;
// 1.5 · 2⁵²: adding it rounds a double of magnitude below 2⁵¹ to the nearest integer, which
// then sits in the low bits of the sum's significand.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

// fdlibm's __kernel_sin coefficients.
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
// fdlibm's __kernel_cos coefficients.
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)` of each of the angles `x` (radians), element by element.
///
/// ```
/// let (s, c) = runtime::trig::sin_cos([0.0, 1.0, -2.5]);
/// assert_eq!(s[0], 0.0);
/// assert!((s[1] - 1.0f64.sin()).abs() <= f64::EPSILON);
/// assert!((c[2] - (-2.5f64).cos()).abs() <= f64::EPSILON);
/// ```
#[inline]
pub fn sin_cos<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let mut sin = [0.0; N];
    let mut cos = [0.0; N];
    // `!(|x| <= limit)`, so that NaN takes the exact path too; a fold without short circuit,
    // so that the check runs over SIMD lanes.
    let in_range = x
        .iter()
        .fold(true, |ok, v| ok & (v.abs() <= REDUCTION_LIMIT));
    if !in_range {
        for i in 0..N {
            (sin[i], cos[i]) = x[i].sin_cos();
        }
        return (sin, cos);
    }
    // Whole blocks of LANES angles, each a straight run of vector instructions, then the
    // remainder angle by angle (the same arithmetic, so the same bits).
    let whole = N - N % LANES;
    for start in (0..whole).step_by(LANES) {
        let block: &[f64; LANES] = x[start..start + LANES].try_into().expect("a whole block");
        let (s, c) = sin_cos_block(block);
        sin[start..start + LANES].copy_from_slice(&s);
        cos[start..start + LANES].copy_from_slice(&c);
    }
    for i in whole..N {
        (sin[i], cos[i]) = sin_cos_reduced(x[i]);
    }
    (sin, cos)
}

/// Angles per block: one AVX-512 register, two AVX2 registers.
const LANES: usize = 8;

#[inline(always)]
fn sin_cos_block(x: &[f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
    let mut sin = [0.0; LANES];
    let mut cos = [0.0; LANES];
    for i in 0..LANES {
        let (s, c) = sin_cos_reduced(x[i]);
        sin[i] = s;
        cos[i] = c;
    }
    (sin, cos)
}

/// `a − b` as the rounded difference and its rounding error (Dekker's Fast2Sum, three
/// operations). Exact when `|a| ≥ |b|`, and in the reduction also otherwise: there `a` and `b`
/// are multiples of 2⁻⁶⁷ (of 2⁻¹⁰¹ in the last round) less than 2⁵³ such units apart, so
/// `a − b` is exact and its error formula gives 0.
#[inline(always)]
fn fast_two_diff(a: f64, b: f64) -> (f64, f64) {
    let d = a - b;
    (d, (a - d) - b)
}

/// One angle of magnitude at most [`REDUCTION_LIMIT`]; no branches, so that it vectorises.
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    let shifted = x * std::f64::consts::FRAC_2_PI + ROUND_MAGIC;
    let quadrant = shifted.to_bits();
    let k = shifted - ROUND_MAGIC;
    // r = x − k π/2 as the pair (y0, y1). Each k · part is exact (|k| < 2²⁰, 33-bit parts);
    // x − k·PIO2_1 is exact too (Sterbenz: x lies within a factor 2 of k·PIO2_1 for k ≠ 0),
    // and the two further subtractions keep their rounding errors.
    let r1 = x - k * PIO2_1;
    let (r2, e2) = fast_two_diff(r1, k * PIO2_2);
    let (r3, e3) = fast_two_diff(r2, k * PIO2_3);
    let tail = k * PIO2_3T - (e2 + e3);
    let (y0, y1) = fast_two_diff(r3, tail);
    let z = y0 * y0;
    let w = z * z;
    // __kernel_sin(y0, y1, 1).
    let sr = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * y0;
    let s = y0 - ((z * (0.5 * y1 - v * sr) - y1) - v * S1);
    // __kernel_cos(y0, y1).
    let cr = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus_hz = 1.0 - hz;
    let c = one_minus_hz + (((1.0 - one_minus_hz) - hz) + (z * cr - y0 * y1));
    // Quadrant k mod 4 (the low bits of the shifted sum, two's complement for k < 0):
    // 0: (s, c), 1: (c, −s), 2: (−s, −c), 3: (−c, s).
    let odd = quadrant & 1 == 1;
    let (sin, cos) = if odd { (c, s) } else { (s, c) };
    let sin_sign = (quadrant & 2) << 62;
    let cos_sign = (quadrant.wrapping_add(1) & 2) << 62;
    let sin = f64::from_bits(sin.to_bits() ^ sin_sign);
    // sin(±0) = ±0 (the reduction's sums turn −0 into +0).
    let sin = if x == 0.0 { x } else { sin };
    (sin, f64::from_bits(cos.to_bits() ^ cos_sign))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place between `a` and the exact value `b` (given as the
    /// correctly rounded `f64` libm returns; glibc's sin and cos are correctly rounded in
    /// practice), measured in ulps of `b`.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let ulp = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        ((a - b) / ulp).abs()
    }

    fn check(angles: &[f64]) -> f64 {
        let mut worst = 0.0f64;
        for chunk in angles.chunks(8) {
            let mut x = [0.0; 8];
            x[..chunk.len()].copy_from_slice(chunk);
            let (s, c) = sin_cos(x);
            for (i, &xi) in chunk.iter().enumerate() {
                let (es, ec) = xi.sin_cos();
                worst = worst.max(ulps(s[i], es)).max(ulps(c[i], ec));
            }
        }
        worst
    }

    #[test]
    fn within_one_ulp_on_a_dense_grid_of_joint_angles() {
        let angles: Vec<f64> = (-200_000..=200_000).map(|i| i as f64 * 5.0e-5).collect();
        let worst = check(&angles);
        assert!(worst <= 1.0, "worst error {worst} ulp");
    }

    #[test]
    fn the_constants_are_fdlibms_doubles() {
        // e_rem_pio2.c's hex words.
        assert_eq!(PIO2_1.to_bits(), 0x3FF9_21FB_5440_0000);
        assert_eq!(PIO2_2.to_bits(), 0x3DD0_B461_1A60_0000);
        assert_eq!(PIO2_3.to_bits(), 0x3BA3_198A_2E00_0000);
        assert_eq!(PIO2_3T.to_bits(), 0x397B_839A_2520_49C1);
        // 33 significant bits each (the low 20 of the 52 stored are zero), so that k · part
        // is exact for |k| < 2²⁰, which REDUCTION_LIMIT keeps.
        for part in [PIO2_1, PIO2_2, PIO2_3] {
            assert_eq!(part.to_bits() & 0xF_FFFF, 0);
        }
        assert!(REDUCTION_LIMIT * std::f64::consts::FRAC_2_PI < f64::from(1u32 << 20));
        let sum = PIO2_1 + (PIO2_2 + (PIO2_3 + PIO2_3T));
        assert_eq!(sum, std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn exact_at_zero_and_signed_zero_kept() {
        let (s, c) = sin_cos([0.0, -0.0]);
        assert_eq!(s[0].to_bits(), 0.0f64.to_bits());
        assert_eq!(s[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(c, [1.0, 1.0]);
    }

    #[test]
    fn near_multiples_of_half_pi_the_small_result_keeps_its_relative_accuracy() {
        let mut angles = Vec::new();
        for k in -64i32..=64 {
            let centre = f64::from(k) * std::f64::consts::FRAC_PI_2;
            let mut x = centre;
            for _ in 0..40 {
                angles.push(x);
                x = f64::from_bits(x.to_bits() + 1);
            }
        }
        let worst = check(&angles);
        assert!(worst <= 1.0, "worst error {worst} ulp");
    }

    #[test]
    fn large_and_non_finite_angles_take_libm() {
        let x = [1.0, 1.0e6, f64::INFINITY, f64::NAN, -1.0e300];
        let (s, c) = sin_cos(x);
        for i in 0..x.len() {
            let (es, ec) = x[i].sin_cos();
            assert_eq!(s[i].to_bits(), es.to_bits(), "sin({})", x[i]);
            assert_eq!(c[i].to_bits(), ec.to_bits(), "cos({})", x[i]);
        }
        // One such angle sends the whole batch to libm, and the ordinary ones still agree.
        assert!(ulps(s[0], 1.0f64.sin()) == 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn within_one_ulp_up_to_the_reduction_limit(
            x in -REDUCTION_LIMIT..=REDUCTION_LIMIT,
            tiny in -1.0e-300f64..1.0e-300,
        ) {
            let (s, c) = sin_cos([x, tiny, x * 1e-3, -x]);
            for (i, xi) in [x, tiny, x * 1e-3, -x].into_iter().enumerate() {
                let (es, ec) = xi.sin_cos();
                prop_assert!(ulps(s[i], es) <= 1.0, "sin({xi}) = {} not {es}", s[i]);
                prop_assert!(ulps(c[i], ec) <= 1.0, "cos({xi}) = {} not {ec}", c[i]);
            }
        }
    }
}
