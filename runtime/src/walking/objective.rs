//! The objective of the thesis's walking optimisation (6.2.1, equation 6.4):
//!
//! ```text
//! J = C1·RMS_ang + C2·WBE_meter + C3·RSS_headacc + C4·S_headangdisp,
//! C1 = 1.0, C2 = 0.1, C3 = 0.02, C4 = 0.1 (as printed)
//! ```
//!
//! with the terms in the units the thesis reports them in: degrees, J/(kg·m), m/s², degrees.
//!
//! * **Window.** The simulation starts at right toe-off; step `k` ends at a toe-off of the
//!   other foot (left, right, left, ...). Toe-off is the instant the magnitude of a foot's
//!   total contact force falls below 5 % of body weight (6.2.1.5, 6.2.2.2), found as a downward
//!   crossing between samples and placed by linear interpolation; heel strike is the upward
//!   crossing. The window is from 0 to the toe-off ending the last step
//!   ([`ObjectiveSettings::steps`], 3 in the thesis), or to the last sample if that toe-off
//!   never comes.
//! * **What counts as a step** (the thesis does not say; [`StepRule`], [`steps`]). Step `k`
//!   ends at a toe-off of foot `X` (the stance foot) only if, since the previous step ended
//!   (`t_{k-1}`, 0 for the first), the other foot `Y` (the swing foot, which left the ground at
//!   `t_{k-1}`) struck the ground *ahead of* `X` (the mean fore-aft position of `Y`'s contact
//!   points beyond `X`'s at the heel strike), `Y` carries at least the threshold force at `X`'s
//!   toe-off (the weight was handed over), and the step lasted at least
//!   [`StepRule::min_step_time`] (0.3 s; human steps take 0.5–0.6 s). Without this rule a
//!   foot chattering on the ground (toe-offs 5 ms apart) completes "three steps" in 0.63 s
//!   and the objective ends there, which an optimiser finds.
//! * **Falls.** The pelvis origin dropping below [`ObjectiveSettings::fall_fraction`] of its
//!   starting height, a simulation that stopped early (diverged), non-finite samples, or no
//!   forward progress (the centre of mass not moving forward, so no energy per metre) end the
//!   walk at `t_fall` (no progress: at 0). Falls are looked for over the whole simulation,
//!   not only the window.
//! * **The objective** is the thesis's four weighted terms plus penalties outside the thesis,
//!   all zero for a walk of `steps` real steps that stays up with its pelvis above
//!   [`Penalties::low_pelvis_fraction`] (0.85) of its starting height:
//!
//!   ```text
//!   J = min(C1·RMS_ang + C2·WBE + C3·RSS + C4·S, V) + S_m·(steps − completed)
//!       + P·(1 − t_fall/duration) + L·(cm of the lowest pelvis below 0.85·h0)
//!   ```
//!
//!   `V` = [`Penalties::terms_cap`] (200: a fall's terms, measured up to the fall, can be
//!   meaningless, and a missing term counts as `V`), `S_m` = [`Penalties::missing_step`]
//!   (100), `P` = [`ObjectiveSettings::fall_penalty`] (500; `t_fall = duration` without a
//!   fall), `L` = [`Penalties::low_pelvis`] (10). The ranking this makes: every completed step,
//!   then every tenth of the simulation survived, weighs more than the walk's terms; a walk
//!   that stays up but sinks into a collapse after its last step (or crouches) pays for it;
//!   and `J` is always finite (at most about 1100). The thesis says only that a fall is
//!   penalised; the value it gave is not stated.

use crate::muscle::energy::MusclePower;
use model_ir::tree::Mat3;

use super::segment_angles::{angle_differences, rms_difference, rms_of, TargetMotion};
use super::trajectory::Trajectory;

/// The feet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Foot {
    Right,
    Left,
}

impl Foot {
    /// The other foot.
    pub fn other(self) -> Foot {
        match self {
            Foot::Right => Foot::Left,
            Foot::Left => Foot::Right,
        }
    }

    /// Index into [`Trajectory::foot_force`].
    pub fn index(self) -> usize {
        match self {
            Foot::Right => 0,
            Foot::Left => 1,
        }
    }

