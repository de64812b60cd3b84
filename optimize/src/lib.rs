//! Derivative-free optimisers for simulation-based objectives.
//!
//! A walking optimisation evaluates thousands of forward simulations, each a pure function of
//! its parameter vector. This crate holds what does not depend on the simulation:
//!
//! - [`evaluate`]: the [`Problem`](evaluate::Problem) a caller implements (dimension, bounds,
//!   one candidate's [`Evaluation`](evaluate::Evaluation)) and the batch-evaluation interface
//!   [`BatchEvaluator`](evaluate::BatchEvaluator), with a serial and a rayon implementation.
//!   An optimiser only ever sees whole batches, in candidate order, so another engine (for
//!   example MPI ranks) can evaluate a generation without changing the optimisation.
//! - [`cmaes`]: CMA-ES in Hansen's formulation ("The CMA Evolution Strategy: A Tutorial",
//!   arXiv:1604.00772, 2016), with bounds by a reflection transform.
//! - [`bremermann`]: Bremermann's (1970) random-direction line search with a quartic fit, the
//!   optimiser of the thesis (and of Anderson 1999, Nagano 2001).
//! - [`compass`]: compass search with one step per coordinate and combined moves (Kolda,
//!   Lewis and Torczon 2003), a deterministic local search for rugged objectives where moving
//!   all parameters at once costs more than moving one.
//! - [`driver`]: the generation loop with a checkpoint after every generation, a history
//!   file of whole rows and resume, so a run killed at any moment continues where it stopped
//!   and reproduces the uninterrupted run bit for bit.
//! - [`functions`]: standard test functions (sphere, Rosenbrock, Rastrigin).
//!
//! Determinism: every random number comes from one ChaCha8 stream per optimiser, whose
//! position is part of the checkpoint; candidates are evaluated independently and their
//! results gathered in candidate order, so a seed gives the same run on any number of threads.

pub mod bremermann;
pub mod cmaes;
pub mod compass;
pub mod driver;
pub mod evaluate;
pub mod functions;
#[cfg(feature = "mpi")]
pub mod mpi;
mod nonfinite;
pub mod rng;

pub use bremermann::{Bremermann, BremermannSettings};
pub use cmaes::{Cmaes, CmaesSettings};
pub use compass::{Compass, CompassSettings};
pub use driver::{
    read_checkpoint, resume, run, BestCandidate, Checkpoint, GenerationReport, RunError,
    RunSettings, RunSummary,
};
pub use evaluate::{BatchEvaluator, Bounds, Evaluation, Problem, RayonEvaluator, SerialEvaluator};

/// What an optimiser exposes to the generation loop: ask for a batch, tell its values.
///
/// `ask` returns the candidates of the next batch (phenotypes, inside the bounds); `tell`
/// receives their objective values in the same order. Implementations are plain data that
/// serialise completely (including the random stream), so a checkpoint restores them exactly.
pub trait Optimizer: serde::Serialize + serde::de::DeserializeOwned {
    /// A short name for files and messages (`cmaes`, `bremermann`, `compass`).
    fn name(&self) -> &'static str;
    /// The candidates of the next batch. Calling `ask` twice without `tell` returns the same
    /// batch.
    fn ask(&mut self) -> Vec<Vec<f64>>;
    /// The objective values of the last batch, in candidate order. Non-finite values are
    /// treated as worse than any finite value.
    fn tell(&mut self, values: &[f64]);
    /// The best candidate evaluated so far and its value (`None` before the first `tell`).
    fn best(&self) -> Option<(&[f64], f64)>;
    /// Why the optimiser stops on its own, if it does (`None` while it goes on).
    fn stop_reason(&self) -> Option<String>;
    /// Completed iterations (generations for CMA-ES, line searches for Bremermann, polls for
    /// the compass search).
    fn iteration(&self) -> u64;
}

/// A 64-bit FNV-1a hash of a configuration's bytes: processes that must build the same
/// [`Problem`] (the ranks of an MPI job, `mpi::Cluster::evaluator`) compare it and refuse to
/// run together when their configurations differ.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Orders objective values with non-finite values last, ties by index (deterministic).
pub(crate) fn rank(values: &[f64]) -> Vec<usize> {
    let key = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| key(values[a]).total_cmp(&key(values[b])).then(a.cmp(&b)));
    order
}
