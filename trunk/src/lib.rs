//! Trunk kinematics toolkit (thesis chapters 2 to 4).
//!
//! * [`markers`]: marker trajectories from OpenSim `.trc` and C3D files.
//! * [`layout`]: the marker names the tools expect.
//! * [`gait_events`]: heel strike and toe-off from foot markers, time normalisation.
//! * [`deformation`]: chapter 2's translational and angular deformation measures.
//! * [`lrb`]: chapter 3's linked-rigid-body models M1, M2, M3, M6 and their per-frame fit.
//! * [`aicc`]: chapter 4's AICc model selection.
//! * [`stats`]: Friedman, Wilcoxon signed-rank and Holm.
//! * [`synth`]: synthetic trunks with a known truth.
//! * [`plots`]: colour maps and curves as PNG.
//! * [`cli`]: the `nmsim trunk` subcommands.

// Index loops read better than iterator chains in the numeric code here.
#![allow(clippy::needless_range_loop)]

pub mod aicc;
pub mod cli;
pub mod deformation;
pub mod filter;
pub mod gait_events;
pub mod layout;
pub mod lrb;
pub mod markers;
pub mod plots;
pub mod stats;
pub mod study;
pub mod synth;
