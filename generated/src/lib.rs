//! Generated models, one module per file in `models/`. Do not edit: run `cargo xtask codegen`.

use runtime::system::System;

#[rustfmt::skip]
pub mod chain;
#[rustfmt::skip]
pub mod double_pendulum;
#[rustfmt::skip]
pub mod free_body;
#[rustfmt::skip]
pub mod kudo1seg;
#[rustfmt::skip]
pub mod kudo2seg;
#[rustfmt::skip]
pub mod kudo2seg_hip;
#[rustfmt::skip]
pub mod kudo2seg_hip10;
#[rustfmt::skip]
pub mod kudo2seg_hip20;
#[rustfmt::skip]
pub mod kudo2seg_hip30;
#[rustfmt::skip]
pub mod kudo2seg_hip40;
#[rustfmt::skip]
pub mod kudo2seg_hip50;
#[rustfmt::skip]
pub mod kudo2seg_hip60;
#[rustfmt::skip]
pub mod kudo2seg_hip70;
#[rustfmt::skip]
pub mod kudo2seg_hip80;
#[rustfmt::skip]
pub mod kudo2seg_hip90;
#[rustfmt::skip]
pub mod kudo3seg;
#[rustfmt::skip]
pub mod kudo6seg;
#[rustfmt::skip]
pub mod kudo_skeleton;
#[rustfmt::skip]
pub mod muscle_arm;
#[rustfmt::skip]
pub mod pendulum;

/// Every generated model.
pub fn systems() -> &'static [&'static dyn System] {
    &[
        &chain::Chain,
        &double_pendulum::DoublePendulum,
        &free_body::FreeBody,
        &kudo1seg::Kudo1seg,
        &kudo2seg::Kudo2seg,
        &kudo2seg_hip::Kudo2segHip,
        &kudo2seg_hip10::Kudo2segHip10,
        &kudo2seg_hip20::Kudo2segHip20,
        &kudo2seg_hip30::Kudo2segHip30,
        &kudo2seg_hip40::Kudo2segHip40,
        &kudo2seg_hip50::Kudo2segHip50,
        &kudo2seg_hip60::Kudo2segHip60,
        &kudo2seg_hip70::Kudo2segHip70,
        &kudo2seg_hip80::Kudo2segHip80,
        &kudo2seg_hip90::Kudo2segHip90,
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
