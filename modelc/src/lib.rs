//! modelc: the model compiler.
//!
//! Pipeline: [`model`] parses and validates a TOML model and lowers it to a
//! [`runtime::tree::Tree`]; [`expr`] is the hash-consed symbolic expression arena;
//! [`kane`] derives the equations of motion by Kane's method into that arena; [`emit`]
//! turns them into formatted Rust source.

pub mod expr;
