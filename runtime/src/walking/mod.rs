//! Walking (thesis chapter 6): what the stimulation optimisation minimises.
//!
//! * [`segment_angles`]: the 33 segment Euler angles of RMS_ang (Z-X-Y), target motions over
//!   normalised time and their CSV form.
//! * [`trajectory`]: the samples the objective reads ([`Trajectory`]) and their recorder from
//!   a musculoskeletal simulation ([`TrajectoryRecorder`]).
//! * [`objective`]: equation 6.4 and its four terms, toe-off detection, falls
//!   ([`objective::evaluate`]).

pub mod objective;
pub mod segment_angles;
pub mod trajectory;

pub use objective::{
    evaluate, window_trapezoid, Fall, FallReason, Foot, ObjectiveSettings, ObjectiveTerms,
    Penalties, StepRule, Weights,
};
pub use segment_angles::{SegmentAngles, TargetError, TargetMotion, SEGMENTS};
pub use trajectory::{
    posture_angles, ObjectiveBodies, RecorderError, Trajectory, TrajectoryRecorder,
};