    /// `"right"` or `"left"`.
    pub fn name(self) -> &'static str {
        match self {
            Foot::Right => "right",
            Foot::Left => "left",
        }
    }
}

/// The weights `C1..C4` of equation 6.4, and one not in the thesis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    pub rms_ang: f64,
    pub energy: f64,
    pub head_acceleration: f64,
    pub head_excursion: f64,
    /// Not in the thesis (0 there): the weight of RMS_ang over the whole motion
    /// ([`ObjectiveTerms::rms_ang_over_motion_deg`], deg), a tracking term that asks for the
    /// measured motion all along, not only the final posture. Used to make a starting guess
    /// (docs/optimize.md); it enters `J` beside the four terms, under the same cap.
    pub rms_ang_motion: f64,
}

impl Default for Weights {
    /// As printed: `C1 = 1.0`, `C2 = 0.1`, `C3 = 0.02`, `C4 = 0.1`.
    fn default() -> Self {
        Weights {
            rms_ang: 1.0,
            energy: 0.1,
            head_acceleration: 0.02,
            head_excursion: 0.1,
            rms_ang_motion: 0.0,
        }
    }
}

/// Settings of [`evaluate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectiveSettings {
    pub weights: Weights,
    /// Steps in the window (the thesis simulates 3).
    pub steps: usize,
    /// The foot whose toe-off ends the first step (the simulation starts at right toe-off, so
    /// the left).
    pub first_toe_off: Foot,
    /// Toe-off threshold as a fraction of body weight (0.05).
    pub toe_off_fraction: f64,
    /// Gravity (m/s²) for the body weight.
    pub gravity: f64,
    /// A fall: the pelvis origin below this fraction of its starting height (0.75: for
    /// kudo2seg standing at 0.93 m, below 0.70 m).
    pub fall_fraction: f64,
    /// The fall penalty `P` per unit of the simulation's fraction lost (500: a fall at the
    /// start costs 500, against walking objectives of about 10 to 50).
    pub fall_penalty: f64,
    /// What counts as a step.
    pub step_rule: StepRule,
    /// Penalties added to the four terms (zero for a real walk that stays upright).
    pub penalties: Penalties,
}

/// What counts as a step (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRule {
    /// Shortest step (s) from the previous step's end (0.3).
    pub min_step_time: f64,
}

impl Default for StepRule {
    fn default() -> Self {
        StepRule { min_step_time: 0.3 }
    }
}

/// Penalties added to `J` for a walk that does not fall (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Penalties {
    /// Per step of [`ObjectiveSettings::steps`] not completed (100).
    pub missing_step: f64,
    /// The height, as a fraction of the pelvis origin's starting height, below which
    /// [`Penalties::low_pelvis`] applies (0.85: 0.79 m for kudo2seg's 0.93 m).
    pub low_pelvis_fraction: f64,
    /// Per centimetre the lowest pelvis height is below that (10).
    pub low_pelvis: f64,
    /// The most the four weighted terms count for, and what a missing term counts as (200).
    pub terms_cap: f64,
}

impl Default for Penalties {
    fn default() -> Self {
        Penalties {
            missing_step: 100.0,
            low_pelvis_fraction: 0.85,
            low_pelvis: 10.0,
            terms_cap: 200.0,
        }
    }
}

impl Default for ObjectiveSettings {
    fn default() -> Self {
        ObjectiveSettings {
            weights: Weights::default(),
            steps: 3,
            first_toe_off: Foot::Left,
            toe_off_fraction: 0.05,
            gravity: 9.81,
            fall_fraction: 0.75,
            fall_penalty: 500.0,
            step_rule: StepRule::default(),
            penalties: Penalties::default(),
        }
    }
}

