//! What the walking objective needs from a simulation, sample by sample ([`Trajectory`]),
//! and its recorder from a musculoskeletal simulation's outputs ([`TrajectoryRecorder`]).
//!
//! Every quantity comes from the state and the outputs at the sample through the generated
//! [`System`] functions: segment orientations from `body_poses`, the whole-body centre of mass
//! from `center_of_mass`, contact forces and muscle states from the ODE's outputs. The head
//! point's acceleration is exact at the sample (no differencing across samples): along the
//! path `q(s) = q + s·q̇ + s²/2·q̈` through the state (`q̇ = G(q, u)`, `q̈ = d/dt G(q, u)` with
//! `u̇` from the outputs), `r̈ = d²/ds² r(q(s))` at `s = 0`, by a central second difference in
//! `s` of the generated head pose (step [`ACCELERATION_STEP`]; the error is that of the
//! difference on a smooth function, not of the time grid).

use crate::muscle::energy::{
    basal_power, muscle_power, with_energy_masses, EnergyParams, MusclePower,
};
use crate::muscle::MuscleParams;
use crate::musculoskeletal::{contact_sides, Outputs, StateLayout};
use crate::system::{Pose, System};
use model_ir::tree::{Mat3, Vec3};

use super::segment_angles::{euler_zxy, SegmentAngles, SEGMENTS};

/// Step `s` (s) of the second difference for the head acceleration: truncation ~1e-5 m/s²
/// for the trunk's angular rates, rounding ~1e-8 m/s² (kudo2seg, `walking_kudo2seg` test).
pub const ACCELERATION_STEP: f64 = 1e-4;

/// Samples of a simulation as the objective sees them. Every vector has one entry per sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Body mass (kg).
    pub body_mass: f64,
    /// Basal metabolic power of the tissue not modelled (W), constant.
    pub basal_power: f64,
    /// Intended simulation length (s); the trajectory may end earlier.
    pub duration: f64,
    /// Sample times (s), increasing, the first at the simulation's start.
    pub times: Vec<f64>,
    /// Z-X-Y Euler angles of the 11 segments (rad).
    pub segment_angles: Vec<SegmentAngles>,
    /// Orientation of the head (body to ground, row-major).
    pub head_rotation: Vec<Mat3>,
    /// Acceleration of the head point in the ground frame (m/s²); x is fore-aft.
    pub head_acceleration: Vec<Vec3>,
    /// Height of the pelvis frame's origin (m).
    pub pelvis_height: Vec<f64>,
    /// Whole-body centre of mass (m).
    pub com: Vec<Vec3>,
    /// Magnitude of the total contact force (the vector sum over the foot's contact points)
    /// under the right and the left foot (N).
    pub foot_force: Vec<[f64; 2]>,
    /// Mean fore-aft (ground x) position of the right and the left foot's contact points (m):
    /// which foot is ahead.
    pub foot_x: Vec<[f64; 2]>,
    /// Metabolic power of all muscles together, by term (W).
    pub muscle_power: Vec<MusclePower>,
    /// The times of the energy samples (s), in time order: every row, and every accepted
    /// integrator step between rows when the recorder was given the steps
    /// ([`TrajectoryRecorder::record_step`]). A trajectory built without them (empty) has its
    /// rows as its energy samples. The objective integrates the metabolic power over these
    /// ([`super::objective::evaluate`]): where the integrator's error control put its steps,
    /// a muscle's fast fibre transient is resolved, which a fixed output grid can miss.
    pub energy_times: Vec<f64>,
    /// Metabolic power of all muscles together at each of [`Trajectory::energy_times`] (W).
    pub energy_power: Vec<MusclePower>,
    /// Why the simulation stopped before `duration`, if it did.
    pub stopped: Option<String>,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
}

/// A model the recorder cannot use.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RecorderError {
    #[error("model `{model}` has no body `{body}`, which the walking objective needs (it uses {})", needed.join(", "))]
    MissingBody {
        model: String,
        body: String,
        needed: Vec<&'static str>,
    },
    #[error("model `{model}` has no contact points marked right (`_r`) and left (`_l`), which toe-off detection needs")]
    NoFeet { model: String },
}

/// The indices of the objective's bodies in `sys.body_names()`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectiveBodies {
    /// The 11 segments of [`SEGMENTS`].
    pub segments: [usize; 11],
    pub head: usize,
    pub pelvis: usize,
}

