//! The lane type of the experiment (`README.md`): arithmetic by explicit intrinsics, one
//! instruction per operation for all lanes; the same IEEE operations as the scalar code, so
//! every lane computes bit for bit what the scalar function computes for its candidate.
#![allow(clippy::all)]
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Candidates per register.
pub const LANES: usize = 4;

/// 4 lanes of f64 in one AVX2 register, one lane per candidate simulation.
#[derive(Clone, Copy, Debug)]
pub struct Lanes(pub __m256d);

impl Default for Lanes {
    fn default() -> Lanes {
        Lanes::splat(0.0)
    }
}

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

macro_rules! op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, b: Lanes) -> Lanes {
                unsafe { Lanes($intr(self.0, b.0)) }
            }
        }
    };
}
op!(Add, add, _mm256_add_pd);
op!(Sub, sub, _mm256_sub_pd);
op!(Mul, mul, _mm256_mul_pd);
op!(Div, div, _mm256_div_pd);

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

#[inline(always)]
pub fn sin_cos_lanes<const N: usize>(x: [Lanes; N]) -> ([Lanes; N], [Lanes; N]) {
    let xa: [[f64; LANES]; N] = std::array::from_fn(|i| x[i].to_array());
    let mut s = [[0.0; LANES]; N];
    let mut c = [[0.0; LANES]; N];
    for lane in 0..LANES {
        let xs: [f64; N] = std::array::from_fn(|i| xa[i][lane]);
        let (ls, lc) = runtime::trig::sin_cos(xs);
        for i in 0..N {
            s[i][lane] = ls[i];
            c[i][lane] = lc[i];
        }
    }
    (
        std::array::from_fn(|i| Lanes::from_array(s[i])),
        std::array::from_fn(|i| Lanes::from_array(c[i])),
    )
}
