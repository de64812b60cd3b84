//! `summary.json`: the walk's figures of merit, its objective and terms, its gait events and
//! the analysis window.

use super::analysis::joint_angles::Normative;
use super::analysis::trunk_joints::TrunkJointAnalysis;
use super::analysis::{AnalysisWindow, GaitEvents, WindowKind};
use super::WalkRecord;
use serde_json::{json, Value};

/// The objective's weights under their configuration keys (`c1`..`c4`, `c_rms_motion`).
pub fn weights_json(w: &runtime::walking::Weights) -> Value {
    json!({"c1": w.rms_ang, "c2": w.energy, "c3": w.head_acceleration, "c4": w.head_excursion, "c_rms_motion": w.rms_ang_motion})
}

/// The summary of `rec`.
pub fn summary(rec: &WalkRecord, events: &GaitEvents, window: &AnalysisWindow) -> Value {
    let terms = &rec.terms;
    let traj = &rec.trajectory;
    let w = &rec.objective_settings.weights;
    let min_pelvis = traj
        .pelvis_height
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let speed = (terms.t_end > 0.0).then(|| terms.distance / terms.t_end);
    let feet = |v: &[Vec<f64>; 2]| json!({"right": v[0], "left": v[1]});
    let kind = match window.kind {
        WindowKind::SecondStep => "second_step",
        WindowKind::FirstStep => "first_step_only",
        WindowKind::Partial => "partial_no_step",
    };
    json!({
        "model": rec.sys.name(),
        "stimulation": rec.sources.stimulation,
        "config": rec.sources.config,
        "initial_state": rec.sources.initial_state,
        "target": rec.sources.target,
        "duration_s": rec.config.duration,
        "simulated_until_s": rec.times.last().copied().unwrap_or(0.0),
        "integration": {
            "derivative_evaluations": rec.integration.evaluations,
            "accepted_steps": rec.integration.steps.map(|s| s.0),
            "rejected_steps": rec.integration.steps.map(|s| s.1),
            "rtol": rec.config.rtol,
            "atol": rec.config.atol,
            "jacobian_reuse": rec.config.jacobian_reuse,
            "stop_at_stimulation_edges": rec.config.stop_at_stimulation_edges,
            "steps_set_by": steps_set_by(rec, 10),
        },
        "rms_ang_deg": terms.rms_ang_deg,
        "energy_j_per_kg_m": terms.energy_gross_per_metre,
        "net_energy_j_per_kg_m": terms.energy_net_per_metre,
        "n_steps": terms.steps_completed,
        "steps_asked": rec.objective_settings.steps,
        "min_pelvis_height_m": min_pelvis.is_finite().then_some(min_pelvis),
        "speed_m_s": speed,
        "distance_m": terms.distance,
        "window_end_s": terms.t_end,
        "objective": terms.objective,
        "terms": {
            "rms_ang_deg": terms.rms_ang_deg,
            "energy_per_metre_j_per_kg_m": terms.energy_gross_per_metre,
            "rss_head_acceleration_m_per_s2": terms.rss_head_acceleration,
            "head_angular_displacement_deg": terms.head_angular_displacement_deg,
        },
        "terms_value": terms.terms_value,
        "final_posture_error_deg": terms.final_angle_error_deg.map(|e| super::analysis::posture_error::to_json(&super::analysis::posture_error::angle_errors(&e))),
        "penalties": {
            "missing_steps": terms.missing_step_penalty,
            "fall": terms.fall_penalty,
            "low_pelvis": terms.low_pelvis_penalty,
        },
        "weights": weights_json(w),
        "step_rule": {"min_step_time_s": rec.objective_settings.step_rule.min_step_time},
        "fell": terms.fall.is_some(),
        "fall": terms.fall.as_ref().map(|f| json!({"t_s": f.t, "reason": f.reason.to_string()})),
        "integration_stopped": rec.stopped,
        "step_toe_offs": terms.toe_offs.iter().map(|(f, t)| json!({"foot": f.name(), "t_s": t})).collect::<Vec<_>>(),
        "toe_offs_s": feet(&events.toe_offs),
        "heel_strikes_s": feet(&events.heel_strikes),
        "event_threshold_n": events.threshold,
        "analysis_window": {
            "kind": kind,
            "start_s": window.start,
            "end_s": window.end,
            "label": window.label,
        },
    })
}

/// The analysis's own checks and choices, for the summary's `analysis` key: how far the
/// inverse dynamics minus the passive moments is from the net muscle torque over the window
/// (N·m, at the six trunk coordinates, with differentiated and with exact accelerations), and
/// the normative speed class.
pub fn analysis_summary(
    trunk: &TrunkJointAnalysis,
    normative: Option<&Normative>,
    emg: Option<&str>,
) -> Value {
    json!({
        "trunk_torque_inverse_dynamics_minus_passive_vs_muscle_max_nm": trunk.worst_difference,
        "trunk_torque_exact_accelerations_max_nm": trunk.worst_difference_exact,
        "normative": normative.map(|n| json!({
            "source": n.kinematics.source,
            "condition": n.condition,
            "nondimensional_speed": n.nondimensional_speed,
            "leg_length_m": n.leg_length,
        })),
        "emg": emg,
    })
}

/// The `n` state variables that set the integrator's step size most often
/// ([`crate::commands::objective::Integration::step_leaders`]), each with its number of step
/// attempts and their share of all attempts.
fn steps_set_by(rec: &WalkRecord, n: usize) -> Value {
    rec.integration
        .step_leaders
        .iter()
        .take(n)
        .map(|l| json!({"variable": l.variable, "attempts": l.attempts, "share": l.share}))
        .collect()
}
