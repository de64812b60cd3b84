//! The interface every generated model implements, and the mutable data that goes with it.
//!
//! As in MuJoCo's split of `mjModel` from `mjData`: a [`System`] is immutable (its constants
//! are baked into the generated code), while [`crate::dynamics::Data`] holds the state, the inputs, the outputs
//! of each stage and the scratch, all allocated once by [`crate::dynamics::Data::new`].
//!
//! Slice arguments must have the lengths the method documents (`n_q`, `n_q * n_q`,
//! `n_points`, ...). The lengths are a programming contract, checked once at the top of each
//! generated method; user input is checked before it gets here.

use crate::muscle::MuscleParams;
use crate::passive::PassiveMoment;
use model_ir::tree::{Mat3, Vec3};

/// Pose of a body frame in the ground frame.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose {
    /// Maps body-frame vectors to ground-frame vectors, row-major.
    pub rotation: Mat3,
    /// Body frame origin in the ground frame (m).
    pub origin: Vec3,
}

/// The line of action of a muscle path segment per unit tension, in Plücker form in the
/// ground frame: `(w e, p × w e)`, with `e` the unit vector from the segment's first path
/// point `p` to its last one and `w` 1 while the segment is part of the path (else 0). A
/// tension `T` pulls the first point's link with the wrench `+T line` (force, and moment about
/// the ground origin) and the last point's link with `−T line`.
pub type Line = [f64; 6];

/// Kinetic and potential energy (J). Potential energy is `-m g · r_com`, zero at the origin.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Energy {
    pub kinetic: f64,
    pub potential: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// Equations of motion `M(q) u' = F(q, u, loads)`, `q' = G(q, u)` of one model, with its
