//! Four candidates per call, AVX2 (`README.md`).
#[path = "../kin.rs"]
mod kin;
#[path = "../lanes_avx2.rs"]
mod lanes;
include!("../bench_main.rs");