/// Why a trajectory counts as a fall.
#[derive(Clone, Debug, PartialEq)]
pub enum FallReason {
    /// The pelvis origin went below the fall height (m).
    PelvisLow { height: f64, limit: f64 },
    /// The simulation stopped before its end.
    Diverged(String),
    /// A sample or a term is not finite.
    NonFinite(&'static str),
    /// The centre of mass did not move forward over the window (m).
    NoProgress { distance: f64 },
    /// No samples.
    Empty,
}

impl std::fmt::Display for FallReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FallReason::PelvisLow { height, limit } => {
                write!(
                    f,
                    "pelvis at {height:.3} m, below the fall height {limit:.3} m"
                )
            }
            FallReason::Diverged(why) => write!(f, "simulation stopped: {why}"),
            FallReason::NonFinite(what) => write!(f, "non-finite {what}"),
            FallReason::NoProgress { distance } => {
                write!(f, "no forward progress ({distance:.3} m)")
            }
            FallReason::Empty => write!(f, "no samples"),
        }
    }
}

/// A fall: when and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Fall {
    pub t: f64,
    pub reason: FallReason,
}

/// Energy over the window, by term (J).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EnergyTotals {
    pub activation_maintenance: f64,
    pub shortening_lengthening: f64,
    pub heat_floor: f64,
    pub work: f64,
    pub basal: f64,
}

impl EnergyTotals {
    /// Muscles and basal (J).
    pub fn gross(&self) -> f64 {
        self.muscles() + self.basal
    }

    /// Muscles only (J).
    pub fn muscles(&self) -> f64 {
        self.activation_maintenance + self.shortening_lengthening + self.heat_floor + self.work
    }
}

/// The terms, the objective and what they were computed from.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectiveTerms {
    /// RMS_ang at the window's end (deg).
    pub rms_ang_deg: Option<f64>,
    /// RMS over the window's samples against the target motion (deg), not in `J`.
    pub rms_ang_over_motion_deg: Option<f64>,
    /// What RMS_ang is made of: the final posture minus the target, angle by angle (deg,
    /// wrapped to (−180°, 180°]), in [`SEGMENTS`](super::segment_angles::SEGMENTS) ×
    /// [`AXES`](super::segment_angles::AXES) order.
    pub final_angle_error_deg: Option<super::segment_angles::SegmentAngles>,
    /// Gross energy per metre, the `J` term (J/(kg·m)).
    pub energy_gross_per_metre: Option<f64>,
    /// Energy per metre net of the basal rate (J/(kg·m)).
    pub energy_net_per_metre: Option<f64>,
    /// RSS_headacc (m/s²) and the extremes it is made of.
    pub rss_head_acceleration: Option<f64>,
    pub head_acceleration_max: Option<f64>,
    pub head_acceleration_min: Option<f64>,
    /// Head excursion about the ground x, y, z axes (deg) and their sum S_headangdisp.
    pub head_excursion_deg: Option<[f64; 3]>,
    pub head_angular_displacement_deg: Option<f64>,
    /// Toe-offs found in order, with their times (s).
    pub toe_offs: Vec<(Foot, f64)>,
    /// Steps completed (toe-offs in the expected alternation).
    pub steps_completed: usize,
    /// End of the window (s).
    pub t_end: f64,
    /// Forward travel of the centre of mass over the window (m).
    pub distance: f64,
    /// Energy over the window.
    pub energy: EnergyTotals,
    /// The fall, if the trajectory is one.
    pub fall: Option<Fall>,
    /// Lowest pelvis origin height over the whole simulation (m).
    pub min_pelvis_height: f64,
    /// The four weighted terms, capped ([`Penalties::terms_cap`]).
    pub terms_value: f64,
    /// [`Penalties::missing_step`] times the steps not completed.
    pub missing_step_penalty: f64,
    /// [`ObjectiveSettings::fall_penalty`] times the fraction of the simulation lost to a
    /// fall (0 without one).
    pub fall_penalty: f64,
    /// [`Penalties::low_pelvis`] times the centimetres below the low-pelvis height.
    pub low_pelvis_penalty: f64,
    /// The objective `J` (finite): the sum of the four.
    pub objective: f64,
}

/// Toe-offs of `foot` in `traj`: times (s) where its total contact force falls from at least
/// `threshold` to below it, interpolated linearly between samples.
pub fn toe_offs(traj: &Trajectory, foot: Foot, threshold: f64) -> Vec<f64> {
    crossings(traj, foot, threshold, false)
}

