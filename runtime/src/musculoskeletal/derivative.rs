//! The full state derivative of a musculoskeletal model: skeleton, muscles, ground contact,
//! passive joint moments, and optional supports and external generalised forces.

use crate::contact::{anderson, ContactParams};
use crate::exp::exp_in_place;
use crate::integrate::{Ode, OdeError};
use crate::muscle::{MuscleBatch, MuscleOutput};
use crate::system::{Line, System};
use model_ir::tree::Vec3;

use super::jacobian::StiffJacobian;
use super::state::StateLayout;
use super::stimulation::Stimulation;
use super::support::Support;

/// Everything the last derivative evaluation computed besides the rates, for recording
/// (MuJoCo's stage outputs). All vectors are allocated once, with the lengths given.
#[derive(Clone, Debug, PartialEq)]
pub struct Outputs {
    /// Time of the evaluation (s).
    pub t: f64,
    /// Stimulation `STIM` as given by the source (before clamping), `n_m`.
    pub stim: Vec<f64>,
    /// Musculotendon length (m), `n_m`.
    pub mtu_length: Vec<f64>,
    /// Musculotendon lengthening speed (m/s), `n_m`.
    pub mtu_speed: Vec<f64>,
    /// Per muscle: activation rate, `dL_CE/dt`, tendon, CE and PEE force, `F_isom`; `n_m`.
    pub muscles: Vec<MuscleOutput>,
    /// Tendon force along each path (N), `n_m` (= `muscles[i].tendon_force()`).
    pub tensions: Vec<f64>,
    /// Ground-frame position of each contact point (m), `n_contact`.
    pub contact_positions: Vec<Vec3>,
    /// Ground-frame velocity of each contact point (m/s), `n_contact`.
    pub contact_velocities: Vec<Vec3>,
    /// Ground reaction force on each contact point (N, ground frame), `n_contact`.
    pub contact_forces: Vec<Vec3>,
    /// Moment of each passive element of [`System::passive_moments`] (N·m), in its order.
    pub passive_moments: Vec<f64>,
    /// Generalised force of the support, per coordinate (zero where there is none), `n_q`.
    pub support: Vec<f64>,
    /// Total generalised force passed to the forcing: passive + support + external, `n_q`.
    pub tau: Vec<f64>,
    /// Accelerations `u'`, `n_q`.
    pub udot: Vec<f64>,
}

impl Outputs {
    fn new(sys: &dyn System, layout: StateLayout) -> Self {
        let (n, m, c) = (layout.n_q, layout.n_muscle, sys.contact_points().len());
        Outputs {
            t: 0.0,
            stim: vec![0.0; m],
            mtu_length: vec![0.0; m],
            mtu_speed: vec![0.0; m],
            muscles: vec![MuscleOutput::default(); m],
            tensions: vec![0.0; m],
            contact_positions: vec![[0.0; 3]; c],
            contact_velocities: vec![[0.0; 3]; c],
            contact_forces: vec![[0.0; 3]; c],
            passive_moments: vec![0.0; sys.passive_moments().len()],
            support: vec![0.0; n],
            tau: vec![0.0; n],
            udot: vec![0.0; n],
        }
    }

    /// Sum of the ground reaction forces on all contact points (N).
    pub fn total_contact_force(&self) -> Vec3 {
        self.contact_forces.iter().fold([0.0; 3], |acc, f| {
            [acc[0] + f[0], acc[1] + f[1], acc[2] + f[2]]
        })
    }

    /// Sum of the vertical ground reaction forces on the contact points `points` (indices
    /// into the contact points), e.g. one foot's (N).
    pub fn vertical_contact_force(&self, points: &[usize]) -> f64 {
        points.iter().map(|&i| self.contact_forces[i][1]).sum()
    }
}

