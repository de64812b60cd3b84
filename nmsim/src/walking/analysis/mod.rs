//! The analysis of a walking result, as the thesis's chapter 6 does it: the second step only
//! (left toe-off to right toe-off), normalised to 0–100 % ([`events`]). One module per figure
//! family; each computes its curves (tested) and draws them ([`plot`]).
//!
//! * [`trunk_joints`]: lumbar and thoracic angles, net muscle torque against Newton–Euler
//!   inverse dynamics of the same motion (figures 6.3 to 6.6).
//! * [`trunk_muscles`]: the trunk muscles' activations and forces (appendices D and E).
//! * [`stick_figure`]: sagittal and frontal snapshots of the whole walk (figure 6.2).
//! * [`joint_angles`]: joint angles against the Gait2392 trial and Schwartz 2008.
//! * [`emg`]: the leg muscles' activation timing against measured EMG envelopes.
//! * [`posture_error`]: RMS_ang angle by angle (the final posture minus the target).
//! * [`muscle_energy`]: the energy per metre muscle by muscle.
//! * [`plot`]: panels of curves as PNG, each figure labelled with its window.

pub mod emg;
pub mod events;
pub mod joint_angles;
pub mod muscle_energy;
pub mod plot;
pub mod posture_error;
pub mod static_optimum;
pub mod stick_figure;
pub mod trunk_joints;
pub mod trunk_muscles;

pub use events::{AnalysisWindow, GaitEvents, Resampler, WindowKind};
