//! Generated models, one module per file in `models/`. Do not edit: run `cargo xtask codegen`.

use runtime::system::System;

pub mod chain;
pub mod double_pendulum;
pub mod free_body;
pub mod kudo1seg;
pub mod kudo2seg;
pub mod kudo3seg;
pub mod kudo6seg;
pub mod kudo_skeleton;
pub mod muscle_arm;
pub mod pendulum;

/// Every generated model.
pub fn systems() -> &'static [&'static dyn System] {
    &[
        &chain::Chain,
        &double_pendulum::DoublePendulum,
        &free_body::FreeBody,
        &kudo1seg::Kudo1seg,
        &kudo2seg::Kudo2seg,
        &kudo3seg::Kudo3seg,
        &kudo6seg::Kudo6seg,
        &kudo_skeleton::KudoSkeleton,
        &muscle_arm::MuscleArm,
        &pendulum::Pendulum,
    ]
}

/// The generated model called `name`, if there is one.
pub fn find(name: &str) -> Option<&'static dyn System> {
    systems().iter().copied().find(|s| s.name() == name)
}
