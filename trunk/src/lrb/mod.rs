//! Linked-rigid-body trunk models (chapters 3 and 4).

pub mod fit;
pub mod models;

pub use fit::{FitError, FitOptions, LrbModel, TrialFit};
pub use models::ModelKind;