/// Heel strikes of `foot` in `traj`: times (s) where its total contact force rises from below
/// `threshold` to at least it, interpolated linearly between samples.
pub fn heel_strikes(traj: &Trajectory, foot: Foot, threshold: f64) -> Vec<f64> {
    crossings(traj, foot, threshold, true)
}

/// Where the force of `foot` crosses `threshold` upwards (`rising`) or downwards.
fn crossings(traj: &Trajectory, foot: Foot, threshold: f64, rising: bool) -> Vec<f64> {
    let f = |k: usize| traj.foot_force[k][foot.index()];
    let mut out = Vec::new();
    for k in 1..traj.len() {
        let (f0, f1) = (f(k - 1), f(k));
        let crossed = if rising {
            f0 < threshold && f1 >= threshold
        } else {
            f0 >= threshold && f1 < threshold
        };
        if crossed {
            let (t0, t1) = (traj.times[k - 1], traj.times[k]);
            let w = (f0 - threshold) / (f0 - f1);
            out.push(t0 + w * (t1 - t0));
        }
    }
    out
}

/// `f(k)` interpolated linearly at time `t` (clamped to the samples).
fn at_time(traj: &Trajectory, t: f64, f: impl Fn(usize) -> f64) -> f64 {
    let n = traj.len();
    let k = traj.times.partition_point(|&s| s < t);
    if k == 0 {
        f(0)
    } else if k >= n {
        f(n - 1)
    } else {
        lerp(traj, k, t, f)
    }
}

/// The steps of `traj` by `rule` (see the module docs): at most `count` of them, each the
/// stance foot whose toe-off ended it and the time (s), the first ended by `first`.
pub fn steps(
    traj: &Trajectory,
    first: Foot,
    count: usize,
    threshold: f64,
    rule: &StepRule,
) -> Vec<(Foot, f64)> {
    let mut out = Vec::new();
    if traj.is_empty() || traj.foot_x.len() != traj.len() {
        return out;
    }
    let feet = [Foot::Right, Foot::Left];
    let toe = feet.map(|f| toe_offs(traj, f, threshold));
    let strikes = feet.map(|f| heel_strikes(traj, f, threshold));
    let x = |foot: Foot, t: f64| at_time(traj, t, |k| traj.foot_x[k][foot.index()]);
    let force = |foot: Foot, t: f64| at_time(traj, t, |k| traj.foot_force[k][foot.index()]);
    let mut stance = first;
    let mut after = traj.times[0];
    while out.len() < count {
        let swing = stance.other();
        let Some(&landed) = strikes[swing.index()]
            .iter()
            .find(|&&t| t > after && x(swing, t) > x(stance, t))
        else {
            break;
        };
        let Some(&ended) = toe[stance.index()].iter().find(|&&t| {
            t > landed && t >= after + rule.min_step_time && force(swing, t) >= threshold
        }) else {
            break;
        };
        out.push((stance, ended));
        after = ended;
        stance = swing;
    }
    out
}

/// The rotation vector (axis × angle, rad) of a rotation matrix.
pub fn rotation_vector(r: &Mat3) -> [f64; 3] {
    // R − Rᵀ = 2 sin θ [axis]×, trace R = 1 + 2 cos θ.
    let w = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    let sin = 0.5 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let cos = 0.5 * (r[0][0] + r[1][1] + r[2][2] - 1.0);
    let angle = sin.atan2(cos);
    // θ / (2 sin θ) → 1/2 as θ → 0.
    let scale = if sin < 1e-12 { 0.5 } else { 0.5 * angle / sin };
    [w[0] * scale, w[1] * scale, w[2] * scale]
}

fn mul_transpose(a: &Mat3, b: &Mat3) -> Mat3 {
    // a · bᵀ
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[j][k]).sum()))
}

/// Linear interpolation of `f(k)` at time `t` between samples `k − 1` and `k`.
fn lerp(traj: &Trajectory, k: usize, t: f64, f: impl Fn(usize) -> f64) -> f64 {
    if k == 0 {
        return f(0);
    }
    let (t0, t1) = (traj.times[k - 1], traj.times[k]);
    let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
    f(k - 1) + w * (f(k) - f(k - 1))
}