/// kinematic outputs. Implemented by each generated module.
pub trait System: Sync {
    /// Model name (`[model] name`).
    fn name(&self) -> &'static str;
    /// Model file the code was generated from, relative to the workspace root.
    fn source_file(&self) -> &'static str;
    /// Coordinate names; their index is the coordinate and speed index.
    fn coordinate_names(&self) -> &'static [&'static str];
    /// Number of coordinates `n_q` (= number of speeds).
    fn n_q(&self) -> usize {
        self.coordinate_names().len()
    }
    /// For each coordinate, the nearest ancestor coordinate in the tree (Featherstone's λ),
    /// or `None` for a coordinate next to the ground. Always `λ(i) < i`.
    fn coordinate_parents(&self) -> &'static [Option<usize>];
    /// Body names, in model order.
    fn body_names(&self) -> &'static [&'static str];
    /// Named point names, in model order.
    fn point_names(&self) -> &'static [&'static str];
    /// Indices (into `point_names`) of the points that take applied forces, in the order of
    /// the `point_forces` argument of [`System::forcing`].
    fn force_points(&self) -> &'static [usize];
    /// Total mass (kg).
    fn total_mass(&self) -> f64;

    /// Generalised mass matrix, row-major `n_q × n_q`, symmetric.
    fn mass_matrix(&self, q: &[f64], m: &mut [f64]);
    /// Right-hand side `F` of `M u' = F`: gravity, velocity-product terms, the generalised
    /// forces `tau` (one per coordinate) and the forces `point_forces` (ground frame, one per
    /// force point).
    fn forcing(&self, q: &[f64], u: &[f64], tau: &[f64], point_forces: &[Vec3], f: &mut [f64]);
    /// Kinematic differential equations `q' = G(q, u)`.
    fn coordinate_rates(&self, q: &[f64], u: &[f64], qdot: &mut [f64]) {
        let _ = q;
        qdot.copy_from_slice(u);
    }
    /// Poses of every body frame in the ground frame.
    fn body_poses(&self, q: &[f64], poses: &mut [Pose]);
    /// Ground-frame positions of every named point.
    fn point_positions(&self, q: &[f64], positions: &mut [Vec3]);
    /// Ground-frame velocities of every named point.
    fn point_velocities(&self, q: &[f64], u: &[f64], velocities: &mut [Vec3]);
    /// Kinetic and potential energy.
    fn energy(&self, q: &[f64], u: &[f64]) -> Energy;
    /// Whole-body centre of mass in the ground frame.
    fn center_of_mass(&self, q: &[f64]) -> Vec3;

    // Force elements. Models without muscles, contacts or passive moments keep the defaults.

    /// Muscle names, in model order.
    fn muscle_names(&self) -> &'static [&'static str] {
        &[]
    }
    /// Muscle parameters, in model order.
    fn muscle_params(&self) -> &'static [MuscleParams] {
        &[]
    }
    /// Number of muscle path segments with a line of action: the length of the `lines`
    /// argument of [`System::muscle_paths`] and [`System::accelerations`]. Generated models
    /// count the segments that can join two different links (muscle by muscle, then by
    /// path point); a system whose `accelerations` does not read `lines` may keep 0.
    fn muscle_segments(&self) -> usize {
        0
    }
    /// Musculotendon length (m) and lengthening speed (m/s) of every muscle, and the line of
    /// action of every muscle path segment ([`Line`], [`System::muscle_segments`] of them),
    /// for [`System::accelerations`] at the same `q`.
    fn muscle_paths(
        &self,
        q: &[f64],
        u: &[f64],
        length: &mut [f64],
        speed: &mut [f64],
        lines: &mut [Line],
    ) {
        let _ = (q, u, length, speed, lines);
    }
    /// Moment arms `−∂L/∂q` (m, or dimensionless for prismatic coordinates), row-major
    /// `n_muscles × n_q`: the generalised force of a unit tension along each path, through the
    /// path points' partial velocities. Computed from [`System::forcing_with_tensions`] with one
    /// unit tension at a time (the forcing is linear in the tensions), so it allocates and is
    /// meant for analysis, not the integration loop.
    fn moment_arms(&self, q: &[f64], arms: &mut [f64]) {
        let (n, n_m) = (self.n_q(), self.muscle_names().len());
        let zeros = vec![0.0; n];
        let forces = vec![[0.0; 3]; self.force_points().len()];
        let mut tensions = vec![0.0; n_m];
        let mut base = vec![0.0; n];
        let mut f = vec![0.0; n];
        self.forcing_with_tensions(q, &zeros, &zeros, &forces, &tensions, &mut base);
        for m in 0..n_m {
            tensions[m] = 1.0;
            self.forcing_with_tensions(q, &zeros, &zeros, &forces, &tensions, &mut f);
            tensions[m] = 0.0;
            for k in 0..n {
                arms[m * n + k] = f[k] - base[k];
            }
        }
    }
    /// [`System::forcing`] plus the generalised forces of the muscle tensions (N, one per
    /// muscle) along their paths.
    fn forcing_with_tensions(
        &self,
        q: &[f64],
        u: &[f64],
        tau: &[f64],
        point_forces: &[Vec3],
        tensions: &[f64],
        f: &mut [f64],
    ) {
        let _ = tensions;
        self.forcing(q, u, tau, point_forces, f);
    }
    /// Accelerations `u' = M⁻¹ F` for the given inputs and muscle tensions, without keeping
    /// `M` or `F`: the same as [`System::forcing_with_tensions`] solved with
    /// [`System::mass_matrix`].
    ///
    /// `lines` (length [`System::muscle_segments`]) must be what [`System::muscle_paths`]
    /// wrote at the same `q`: generated models apply the tensions along them instead of
    /// recomputing the path geometry, so stale lines give wrong accelerations. Generated models
    /// do it all in one unrolled pass; this default (for hand-written systems) ignores `lines`,
    /// uses [`System::forcing_with_tensions`] and [`crate::solve`] with a stack buffer for up to
    /// 48 coordinates (and allocates beyond). A mass matrix that is not positive definite gives
    /// non-finite accelerations.
    #[allow(clippy::too_many_arguments)]
    fn accelerations(
        &self,
        q: &[f64],
        u: &[f64],
        tau: &[f64],
        point_forces: &[Vec3],
        tensions: &[f64],
        lines: &[Line],
        udot: &mut [f64],
    ) {
        let _ = lines;
        const STACK: usize = 48;
        let n = self.n_q();
        let mut stack = [0.0; STACK * STACK];
        let mut heap = Vec::new();
        let m: &mut [f64] = if n <= STACK {
            &mut stack[..n * n]
        } else {
            heap.resize(n * n, 0.0);
            &mut heap
        };
        self.mass_matrix(q, m);
        self.forcing_with_tensions(q, u, tau, point_forces, tensions, udot);
        let parents = self.coordinate_parents();
        if crate::solve::ltdl_factor(m, n, parents).is_ok() {
            crate::solve::ltdl_solve(m, n, parents, udot);
        } else {
            udot.fill(f64::NAN);
        }
    }
    /// Length of the `shared` buffer of the staged derivative ([`System::kinematics`] then
    /// [`System::accelerations_from_kinematics`]); 0 for systems that do not stage.
    fn n_shared(&self) -> usize {
        0
    }
    /// The first stage of a state derivative: [`System::muscle_paths`] and
    /// [`System::contact_kinematics`] in one pass, storing in `shared` (length
    /// [`System::n_shared`]) what [`System::accelerations_from_kinematics`] at the same
    /// `(q, u)` needs of the work they have in common (generated models: sin/cos of the joint
    /// angles, rotation chains, twists), so that work is done once per derivative.
    #[allow(clippy::too_many_arguments)]
    fn kinematics(
        &self,
        q: &[f64],
        u: &[f64],
        length: &mut [f64],
        speed: &mut [f64],
        lines: &mut [Line],
        contact_positions: &mut [Vec3],
        contact_velocities: &mut [Vec3],
        shared: &mut [f64],
    ) {
        let _ = shared;
        self.muscle_paths(q, u, length, speed, lines);
        self.contact_kinematics(q, u, contact_positions, contact_velocities);
    }
    /// [`System::accelerations`] after [`System::kinematics`] at the same `(q, u)`, reading
    /// the values it left in `shared` (stale values give wrong accelerations).
    #[allow(clippy::too_many_arguments)]
    fn accelerations_from_kinematics(
        &self,
        shared: &[f64],
        q: &[f64],
        u: &[f64],
        tau: &[f64],
        point_forces: &[Vec3],
        tensions: &[f64],
        lines: &[Line],
        udot: &mut [f64],
    ) {
        let _ = shared;
        self.accelerations(q, u, tau, point_forces, tensions, lines, udot);
    }
    /// Ground-contact points: indices into [`System::force_points`] (so into the
    /// `point_forces` argument), in model order.
    fn contact_points(&self) -> &'static [usize] {
        &[]
    }
    /// Ground-frame position and velocity of every contact point.
    fn contact_kinematics(
        &self,
        q: &[f64],
        u: &[f64],
        positions: &mut [Vec3],
        velocities: &mut [Vec3],
    ) {
        let _ = (q, u, positions, velocities);
    }
    /// Length of the `basis` of [`System::velocity_basis`] when the model computes its
    /// velocities from one natively (generated models); `None` (the default) when it does not,
    /// and the Jacobian's probes call [`System::muscle_paths`] and
    /// [`System::contact_kinematics`] instead.
    fn n_velocity_basis(&self) -> Option<usize> {
        None
    }
    /// What the muscle speeds and the contact velocities need of `q` alone, for
    /// [`System::muscle_speeds_from_basis`] and [`System::contact_velocities_from_basis`] at
    /// the same `q` and several `u` (the Jacobian's
    /// probes). Generated models store the `q`-only part of their velocity expressions; this
    /// default stores `q` (`basis` of length `n_q`).
    fn velocity_basis(&self, q: &[f64], basis: &mut [f64]) {
        basis.copy_from_slice(q);
    }
    /// The muscles' lengthening speeds at speeds `u`, from [`System::velocity_basis`] at `q`:
    /// the values [`System::kinematics`] gives at `(q, u)`, bit for bit (generated models run
    /// the same arithmetic with its `q`-only part read from `basis`). This default calls
    /// [`System::muscle_paths`] with the stored `q`, and allocates.
    fn muscle_speeds_from_basis(&self, basis: &[f64], u: &[f64], speed: &mut [f64]) {
        let mut length = vec![0.0; speed.len()];
        let mut lines = vec![[0.0; 6]; self.muscle_segments()];
        self.muscle_paths(basis, u, &mut length, speed, &mut lines);
    }
    /// The contact points' velocities at speeds `u`, from [`System::velocity_basis`] at `q`,
    /// as [`System::muscle_speeds_from_basis`] the speeds. This default calls
    /// [`System::contact_kinematics`] with the stored `q`, and allocates.
    fn contact_velocities_from_basis(&self, basis: &[f64], u: &[f64], velocities: &mut [[f64; 3]]) {
        let mut positions = vec![[0.0; 3]; velocities.len()];
        self.contact_kinematics(basis, u, &mut positions, velocities);
    }
    /// Passive joint moments: (coordinate index, moment law).
    fn passive_moments(&self) -> &'static [(usize, PassiveMoment)] {
        &[]
    }
}