impl ObjectiveBodies {
    /// Find the bodies by name.
    pub fn of(sys: &dyn System) -> Result<Self, RecorderError> {
        let names = sys.body_names();
        let needed: Vec<&'static str> = SEGMENTS.iter().copied().chain(["head"]).collect();
        let find = |body: &str| {
            names
                .iter()
                .position(|n| *n == body)
                .ok_or_else(|| RecorderError::MissingBody {
                    model: sys.name().to_string(),
                    body: body.to_string(),
                    needed: needed.clone(),
                })
        };
        let mut segments = [0; 11];
        for (slot, name) in segments.iter_mut().zip(SEGMENTS) {
            *slot = find(name)?;
        }
        Ok(ObjectiveBodies {
            segments,
            head: find("head")?,
            pelvis: find("pelvis")?,
        })
    }

    /// The segment angles in the body poses `poses`.
    pub fn angles(&self, poses: &[Pose]) -> SegmentAngles {
        let mut out = [[0.0; 3]; 11];
        for (a, &b) in out.iter_mut().zip(&self.segments) {
            *a = euler_zxy(&poses[b].rotation);
        }
        out
    }
}

/// The segment angles of `sys` at the generalised coordinates `q`.
pub fn posture_angles(sys: &dyn System, q: &[f64]) -> Result<SegmentAngles, RecorderError> {
    let bodies = ObjectiveBodies::of(sys)?;
    let mut poses = vec![Pose::default(); sys.body_names().len()];
    sys.body_poses(q, &mut poses);
    Ok(bodies.angles(&poses))
}

/// Fills a [`Trajectory`] from `(t, x, outputs)` of a musculoskeletal simulation
/// (the rows of [`crate::simulation::simulate`]).
pub struct TrajectoryRecorder<'a> {
    sys: &'a dyn System,
    layout: StateLayout,
    bodies: ObjectiveBodies,
    /// Head point in the head frame (m).
    head_point: Vec3,
    /// Muscle parameters with the energy model's masses
    /// ([`crate::muscle::energy::energy_mass`]).
    params: Vec<MuscleParams>,
    energy: EnergyParams,
    right: Vec<usize>,
    left: Vec<usize>,
    poses: Vec<Pose>,
    qdot: Vec<f64>,
    qddot: Vec<f64>,
    q_probe: Vec<f64>,
    u_probe: Vec<f64>,
    g_plus: Vec<f64>,
    g_minus: Vec<f64>,
    /// The samples so far.
    pub trajectory: Trajectory,
}

impl<'a> TrajectoryRecorder<'a> {
    /// A recorder for a simulation of `sys` meant to last `duration` s, with the head point
    /// `head_point` (head frame; the head's centre of mass is the natural choice) and the
    /// energy settings `energy`.
    pub fn new(
        sys: &'a dyn System,
        head_point: Vec3,
        energy: EnergyParams,
        duration: f64,
    ) -> Result<Self, RecorderError> {
        let bodies = ObjectiveBodies::of(sys)?;
        let (right, left) = contact_sides(sys);
        if right.is_empty() || left.is_empty() {
            return Err(RecorderError::NoFeet {
                model: sys.name().to_string(),
            });
        }
        let n = sys.n_q();
        let params = with_energy_masses(sys.muscle_params());
        Ok(TrajectoryRecorder {
            sys,
            layout: StateLayout::of(sys),
            bodies,
            head_point,
            params,
            energy,
            right,
            left,
            poses: vec![Pose::default(); sys.body_names().len()],
            qdot: vec![0.0; n],
            qddot: vec![0.0; n],
            q_probe: vec![0.0; n],
            u_probe: vec![0.0; n],
            g_plus: vec![0.0; n],
            g_minus: vec![0.0; n],
            trajectory: Trajectory {
                body_mass: sys.total_mass(),
                basal_power: basal_power(&energy, sys.total_mass()),
                duration,
                ..Default::default()
            },
        })
    }

