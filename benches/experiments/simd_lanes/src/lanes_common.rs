// Shared by `lanes_avx2.rs` and `lanes_avx512.rs`, which include it after defining `Lanes`,
// `LANES`, `splat`, `from_array` and `to_array`: what does not depend on the register width.

impl Default for Lanes {
    fn default() -> Lanes {
        Lanes::splat(0.0)
    }
}

/// `+ − × ÷` lane by lane, one intrinsic each.
macro_rules! binary_ops {
    ($add:ident, $sub:ident, $mul:ident, $div:ident) => {
        binary_ops!(@one Add, add, $add);
        binary_ops!(@one Sub, sub, $sub);
        binary_ops!(@one Mul, mul, $mul);
        binary_ops!(@one Div, div, $div);
    };
    (@one $tr:ident, $f:ident, $intr:ident) => {
        impl std::ops::$tr for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, b: Lanes) -> Lanes {
                unsafe { Lanes($intr(self.0, b.0)) }
            }
        }
    };
}

/// The trigonometry batch of the generated code, lane by lane (`runtime::trig::sin_cos` on
/// each lane's angles, so each lane gets the scalar code's bits).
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