/// Reinterpret a slice as a fixed-size array reference, checking the length once.
///
/// # Panics
/// If `s.len() != N`: a broken caller contract, never user input.
#[inline(always)]
pub fn fixed<T, const N: usize>(s: &[T]) -> &[T; N] {
    match s.try_into() {
        Ok(a) => a,
        Err(_) => length_mismatch(s.len(), N),
    }
}

/// Mutable version of [`fixed`].
#[inline(always)]
pub fn fixed_mut<T, const N: usize>(s: &mut [T]) -> &mut [T; N] {
    let len = s.len();
    match s.try_into() {
        Ok(a) => a,
        Err(_) => length_mismatch(len, N),
    }
}

#[cold]
#[inline(never)]
fn length_mismatch(got: usize, expected: usize) -> ! {
    panic!("slice of length {got} passed where the model needs {expected}")
}

/// Implements [`System`] for a generated model's unit struct `$ty` from the items of its
/// module: the constants (`COORDINATES`, `COORDINATE_PARENTS`, `BODIES`, `POINTS`,
/// `FORCE_POINTS`, `TOTAL_MASS`, `N_MUSCLES`, `MUSCLES`, `MUSCLE_PARAMS`,
/// `N_MUSCLE_SEGMENTS`, `N_SHARED`, `CONTACT_POINTS`, `PASSIVE_MOMENTS`) and the fixed-array functions (`mass_matrix`, `forcing`,
/// `accelerations`, `kinematics`, `accelerations_from_kinematics`, `muscle_paths`, `contact_kinematics`, `body_poses`, `point_positions`,
/// `point_velocities`, `energy`, `center_of_mass`), which the macro names at the call site.
/// Each method checks the slice lengths once ([`fixed`]) and calls the fixed-array function.
#[macro_export]
macro_rules! impl_generated_system {
    ($ty:ident, $name:literal, $source:literal) => {
        impl $crate::system::System for $ty {
            fn name(&self) -> &'static str {
                $name
            }
            fn source_file(&self) -> &'static str {
                $source
            }
            fn coordinate_names(&self) -> &'static [&'static str] {
                &COORDINATES
            }
            fn coordinate_parents(&self) -> &'static [Option<usize>] {
                &COORDINATE_PARENTS
            }
            fn body_names(&self) -> &'static [&'static str] {
                &BODIES
            }
            fn point_names(&self) -> &'static [&'static str] {
                &POINTS
            }
            fn force_points(&self) -> &'static [usize] {
                &FORCE_POINTS
            }
            fn total_mass(&self) -> f64 {
                TOTAL_MASS
            }
            fn mass_matrix(&self, q: &[f64], m: &mut [f64]) {
                mass_matrix($crate::system::fixed(q), $crate::system::fixed_mut(m))
            }
            fn forcing(
                &self,
                q: &[f64],
                u: &[f64],
                tau: &[f64],
                point_forces: &[[f64; 3]],
                f: &mut [f64],
            ) {
                use $crate::system::{fixed, fixed_mut};
                forcing(
                    fixed(q),
                    fixed(u),
                    fixed(tau),
                    fixed(point_forces),
                    &[0.0; N_MUSCLES],
                    fixed_mut(f),
                )
            }
            fn forcing_with_tensions(
                &self,
                q: &[f64],
                u: &[f64],
                tau: &[f64],
                point_forces: &[[f64; 3]],
                tensions: &[f64],
                f: &mut [f64],
            ) {
                use $crate::system::{fixed, fixed_mut};
                forcing(
                    fixed(q),
                    fixed(u),
                    fixed(tau),
                    fixed(point_forces),
                    fixed(tensions),
                    fixed_mut(f),
                )
            }
            fn accelerations(
                &self,
                q: &[f64],
                u: &[f64],
                tau: &[f64],
                point_forces: &[[f64; 3]],
                tensions: &[f64],
                lines: &[$crate::system::Line],
                udot: &mut [f64],
            ) {
                use $crate::system::{fixed, fixed_mut};
                accelerations(
                    fixed(q),
                    fixed(u),
                    fixed(tau),
                    fixed(point_forces),
                    fixed(tensions),
                    fixed(lines),
                    fixed_mut(udot),
                )
            }
            fn muscle_names(&self) -> &'static [&'static str] {
                &MUSCLES
            }
            fn muscle_params(&self) -> &'static [$crate::muscle::MuscleParams] {
                &MUSCLE_PARAMS
            }
            fn muscle_segments(&self) -> usize {
                N_MUSCLE_SEGMENTS
            }
            fn muscle_paths(
                &self,
                q: &[f64],
                u: &[f64],
                length: &mut [f64],
                speed: &mut [f64],
                lines: &mut [$crate::system::Line],
            ) {
                use $crate::system::{fixed, fixed_mut};
                muscle_paths(
                    fixed(q),
                    fixed(u),
                    fixed_mut(length),
                    fixed_mut(speed),
                    fixed_mut(lines),
                )
            }
            fn n_shared(&self) -> usize {
                N_SHARED
            }
            fn kinematics(
                &self,
                q: &[f64],
                u: &[f64],
                length: &mut [f64],
                speed: &mut [f64],
                lines: &mut [$crate::system::Line],
                contact_positions: &mut [[f64; 3]],
                contact_velocities: &mut [[f64; 3]],
                shared: &mut [f64],
            ) {
                use $crate::system::{fixed, fixed_mut};
                kinematics(
                    fixed(q),
                    fixed(u),
                    fixed_mut(length),
                    fixed_mut(speed),
                    fixed_mut(lines),
                    fixed_mut(contact_positions),
                    fixed_mut(contact_velocities),
                    fixed_mut(shared),
                )
            }
            fn accelerations_from_kinematics(
                &self,
                shared: &[f64],
                q: &[f64],
                u: &[f64],
                tau: &[f64],
                point_forces: &[[f64; 3]],
                tensions: &[f64],
                lines: &[$crate::system::Line],
                udot: &mut [f64],
            ) {
                use $crate::system::{fixed, fixed_mut};
                accelerations_from_kinematics(
                    fixed(shared),
                    fixed(q),
                    fixed(u),
                    fixed(tau),
                    fixed(point_forces),
                    fixed(tensions),
                    fixed(lines),
                    fixed_mut(udot),
                )
            }
            fn contact_points(&self) -> &'static [usize] {
                &CONTACT_POINTS
            }
            fn n_velocity_basis(&self) -> Option<usize> {
                Some(N_VELOCITY_BASIS)
            }
            fn velocity_basis(&self, q: &[f64], basis: &mut [f64]) {
                use $crate::system::{fixed, fixed_mut};
                velocity_basis(fixed(q), fixed_mut(basis))
            }
            fn muscle_speeds_from_basis(&self, basis: &[f64], u: &[f64], speed: &mut [f64]) {
                use $crate::system::{fixed, fixed_mut};
                muscle_speeds_from_basis(fixed(basis), fixed(u), fixed_mut(speed))
            }
            fn contact_velocities_from_basis(
                &self,
                basis: &[f64],
                u: &[f64],
                velocities: &mut [[f64; 3]],
            ) {
                use $crate::system::{fixed, fixed_mut};
                contact_velocities_from_basis(fixed(basis), fixed(u), fixed_mut(velocities))
            }
            fn contact_kinematics(
                &self,
                q: &[f64],
                u: &[f64],
                positions: &mut [[f64; 3]],
                velocities: &mut [[f64; 3]],
            ) {
                use $crate::system::{fixed, fixed_mut};
                contact_kinematics(
                    fixed(q),
                    fixed(u),
                    fixed_mut(positions),
                    fixed_mut(velocities),
                )
            }
            fn passive_moments(&self) -> &'static [(usize, $crate::passive::PassiveMoment)] {
                &PASSIVE_MOMENTS
            }
            fn body_poses(&self, q: &[f64], poses: &mut [$crate::system::Pose]) {
                body_poses($crate::system::fixed(q), $crate::system::fixed_mut(poses))
            }
            fn point_positions(&self, q: &[f64], positions: &mut [[f64; 3]]) {
                point_positions(
                    $crate::system::fixed(q),
                    $crate::system::fixed_mut(positions),
                )
            }
            fn point_velocities(&self, q: &[f64], u: &[f64], velocities: &mut [[f64; 3]]) {
                use $crate::system::{fixed, fixed_mut};
                point_velocities(fixed(q), fixed(u), fixed_mut(velocities))
            }
            fn energy(&self, q: &[f64], u: &[f64]) -> $crate::system::Energy {
                energy($crate::system::fixed(q), $crate::system::fixed(u))
            }
            fn center_of_mass(&self, q: &[f64]) -> [f64; 3] {
                center_of_mass($crate::system::fixed(q))
            }
        }
    };
}