/// A musculoskeletal [`System`] as the ODE `x' = f(t, x)` of the state
/// `x = [q, u, activation, L_CE]` ([`StateLayout`]).
///
/// One evaluation:
/// 1. `STIM(t)` from the stimulation source;
/// 2. musculotendon lengths and speeds, the path segments' lines of action and the contact
///    points' positions and velocities, in one pass ([`System::kinematics`]);
/// 3. per muscle, [`crate::muscle::evaluate`] (all muscles at once, [`MuscleBatch`]): activation rate (5.5), `dL_CE/dt` and tendon force (5.6 to
///    5.11); the activation and `L_CE` are used as the integrator gives them (the muscle code
///    clamps the active state to `[ACTIVATION_MIN, 1]` where it divides by it);
/// 4. the Anderson ground reaction force of each contact point
///    into its slot of the point forces ([`System::contact_points`]); other force points get
///    no force (the muscles act through their path segments' lines of action, step 6);
/// 5. passive joint moments ([`System::passive_moments`]), the support and the external
///    generalised forces, summed into `tau`;
/// 6. `u' = M⁻¹ F` with the muscle tensions in `F` along the lines of step 2
///    ([`System::accelerations_from_kinematics`], the generated models' fused pass of mass
///    matrix, forcing and tree-sparse solve, reusing step 2's shared work), and `q' = G(q, u)`.
///
/// A state with a non-finite component gets an all-NaN derivative rather than an error, so
/// adaptive integrators see the blow-up as what it is (and retry with smaller steps before
/// naming the components). A mass matrix that is not positive definite also gives non-finite
/// accelerations (that is [`System::accelerations`]'s contract), reported the same way.
/// Nothing allocates after [`MusculoskeletalOde::new`] (given a model whose `accelerations`
/// does not).
pub struct MusculoskeletalOde<'a> {
    sys: &'a dyn System,
    layout: StateLayout,
    /// The muscles' parameters, laid out for evaluation in blocks ([`MuscleBatch`]).
    muscles: MuscleBatch,
    stimulation: Box<dyn Stimulation + Send + 'a>,
    /// Ground contact constants (default: the thesis's).
    pub contact: ContactParams,
    /// Optional supporting spring-dampers.
    pub support: Support,
    /// Constant external generalised forces, one per coordinate (zero by default).
    pub external_tau: Vec<f64>,
    outputs: Outputs,
    point_forces: Vec<Vec3>,
    /// The exponents of the contact laws (two per point) and of the passive moments (two
    /// each), and their exponentials.
    exponents: Vec<f64>,
    exponentials: Vec<f64>,
    /// The muscle path segments' lines of action, from `kinematics` to `accelerations`.
    lines: Vec<Line>,
    /// What [`System::kinematics`] shares with [`System::accelerations_from_kinematics`].
    shared: Vec<f64>,
    qdot: Vec<f64>,
    scratch: Vec<f64>,
    jacobian: StiffJacobian,
}

impl<'a> MusculoskeletalOde<'a> {
    /// The ODE of `sys` driven by `stimulation`, with the thesis's contact constants, no
    /// support and no external forces.
    pub fn new(sys: &'a dyn System, stimulation: Box<dyn Stimulation + Send + 'a>) -> Self {
        let layout = StateLayout::of(sys);
        let n = layout.n_q;
        assert_eq!(
            sys.muscle_params().len(),
            layout.n_muscle,
            "model `{}`: one parameter set per muscle",
            sys.name()
        );
        let n_exponents = 2 * (sys.contact_points().len() + sys.passive_moments().len());
        MusculoskeletalOde {
            sys,
            layout,
            muscles: MuscleBatch::new(sys.muscle_params()),
            stimulation,
            contact: ContactParams::default(),
            support: Support::default(),
            external_tau: vec![0.0; n],
            outputs: Outputs::new(sys, layout),
            point_forces: vec![[0.0; 3]; sys.force_points().len()],
            exponents: vec![0.0; n_exponents],
            exponentials: vec![0.0; n_exponents],
            lines: vec![[0.0; 6]; sys.muscle_segments()],
            shared: vec![0.0; sys.n_shared()],
            qdot: vec![0.0; n],
            scratch: vec![0.0; layout.dim()],
            jacobian: StiffJacobian::new(
                n,
                layout.n_muscle,
                sys.contact_points().len(),
                sys.n_velocity_basis(),
                sys.muscle_segments(),
            ),
        }
    }

