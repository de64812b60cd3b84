//! Runtime for generated neuromusculoskeletal models.
//!
//! The generated code in `generated/` implements [`system::System`]; everything else here
//! works on any system: integrators, the sparse solve of `M u' = F`, and the numeric recursive
//! rigid-body algorithms that serve as an independent oracle and for inverse dynamics.
//! This crate never depends on `modelc`.

pub mod contact;
pub mod dynamics;
pub mod exp;
pub mod integrate;
pub mod muscle;
pub mod musculoskeletal;
pub mod passive;
pub mod rbd;
pub mod simulation;
pub mod solve;
pub mod stimulation;
pub mod system;
pub mod trig;
pub mod walking;
