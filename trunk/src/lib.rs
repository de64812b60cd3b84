//! Trunk kinematics toolkit.
