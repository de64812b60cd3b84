//! Eight candidates per call, AVX-512 (`README.md`).
#[path = "../kin.rs"]
mod kin;
#[path = "../lanes_avx512.rs"]
mod lanes;
include!("../bench_main.rs");
