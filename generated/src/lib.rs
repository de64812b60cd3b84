//! Generated models. Regenerate with `cargo xtask codegen`.
