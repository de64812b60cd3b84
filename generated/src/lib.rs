//! Generated models, one module per file in `models/`. Do not edit: run `cargo xtask codegen`.

use runtime::system::System;

pub mod chain;
pub mod double_pendulum;
pub mod free_body;
pub mod kudo_skeleton;
pub mod muscle_arm;
pub mod pendulum;

/// Every generated model.
pub fn systems() -> &'static [&'static dyn System] {
    &[
        &chain::Chain,
        &double_pendulum::DoublePendulum,
        &free_body::FreeBody,
        &kudo_skeleton::KudoSkeleton,
        &muscle_arm::MuscleArm,
        &pendulum::Pendulum,
    ]
}

/// The generated model called `name`, if there is one.
pub fn find(name: &str) -> Option<&'static dyn System> {
    systems().iter().copied().find(|s| s.name() == name)
}
