//! Generated models, one module per file in `models/`. Do not edit: run `cargo xtask codegen`.

use runtime::system::System;

/// Every generated model.
pub fn systems() -> &'static [&'static dyn System] {
    &[]
}

/// The generated model called `name`, if there is one.
pub fn find(name: &str) -> Option<&'static dyn System> {
    systems().iter().copied().find(|s| s.name() == name)
}