    /// Head point position (ground frame) at coordinates `q`.
    fn head_position(&mut self, q: &[f64]) -> Vec3 {
        self.sys.body_poses(q, &mut self.poses);
        let pose = &self.poses[self.bodies.head];
        let r = &pose.rotation;
        let p = &self.head_point;
        std::array::from_fn(|i| pose.origin[i] + r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
    }

    /// Append the sample at time `t`, state `x` and the outputs evaluated there.
    pub fn record(&mut self, t: f64, x: &[f64], outputs: &Outputs) {
        let n = self.layout.n_q;
        let q = &x[..n];
        let u = &x[n..2 * n];

        // q̇ = G(q, u); q̈ = dG/dt along (q̇, u̇) by a central difference.
        self.sys.coordinate_rates(q, u, &mut self.qdot);
        let h = 1e-6;
        for sign in [1.0, -1.0] {
            for i in 0..n {
                self.q_probe[i] = q[i] + sign * h * self.qdot[i];
                self.u_probe[i] = u[i] + sign * h * outputs.udot[i];
            }
            let out = if sign > 0.0 {
                &mut self.g_plus
            } else {
                &mut self.g_minus
            };
            self.sys.coordinate_rates(&self.q_probe, &self.u_probe, out);
        }
        for i in 0..n {
            self.qddot[i] = (self.g_plus[i] - self.g_minus[i]) / (2.0 * h);
        }
        // r̈ along q(s) = q + s q̇ + s²/2 q̈.
        let s = ACCELERATION_STEP;
        let probe = |recorder: &mut Self, sign: f64| {
            let mut qs = std::mem::take(&mut recorder.q_probe);
            for i in 0..n {
                qs[i] = q[i] + sign * s * recorder.qdot[i] + 0.5 * s * s * recorder.qddot[i];
            }
            let r = recorder.head_position(&qs);
            recorder.q_probe = qs;
            r
        };
        let r_plus = probe(self, 1.0);
        let r_minus = probe(self, -1.0);
        let r0 = self.head_position(q);
        let acceleration: Vec3 =
            std::array::from_fn(|i| (r_plus[i] - 2.0 * r0[i] + r_minus[i]) / (s * s));

        // Poses at q (head_position(q) left them there).
        let angles = self.bodies.angles(&self.poses);
        let head_rotation = self.poses[self.bodies.head].rotation;
        let pelvis_height = self.poses[self.bodies.pelvis].origin[1];

        let power = self.power(x, outputs);
        let tr = &mut self.trajectory;
        tr.energy_times.push(t);
        tr.energy_power.push(power);
        tr.times.push(t);
        tr.segment_angles.push(angles);
        tr.head_rotation.push(head_rotation);
        tr.head_acceleration.push(acceleration);
        tr.pelvis_height.push(pelvis_height);
        tr.com.push(self.sys.center_of_mass(q));
        let total = |points: &[usize]| {
            let f = points.iter().fold([0.0; 3], |acc, &i| {
                let c = outputs.contact_forces[i];
                [acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]]
            });
            (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
        };
        tr.foot_force.push([total(&self.right), total(&self.left)]);
        let mean_x = |points: &[usize]| {
            points
                .iter()
                .map(|&i| outputs.contact_positions[i][0])
                .sum::<f64>()
                / points.len() as f64
        };
        tr.foot_x.push([mean_x(&self.right), mean_x(&self.left)]);
        tr.muscle_power.push(power);
    }

    /// Append the energy sample at an accepted integrator step between rows (time `t`, state
    /// `x`, the outputs evaluated there; [`crate::simulation::Sink::step`]). Given the steps,
    /// the trajectory's energy is integrated over them and the rows
    /// ([`Trajectory::energy_times`]); a recorder given only rows integrates over the rows.
    pub fn record_step(&mut self, t: f64, x: &[f64], outputs: &Outputs) {
        let power = self.power(x, outputs);
        let tr = &mut self.trajectory;
        tr.energy_times.push(t);
        tr.energy_power.push(power);
    }

    /// Metabolic power of all muscles together at state `x` with the outputs there.
    fn power(&self, x: &[f64], outputs: &Outputs) -> MusclePower {
        let l = self.layout;
        let (n, m) = (l.n_q, l.n_muscle);
        let activation = &x[2 * n..2 * n + m];
        let l_ce = &x[2 * n + m..2 * n + 2 * m];
        let mut power = MusclePower::default();
        for (i, p) in self.params.iter().enumerate() {
            let pw = muscle_power(
                p,
                &self.energy,
                outputs.stim[i],
                activation[i],
                l_ce[i],
                &outputs.muscles[i].contraction,
            );
            power.add(&pw);
        }
        power
    }

    /// Note that the simulation stopped early, and why.
    pub fn stopped(&mut self, why: String) {
        self.trajectory.stopped = Some(why);
    }

    /// The finished trajectory.
    pub fn finish(self) -> Trajectory {
        self.trajectory
    }
}