/// The objective's energy rule: per component, the trapezoid of the rates `rate(k, out)` at the
/// samples `times[0..=k_end]` over `[times[0], t_end]`, the last interval cut at `t_end` with
/// the rate interpolated there; the integrals are written to `out` (one per component). Each
/// sample's rate is asked for once, in order. [`evaluate`] uses it for the energy term; an
/// analysis that splits the energy (by muscle, say) gets parts that add up to it.
pub fn window_trapezoid(
    times: &[f64],
    k_end: usize,
    t_end: f64,
    rate: &mut dyn FnMut(usize, &mut [f64]),
    out: &mut [f64],
) {
    let n = out.len();
    out.fill(0.0);
    let (mut p0, mut p1) = (vec![0.0; n], vec![0.0; n]);
    rate(0, &mut p0);
    for k in 1..=k_end {
        rate(k, &mut p1);
        let (t0, t1) = (times[k - 1], times[k].min(t_end));
        if t1 > t0 {
            let w = (t1 - t0) / (times[k] - t0);
            for i in 0..n {
                let end = p0[i] + w * (p1[i] - p0[i]);
                out[i] += 0.5 * (p0[i] + end) * (t1 - t0);
            }
        }
        std::mem::swap(&mut p0, &mut p1);
    }
}

fn power_total(p: &MusclePower) -> [f64; 4] {
    [
        p.activation_maintenance,
        p.shortening_lengthening,
        p.heat_floor,
        p.work,
    ]
}