    /// The model.
    pub fn system(&self) -> &'a dyn System {
        self.sys
    }

    /// The state layout.
    pub fn layout(&self) -> StateLayout {
        self.layout
    }

    /// The outputs of the last evaluation.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// The rate `x'` computed by the last [`MusculoskeletalOde::evaluate`].
    pub fn last_rate(&self) -> &[f64] {
        &self.scratch
    }

    /// For the Jacobian approximation ([`super::jacobian`]): the last evaluation's outputs,
    /// the Jacobian storage, the support and the muscles.
    pub(super) fn jacobian_parts(
        &mut self,
    ) -> (&Outputs, &mut StiffJacobian, &Support, &MuscleBatch) {
        (
            &self.outputs,
            &mut self.jacobian,
            &self.support,
            &self.muscles,
        )
    }

    /// Append the stimulation's jumps in `(t0, t1)` to `out` ([`Stimulation::breakpoints`]).
    pub fn stimulation_breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        self.stimulation.breakpoints(t0, t1, out);
    }

    /// Replace the stimulation source.
    pub fn set_stimulation(&mut self, stimulation: Box<dyn Stimulation + Send + 'a>) {
        self.stimulation = stimulation;
    }

    /// Evaluate at `(t, x)` for its outputs (the rate is discarded): after an integrator step
    /// the outputs hold the last stage evaluated, not the accepted state.
    pub fn evaluate(&mut self, t: f64, x: &[f64]) -> Result<&Outputs, OdeError> {
        let mut scratch = std::mem::take(&mut self.scratch);
        let result = self.derivative(t, x, &mut scratch);
        self.scratch = scratch;
        result.map(|()| &self.outputs)
    }

    fn eval(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        let layout = self.layout;
        let sys = self.sys;
        let n = layout.n_q;
        let state = layout.split(x);
        let out = &mut self.outputs;
        out.t = t;

        // 1-3: stimulation, paths (and the contact kinematics of step 4, in the same pass),
        // muscles.
        self.stimulation.fill(t, &mut out.stim);
        sys.kinematics(
            state.q,
            state.u,
            &mut out.mtu_length,
            &mut out.mtu_speed,
            &mut self.lines,
            &mut out.contact_positions,
            &mut out.contact_velocities,
            &mut self.shared,
        );
        let (dq_du, rest) = dxdt.split_at_mut(2 * n);
        let (d_activation, d_l_ce) = rest.split_at_mut(layout.n_muscle);
        self.muscles.evaluate(
            &out.stim,
            state.activation,
            state.l_ce,
            &out.mtu_length,
            &mut out.muscles,
        );
        for (i, o) in out.muscles.iter().enumerate() {
            out.tensions[i] = o.tendon_force();
            d_activation[i] = o.activation_rate;
            d_l_ce[i] = o.l_ce_rate();
        }

        // 4 and 5: the exponentials of the contact and passive-moment laws, all at once
        // (`exp_in_place`, the same bits as one by one).
        let contacts = sys.contact_points();
        let passive = sys.passive_moments();
        let n_c = contacts.len();
        for (i, x) in self.exponents[..2 * n_c].chunks_exact_mut(2).enumerate() {
            x.copy_from_slice(&anderson::exponents(
                &self.contact,
                out.contact_positions[i][1],
            ));
        }
        for (x, (k, law)) in self.exponents[2 * n_c..].chunks_exact_mut(2).zip(passive) {
            x.copy_from_slice(&law.exponents(state.q[*k]));
        }
        self.exponentials.copy_from_slice(&self.exponents);
        exp_in_place(&mut self.exponentials);
        let (contact_x, passive_x) = self.exponents.split_at(2 * n_c);
        let (contact_e, passive_e) = self.exponentials.split_at(2 * n_c);

        // 4: ground contact.
        self.point_forces.fill([0.0; 3]);
        for (i, &slot) in contacts.iter().enumerate() {
            let f = anderson::contact_force_from_exponentials(
                out.contact_velocities[i],
                &self.contact,
                [contact_x[2 * i], contact_x[2 * i + 1]],
                [contact_e[2 * i], contact_e[2 * i + 1]],
            );
            out.contact_forces[i] = f;
            self.point_forces[slot] = f;
        }

        // 5: generalised forces.
        out.tau.copy_from_slice(&self.external_tau);
        for (j, (k, law)) in passive.iter().enumerate() {
            let m = law.moment_from_exponentials(
                [passive_x[2 * j], passive_x[2 * j + 1]],
                [passive_e[2 * j], passive_e[2 * j + 1]],
                state.u[*k],
            );
            out.passive_moments[j] = m;
            out.tau[*k] += m;
        }
        out.support.fill(0.0);
        self.support.add_to(state.q, state.u, &mut out.support);
        for (t, s) in out.tau.iter_mut().zip(&out.support) {
            *t += s;
        }

        // 6: equations of motion, in the model's fused pass (mass matrix, forcing with the
        // tensions, tree-sparse solve) after the kinematics of step 2.
        sys.accelerations_from_kinematics(
            &self.shared,
            state.q,
            state.u,
            &out.tau,
            &self.point_forces,
            &out.tensions,
            &self.lines,
            &mut out.udot,
        );
        sys.coordinate_rates(state.q, state.u, &mut self.qdot);
        dq_du[..n].copy_from_slice(&self.qdot);
        dq_du[n..].copy_from_slice(&out.udot);
        Ok(())
    }
}

impl Ode for MusculoskeletalOde<'_> {
    fn dim(&self) -> usize {
        self.layout.dim()
    }

    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        if !crate::integrate::all_finite(x) {
            dxdt.fill(f64::NAN);
            return Ok(());
        }
        self.eval(t, x, dxdt)
    }
}
