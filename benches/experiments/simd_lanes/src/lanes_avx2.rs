//! The lane type of the experiment (`README.md`): arithmetic by explicit intrinsics, one
//! instruction per operation for all lanes; the same IEEE operations as the scalar code, so
//! every lane computes bit for bit what the scalar function computes for its candidate.
#![allow(clippy::all)]
use std::arch::x86_64::*;
use std::ops::Neg;

/// Candidates per register.
pub const LANES: usize = 4;

/// 4 lanes of f64 in one AVX2 register, one lane per candidate simulation.
#[derive(Clone, Copy, Debug)]
pub struct Lanes(pub __m256d);

impl Lanes {
    #[inline(always)]
    pub fn splat(x: f64) -> Lanes {
        unsafe { Lanes(_mm256_set1_pd(x)) }
    }
    #[inline(always)]
    pub fn from_array(a: [f64; LANES]) -> Lanes {
        unsafe { Lanes(_mm256_loadu_pd(a.as_ptr())) }
    }
    #[inline(always)]
    pub fn to_array(self) -> [f64; LANES] {
        let mut a = [0.0; LANES];
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    pub fn sqrt(self) -> Lanes {
        unsafe { Lanes(_mm256_sqrt_pd(self.0)) }
    }
}

include!("lanes_common.rs");

binary_ops!(_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd);

impl Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        unsafe { Lanes(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))) }
    }
}

#[inline(always)]
pub fn in_range(x: Lanes, lo: Lanes, hi: Lanes) -> Lanes {
    unsafe {
        let a = _mm256_cmp_pd::<_CMP_LE_OQ>(lo.0, x.0);
        let b = _mm256_cmp_pd::<_CMP_LE_OQ>(x.0, hi.0);
        Lanes(_mm256_and_pd(_mm256_and_pd(a, b), _mm256_set1_pd(1.0)))
    }
}