/// Evaluate the objective of `traj` against `target` (see the module docs).
pub fn evaluate(
    traj: &Trajectory,
    target: &TargetMotion,
    settings: &ObjectiveSettings,
) -> ObjectiveTerms {
    let mut terms = ObjectiveTerms {
        rms_ang_deg: None,
        rms_ang_over_motion_deg: None,
        final_angle_error_deg: None,
        energy_gross_per_metre: None,
        energy_net_per_metre: None,
        rss_head_acceleration: None,
        head_acceleration_max: None,
        head_acceleration_min: None,
        head_excursion_deg: None,
        head_angular_displacement_deg: None,
        toe_offs: Vec::new(),
        steps_completed: 0,
        t_end: 0.0,
        distance: 0.0,
        energy: EnergyTotals::default(),
        fall: None,
        min_pelvis_height: f64::NAN,
        terms_value: 0.0,
        missing_step_penalty: 0.0,
        fall_penalty: 0.0,
        low_pelvis_penalty: 0.0,
        objective: 0.0,
    };
    let n = traj.len();
    let p = &settings.penalties;
    // J of a walk that went nowhere before `t`: no terms, no steps, fallen at `t`.
    let penalty = |t: f64| {
        let d = traj.duration.max(f64::MIN_POSITIVE);
        let t = if t.is_finite() { t.clamp(0.0, d) } else { 0.0 };
        p.terms_cap + p.missing_step * settings.steps as f64 + settings.fall_penalty * (1.0 - t / d)
    };
    if n == 0 {
        terms.fall = Some(Fall {
            t: 0.0,
            reason: FallReason::Empty,
        });
        terms.objective = penalty(0.0);
        return terms;
    }

    // The first sample that is not finite, and the first below the fall height.
    let finite = |k: usize| {
        traj.times[k].is_finite()
            && traj.pelvis_height[k].is_finite()
            && traj.com[k].iter().all(|v| v.is_finite())
            && traj.foot_force[k].iter().all(|v| v.is_finite())
            && traj
                .foot_x
                .get(k)
                .is_some_and(|x| x.iter().all(|v| v.is_finite()))
            && traj.head_acceleration[k].iter().all(|v| v.is_finite())
            && traj.head_rotation[k]
                .iter()
                .flatten()
                .all(|v| v.is_finite())
            && traj.segment_angles[k]
                .iter()
                .flatten()
                .all(|v| v.is_finite())
            && power_total(&traj.muscle_power[k])
                .iter()
                .all(|v| v.is_finite())
    };
    let limit = settings.fall_fraction * traj.pelvis_height[0];
    let mut usable = n;
    let mut fall: Option<Fall> = None;
    for k in 0..n {
        if !finite(k) {
            usable = k;
            fall = Some(Fall {
                t: if k > 0 { traj.times[k - 1] } else { 0.0 },
                reason: FallReason::NonFinite("sample"),
            });
            break;
        }
        if traj.pelvis_height[k] < limit {
            usable = k + 1;
            fall = Some(Fall {
                t: traj.times[k],
                reason: FallReason::PelvisLow {
                    height: traj.pelvis_height[k],
                    limit,
                },
            });
            break;
        }
    }
    if fall.is_none() {
        if let Some(why) = &traj.stopped {
            fall = Some(Fall {
                t: traj.times[n - 1],
                reason: FallReason::Diverged(why.clone()),
            });
        }
    }
    if usable == 0 {
        terms.fall = fall;
        terms.objective = penalty(0.0);
        return terms;
    }
    terms.min_pelvis_height = traj.pelvis_height[..usable]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let view = Trajectory {
        times: traj.times[..usable].to_vec(),
        foot_force: traj.foot_force[..usable].to_vec(),
        foot_x: traj.foot_x[..usable].to_vec(),
        ..Default::default()
    };

    // The steps.
    let threshold = settings.toe_off_fraction * traj.body_mass * settings.gravity;
    terms.toe_offs = steps(
        &view,
        settings.first_toe_off,
        settings.steps,
        threshold,
        &settings.step_rule,
    );
    let after = terms.toe_offs.last().map_or(f64::NEG_INFINITY, |s| s.1);
    terms.steps_completed = terms.toe_offs.len();
    let t_last = view.times[usable - 1];
    let t_end = if terms.steps_completed == settings.steps {
        after
    } else {
        t_last
    };
    terms.t_end = t_end;
    // Samples 0..=k_end, the last one cut at t_end (interpolated).
    let k_end = view.times.partition_point(|&t| t < t_end).min(usable - 1);

    // RMS_ang at t_end (posture interpolated between the bracketing samples).
    let final_angles = {
        let mut a = traj.segment_angles[k_end];
        if k_end > 0 {
            let (t0, t1) = (traj.times[k_end - 1], traj.times[k_end]);
            let w = if t1 > t0 {
                (t_end - t0) / (t1 - t0)
            } else {
                1.0
            };
            let before = &traj.segment_angles[k_end - 1];
            for (s, seg) in a.iter_mut().enumerate() {
                for (j, v) in seg.iter_mut().enumerate() {
                    let a0 = before[s][j];
                    *v = a0 + w * super::segment_angles::angle_difference(*v, a0);
                }
            }
        }
        a
    };
    let final_error = angle_differences(&final_angles, &target.at(1.0));
    terms.rms_ang_deg = Some(rms_of(&final_error).to_degrees());
    terms.final_angle_error_deg = Some(final_error.map(|seg| seg.map(f64::to_degrees)));
    let mut sum_sq = 0.0;
    for k in 0..=k_end {
        let tau = if t_end > 0.0 {
            traj.times[k] / t_end
        } else {
            1.0
        };
        let r = rms_difference(&traj.segment_angles[k], &target.at(tau.min(1.0)));
        sum_sq += r * r;
    }
    terms.rms_ang_over_motion_deg = Some((sum_sq / (k_end + 1) as f64).sqrt().to_degrees());

    // Energy: trapezoid over the energy samples in [0, t_end] (the rows when there are none).
    let mut e = [0.0; 4];
    let (e_times, e_power) = if traj.energy_times.is_empty() {
        (&traj.times[..usable], &traj.muscle_power[..usable])
    } else {
        (&traj.energy_times[..], &traj.energy_power[..])
    };
    let k_energy = e_times
        .partition_point(|&t| t < t_end)
        .min(e_times.len() - 1);
    window_trapezoid(
        e_times,
        k_energy,
        t_end,
        &mut |k, p| p.copy_from_slice(&power_total(&e_power[k])),
        &mut e,
    );
    let t0 = traj.times[0];
    terms.energy = EnergyTotals {
        activation_maintenance: e[0],
        shortening_lengthening: e[1],
        heat_floor: e[2],
        work: e[3],
        basal: traj.basal_power * (t_end - t0),
    };
    let com_end = lerp(traj, k_end, t_end, |k| traj.com[k][0]);
    terms.distance = com_end - traj.com[0][0];
    let per_metre = |energy: f64| {
        crate::muscle::energy::energy_per_metre(energy, traj.body_mass, terms.distance)
    };
    terms.energy_gross_per_metre = per_metre(terms.energy.gross());
    terms.energy_net_per_metre = per_metre(terms.energy.muscles());

    // Head terms over the samples inside the window, the excursion's last increment cut
    // at t_end.
    let k_in = traj.times[..usable].partition_point(|&t| t <= t_end).max(1) - 1;
    let ax = (0..=k_in).map(|k| traj.head_acceleration[k][0]);
    let max = ax.clone().fold(f64::NEG_INFINITY, f64::max);
    let min = ax.fold(f64::INFINITY, f64::min);
    terms.head_acceleration_max = Some(max);
    terms.head_acceleration_min = Some(min);
    terms.rss_head_acceleration = Some((max * max + min * min).sqrt());

    let mut phi = [0.0; 3];
    let (mut lo, mut hi) = ([0.0f64; 3], [0.0f64; 3]);
    let mut accumulate = |k: usize, fraction: f64| {
        let step = rotation_vector(&mul_transpose(
            &traj.head_rotation[k],
            &traj.head_rotation[k - 1],
        ));
        for i in 0..3 {
            phi[i] += fraction * step[i];
            lo[i] = lo[i].min(phi[i]);
            hi[i] = hi[i].max(phi[i]);
        }
    };
    for k in 1..=k_in {
        accumulate(k, 1.0);
    }
    if k_in + 1 < usable && t_end > traj.times[k_in] {
        let (t0, t1) = (traj.times[k_in], traj.times[k_in + 1]);
        accumulate(k_in + 1, (t_end - t0) / (t1 - t0));
    }
    let excursion: [f64; 3] = std::array::from_fn(|i| (hi[i] - lo[i]).to_degrees());
    terms.head_excursion_deg = Some(excursion);
    terms.head_angular_displacement_deg = Some(excursion.iter().sum());

    // The objective.
    if fall.is_none() && terms.distance <= 0.0 {
        fall = Some(Fall {
            t: t_end,
            reason: FallReason::NoProgress {
                distance: terms.distance,
            },
        });
    }
    let w = &settings.weights;
    let value = match (
        terms.rms_ang_deg,
        terms.energy_gross_per_metre,
        terms.rss_head_acceleration,
        terms.head_angular_displacement_deg,
    ) {
        (Some(a), Some(b), Some(c), Some(d)) => {
            let thesis =
                w.rms_ang * a + w.energy * b + w.head_acceleration * c + w.head_excursion * d;
            // Added only when asked for, so that the thesis's J keeps its exact arithmetic.
            match terms.rms_ang_over_motion_deg {
                Some(m) if w.rms_ang_motion != 0.0 => thesis + w.rms_ang_motion * m,
                _ => thesis,
            }
        }
        _ => f64::NAN,
    };
    if fall.is_none() && !value.is_finite() {
        fall = Some(Fall {
            t: t_end,
            reason: FallReason::NonFinite("objective term"),
        });
    }
    let d = traj.duration.max(f64::MIN_POSITIVE);
    terms.terms_value = if value.is_finite() {
        value.min(p.terms_cap)
    } else {
        p.terms_cap
    };
    terms.missing_step_penalty =
        p.missing_step * settings.steps.saturating_sub(terms.steps_completed) as f64;
    terms.fall_penalty = match &fall {
        Some(Fall {
            reason: FallReason::NoProgress { .. },
            ..
        }) => settings.fall_penalty,
        Some(f) => settings.fall_penalty * (1.0 - f.t.clamp(0.0, d) / d),
        None => 0.0,
    };
    let low = p.low_pelvis_fraction * traj.pelvis_height[0];
    terms.low_pelvis_penalty = p.low_pelvis * 100.0 * (low - terms.min_pelvis_height).max(0.0);
    terms.objective = terms.terms_value
        + terms.missing_step_penalty
        + terms.fall_penalty
        + terms.low_pelvis_penalty;
    terms.fall = fall;
    terms
}
