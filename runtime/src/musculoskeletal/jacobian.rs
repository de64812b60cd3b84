//! The stiff part of the musculoskeletal Jacobian, for the Rosenbrock-W integrator
//! ([`crate::integrate::RosenbrockW`] through [`LinearlyImplicitOde`]).
//!
//! Where the stiffness is (finite-difference Jacobians of kudo2seg along a 1 s simulation at
//! constant stimulation 0.05, eigenvalues by LAPACK): the largest eigenvalues, −1.5·10⁴ to
//! −4.6·10⁴ s⁻¹, are real modes of the ankle and subtalar speeds: the contact model's vertical
//! damping (963 N·s/m per point) and its friction slope (3000 N·s/m) acting on the light foot.
//! Next come the CE lengths of muscles at low activation with stiff tendons (diagonal entries
//! down to −1.9·10⁴ s⁻¹). With both removed, what is left is oscillatory at about
//! 500–1200 rad/s (contact and tendon springs), which an explicit third-order step of 2 ms
//! still resolves. So the approximation `W` holds exactly these parts:
//!
//! * `∂u'/∂u ≈ M⁻¹ C` with `C = Σ_c J_cᵀ D_c J_c − diag(support damping)`: `J_c` is contact
//!   point `c`'s velocity Jacobian (the generated contact kinematics evaluated at unit speeds,
//!   since the velocities are linear in `u`), `D_c` the derivative of its ground force with
//!   respect to its own velocity (the vertical damping of 5.12 while in contact, the
//!   derivative of the smoothed friction 5.13–5.14, and the friction's dependence on the
//!   vertical speed through the friction limit μN: [`contact_derivatives`], exact, not
//!   symmetric). Likewise `∂u'/∂q ⊇ M⁻¹ K` with `K = Σ_c J_cᵀ (∂F_c/∂y) e_yᵀ J_c` (the contact
//!   spring, and the friction limit's dependence on the penetration), the passive moments'
//!   and the support's stiffness. The friction limit's terms matter: without them the
//!   explicitly integrated remainder `J − W` keeps real modes of up to ±1.5·10³ s⁻¹ in the
//!   subtalar speeds during stance (eigenvalues of finite-difference Jacobians along the
//!   1.68 s kudo2seg run), and the run took 2438 steps (656 rejected) instead of 2147 (639).
//! * The tendons: `∂u'/∂L_CE = M⁻¹ Rᵀ diag(∂F_SEE/∂L_CE)`, `∂u'/∂q ⊇ −M⁻¹ Rᵀ
//!   diag(∂F_SEE/∂L_MTU) R` and `∂L_CE'/∂q = −diag(∂V_CE/∂L_MTU) R` with the moment arms `R`.
//!   Treating only the CE diagonal implicitly is not enough: the stiff modes at low activation
//!   couple each CE length with the joints its tendon crosses (a finite-difference Jacobian
//!   with the full `J` took 76 steps for 0.1 s, the diagonal-only `W` 559).
//! * `∂activation'/∂activation` and `∂L_CE'/∂L_CE`: each muscle's own diagonal.
//!
//! The muscle derivatives are forward differences of each muscle's own activation and
//! contraction dynamics (two contraction evaluations per muscle per step); the moment arms
//! (minus the lengthening speeds at unit speeds) and the contact Jacobians (contact
//! velocities at unit speeds) are probed with column colouring (6 and 12 evaluations instead
//! of 24 for kudo2seg), each probe computing only the part of the velocities that depends on
//! the speeds from one [`crate::system::System::velocity_basis`] per refresh, and refreshed
//! every few steps or when a coordinate has moved. The
//! solve eliminates `q` and `L_CE` exactly, leaving one dense `n_q × n_q` LU per step. What
//! `W` leaves out (gravity, Coriolis terms) is integrated explicitly: a W-method keeps its
//! order for any `W`.

// Index loops mirror the block formulas.
#![allow(clippy::needless_range_loop)]

use crate::contact::anderson::{damping_coefficient, vertical_force, EXPONENT_CAP};
use crate::contact::ContactParams;
use crate::exp::exp;
use crate::integrate::{LinearlyImplicitOde, OdeError};
use crate::muscle::{activation_rate, MuscleParams};
use crate::solve::{lu_factor, lu_solve_by_columns, transpose};
use crate::system::Line;
use model_ir::tree::Vec3;

use super::derivative::MusculoskeletalOde;

/// Largest change of any coordinate (rad or m) before the moment arms are recomputed.
const ARM_REFRESH_DQ: f64 = 0.02;
/// Most Jacobian updates between two computations of the moment arms.
const ARM_REFRESH_AGE: usize = 4;
/// Moment arms below this (m) are left out of the coupling.
const ARM_NEGLIGIBLE: f64 = 1e-9;

/// Storage of `W` and of the factorisation of its speed block, allocated once.
#[derive(Clone, Debug)]
pub(super) struct StiffJacobian {
    mass: Vec<f64>,
    damping: Vec<f64>,
    /// `∂Q/∂q` of the contact springs and passive moments (`K`, row-major `n × n`).
    stiffness: Vec<f64>,
    /// `B = cK + Rᵀ diag(−c·F'_MTU − c²·F'_L·g·V'_MTU) R` at the factored shift: what the
    /// right-hand side of the speed block takes from `v_q` (see `solve_shifted`).
    from_q: Vec<f64>,
    /// `M` and `B` transposed (column-major), for the right-hand side's products
    /// ([`two_products`]).
    mass_t: Vec<f64>,
    from_q_t: Vec<f64>,
    /// Dense LU of the speed block of `I − cW` (see [`LinearlyImplicitOde::solve_shifted`]),
    /// row-major and by columns, and the solve's scratch.
    lu: Vec<f64>,
    lu_columns: Vec<f64>,
    sums: Vec<f64>,
    pivots: Vec<usize>,
    factored_shift: Option<f64>,
    d_activation: Vec<f64>,
    d_l_ce: Vec<f64>,
    /// `∂V_CE/∂L_MTU` per muscle (s⁻¹).
    d_rate_d_mtu: Vec<f64>,
    /// `∂F_SEE/∂L_CE` per muscle (N/m).
    d_force_d_l_ce: Vec<f64>,
    /// `∂F_SEE/∂L_MTU` per muscle (N/m): the tendon spring.
    d_force_d_mtu: Vec<f64>,
    /// The CE and MTU lengths moved by each muscle's forward-difference step.
    moved_l_ce: Vec<f64>,
    moved_l_mtu: Vec<f64>,
    /// Moment arms `R = −∂L_MTU/∂q`, row-major `n_muscle × n_q`, and per muscle the
    /// coordinates with a non-negligible arm.
    arms: Vec<f64>,
    crossed: Vec<Vec<usize>>,
    /// The same arms as `(coordinate, arm)` lists, muscle `i`'s at
    /// `arm_entries[arm_offsets[i]..arm_offsets[i + 1]]`.
    arm_entries: Vec<(usize, f64)>,
    arm_offsets: Vec<usize>,
    /// The same arms by coordinate, as `(muscle, arm)` lists in muscle order, coordinate
    /// `k`'s at `crossing[crossing_offsets[k]..crossing_offsets[k + 1]]`; and per muscle the
    /// factor the solve's right-hand side takes its arms with.
    crossing: Vec<(usize, f64)>,
    crossing_offsets: Vec<usize>,
    crossing_next: Vec<usize>,
    tendon_terms: Vec<f64>,
    /// `1 / (1 − c·∂x'/∂x)` of the muscle states at the factored shift.
    g_l_ce: Vec<f64>,
    g_activation: Vec<f64>,
    /// Per muscle at the factored shift `c`: `[−c·F'_MTU, c·F'_L·g, c·V'_MTU]`, the factors
    /// of the tendon coupling in the right-hand side and in `z_L`.
    coupling: Vec<[f64; 3]>,
    /// Where and how many updates ago the moment arms were computed.
    arms_q: Vec<f64>,
    arms_age: Option<usize>,
    /// Which unit-speed probes give the moment arms and the contact Jacobians.
    arm_probes: ColumnProbes,
    contact_probes: ColumnProbes,
    /// Contact velocity Jacobians, `columns[c * n + k] = ∂v_c/∂u_k`.
    columns: Vec<Vec3>,
    /// Per contact point, the coordinates its velocity depends on.
    support_of: Vec<Vec<usize>>,
    unit: Vec<f64>,
    /// [`crate::system::System::velocity_basis`] at the probes' `q` when the model has one
    /// (else the probes call `muscle_paths` and `contact_kinematics`, with the buffers below),
    /// and a probe's outputs.
    basis: Option<Vec<f64>>,
    velocities: Vec<Vec3>,
    speeds: Vec<f64>,
    positions: Vec<Vec3>,
    lengths: Vec<f64>,
    lines: Vec<Line>,
    rhs: Vec<f64>,
}

impl StiffJacobian {
    pub(super) fn new(
        n: usize,
        n_muscle: usize,
        n_contact: usize,
        n_basis: Option<usize>,
        n_segments: usize,
    ) -> Self {
        // The path buffers only where the probes need them (no velocity basis).
        let without_basis = |k: usize| if n_basis.is_some() { 0 } else { k };
        StiffJacobian {
            mass: vec![0.0; n * n],
            damping: vec![0.0; n * n],
            stiffness: vec![0.0; n * n],
            from_q: vec![0.0; n * n],
            mass_t: vec![0.0; n * n],
            from_q_t: vec![0.0; n * n],
            lu: vec![0.0; n * n],
            lu_columns: vec![0.0; n * n],
            sums: vec![0.0; n],
            pivots: vec![0; n],
            factored_shift: None,
            d_activation: vec![0.0; n_muscle],
            d_l_ce: vec![0.0; n_muscle],
            d_rate_d_mtu: vec![0.0; n_muscle],
            d_force_d_l_ce: vec![0.0; n_muscle],
            d_force_d_mtu: vec![0.0; n_muscle],
            moved_l_ce: vec![0.0; n_muscle],
            moved_l_mtu: vec![0.0; n_muscle],
            arms: vec![0.0; n_muscle * n],
            crossed: vec![Vec::with_capacity(n); n_muscle],
            arm_entries: Vec::with_capacity(n_muscle * n),
            arm_offsets: vec![0; n_muscle + 1],
            crossing: Vec::with_capacity(n_muscle * n),
            crossing_offsets: vec![0; n + 1],
            crossing_next: vec![0; n],
            tendon_terms: vec![0.0; n_muscle],
            g_l_ce: vec![0.0; n_muscle],
            g_activation: vec![0.0; n_muscle],
            coupling: vec![[0.0; 3]; n_muscle],
            arms_q: vec![0.0; n],
            arms_age: None,
            arm_probes: ColumnProbes::default(),
            contact_probes: ColumnProbes::default(),
            columns: vec![[0.0; 3]; n_contact * n],
            support_of: vec![Vec::with_capacity(n); n_contact],
            unit: vec![0.0; n],
            basis: n_basis.map(|k| vec![0.0; k]),
            velocities: vec![[0.0; 3]; n_contact],
            speeds: vec![0.0; n_muscle],
            positions: vec![[0.0; 3]; without_basis(n_contact)],
            lengths: vec![0.0; without_basis(n_muscle)],
            lines: vec![[0.0; 6]; without_basis(n_segments)],
            rhs: vec![0.0; n],
        }
    }
}

/// Full passes (one probe per coordinate, to find the sparsity pattern) come every this many
/// probe runs; the runs between probe several coordinates at once.
const FULL_PASS_EVERY: usize = 64;

/// Columns of a linear map `u ↦ y(u)` with a known sparsity pattern, from few evaluations
/// (Curtis, Powell and Reid 1974): coordinates that no output row shares are probed together,
/// `u = Σ_{k ∈ group} e_k`, and each row's value goes to the one coordinate of the group it
/// depends on. The pattern comes from a full pass (one coordinate per probe), repeated every
/// [`FULL_PASS_EVERY`] runs.
#[derive(Clone, Debug, Default)]
struct ColumnProbes {
    /// Coordinates probed together.
    groups: Vec<Vec<usize>>,
    /// `owner[g * rows + r]`: the coordinate of group `g` row `r` depends on.
    owner: Vec<Option<usize>>,
    rows: usize,
    runs: usize,
    /// Scratch of [`ColumnProbes::colour`].
    rows_of: Vec<Vec<usize>>,
    used: Vec<Vec<bool>>,
}

impl ColumnProbes {
    fn due_for_full_pass(&self) -> bool {
        self.groups.is_empty() || self.runs.is_multiple_of(FULL_PASS_EVERY)
    }

    /// The coordinate row `row`'s output belongs to in a probe of `columns` with `owners`
    /// (see [`ColumnProbes::run`]).
    fn owner(columns: &[usize], owners: Option<&[Option<usize>]>, row: usize) -> Option<usize> {
        match owners {
            None => Some(columns[0]),
            Some(o) => o[row],
        }
    }

    /// Evaluate every probe: `probe(columns, owners, u)` with unit speeds on `columns` in
    /// `u` (zero elsewhere) evaluates the map and stores row `r`'s output under coordinate
    /// `owners[r]` (skipping `None`); in a full pass `columns` is one coordinate and `owners`
    /// is `None`: every row's output belongs to it.
    fn run(
        &mut self,
        n: usize,
        unit: &mut [f64],
        mut probe: impl FnMut(&[usize], Option<&[Option<usize>]>, &[f64]),
    ) {
        if self.due_for_full_pass() {
            for k in 0..n {
                unit.fill(0.0);
                unit[k] = 1.0;
                probe(std::slice::from_ref(&k), None, unit);
            }
        } else {
            let rows = self.rows;
            for (g, group) in self.groups.iter().enumerate() {
                unit.fill(0.0);
                for &k in group {
                    unit[k] = 1.0;
                }
                probe(group, Some(&self.owner[g * rows..(g + 1) * rows]), unit);
            }
        }
        unit.fill(0.0);
        self.runs += 1;
    }

    /// Greedy colouring of the coordinates from `pattern[row]` = the coordinates row `row`
    /// depends on. Coordinates no row depends on are not probed at all. Reuses its buffers,
    /// so only the first call allocates.
    fn colour(&mut self, n: usize, pattern: &[Vec<usize>]) {
        let rows = pattern.len();
        self.rows_of.resize_with(n, Vec::new);
        for r in &mut self.rows_of {
            r.clear();
        }
        for (r, cols) in pattern.iter().enumerate() {
            for &k in cols {
                self.rows_of[k].push(r);
            }
        }
        let mut n_groups = 0;
        for k in 0..n {
            let rs = &self.rows_of[k];
            if rs.is_empty() {
                continue;
            }
            let g = match (0..n_groups).find(|&g| rs.iter().all(|&r| !self.used[g][r])) {
                Some(g) => g,
                None => {
                    if self.groups.len() == n_groups {
                        self.groups.push(Vec::with_capacity(n));
                        self.used.push(Vec::with_capacity(rows));
                    }
                    self.groups[n_groups].clear();
                    self.used[n_groups].clear();
                    self.used[n_groups].resize(rows, false);
                    n_groups += 1;
                    n_groups - 1
                }
            };
            self.groups[g].push(k);
            for &r in rs {
                self.used[g][r] = true;
            }
        }
        self.groups.truncate(n_groups);
        self.owner.clear();
        self.owner.resize(n_groups * rows, None);
        for (g, group) in self.groups.iter().enumerate() {
            for &k in group {
                for &r in &self.rows_of[k] {
                    self.owner[g * rows + r] = Some(k);
                }
            }
        }
        self.rows = rows;
    }

    /// Number of probes a run takes (after the first, full pass).
    #[cfg(test)]
    fn probes(&self) -> usize {
        self.groups.len()
    }
}

/// The derivatives of one contact point's ground force (5.12–5.14) with respect to the
/// point's own velocity and height, in ground axes `[x, y, z]`: `velocity[r][k] = ∂F_r/∂v_k`
/// (the friction's dependence on the vertical speed through the friction limit included, so
/// not symmetric) and `height[r] = ∂F_r/∂y`. Zero off the floor (no normal force).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactDerivatives {
    pub velocity: [[f64; 3]; 3],
    pub height: [f64; 3],
}

/// [`ContactDerivatives`] of [`crate::contact::contact_force`] at `(position, velocity)`.
pub fn contact_derivatives(
    params: &ContactParams,
    position: Vec3,
    velocity: Vec3,
) -> ContactDerivatives {
    let mut d = ContactDerivatives::default();
    let (y, vy) = (position[1], velocity[1]);
    let normal = vertical_force(params, y, vy);
    if normal <= 0.0 {
        return d;
    }
    // N = α1·e(x) − c(y)·v_y with x = −α2 (y − β1) (e the capped exponential) and
    // c(y) = α3 / (1 + α4 exp(z)), z = α5 (y − β2).
    let x = -params.alpha2 * (y - params.beta1);
    let d_elastic = -params.alpha2 * params.alpha1 * exp(x.min(EXPONENT_CAP));
    let ez = exp(params.alpha5 * (y - params.beta2));
    let denominator = 1.0 + params.alpha4 * ez;
    let d_damping =
        -params.alpha3 * params.alpha4 * params.alpha5 * ez / (denominator * denominator);
    let dn_dy = d_elastic - d_damping * vy;
    let dn_dvy = -damping_coefficient(params, y);
    d.velocity[1][1] = dn_dvy;
    d.height[1] = dn_dy;
    // Friction F_h = −k·g(s)·v_h, g = tanh(s)/s, s = k|v_h| / L, L = μN:
    // ∂F_h/∂v_h = −k·[g·(I − v̂v̂ᵀ) + sech²(s)·v̂v̂ᵀ] and ∂F_h/∂L = k·(sech²(s) − g)·v_h / L.
    let limit = params.friction_coefficient * normal;
    let k = params.friction_slope;
    let (vx, vz) = (velocity[0], velocity[2]);
    let speed = (vx * vx + vz * vz).sqrt();
    let s = k * speed / limit;
    if s < 1e-6 {
        // Sticking: g = 1 − s²/3, and ∂F_h/∂L is of order s³.
        d.velocity[0][0] = -k;
        d.velocity[2][2] = -k;
        return d;
    }
    let th = s.tanh();
    let g = th / s;
    let sech2 = 1.0 - th * th;
    let (ex, ez) = (vx / speed, vz / speed);
    let along = sech2 - g;
    d.velocity[0][0] = -k * (g + along * ex * ex);
    d.velocity[2][2] = -k * (g + along * ez * ez);
    d.velocity[0][2] = -k * along * ex * ez;
    d.velocity[2][0] = d.velocity[0][2];
    let d_limit = params.friction_coefficient / limit;
    for (r, v) in [(0, vx), (2, vz)] {
        let df_dlimit = k * along * v * d_limit;
        d.velocity[r][1] = df_dlimit * dn_dvy;
        d.height[r] = df_dlimit * dn_dy;
    }
    d
}

impl LinearlyImplicitOde for MusculoskeletalOde<'_> {
    fn update_jacobian(&mut self, _t: f64, x: &[f64], _fx: &[f64]) -> Result<(), OdeError> {
        let layout = self.layout();
        let sys = self.system();
        let (n, n_m) = (layout.n_q, layout.n_muscle);
        let state = layout.split(x);
        let params: &[MuscleParams] = sys.muscle_params();
        let contact = self.contact;
        let (outputs, jac, support, muscles) = self.jacobian_parts();
        let jac = &mut *jac;

        // Muscle derivatives, by forward differences around the last evaluation (at x): the
        // contraction dynamics with each CE length and each MTU length moved, all muscles at
        // once ([`crate::muscle::MuscleBatch`]).
        let finite = |d: f64| if d.is_finite() { d } else { 0.0 };
        for i in 0..n_m {
            let (a, l_ce, l_mtu) = (state.activation[i], state.l_ce[i], outputs.mtu_length[i]);
            let base = &outputs.muscles[i];
            let da = 1e-7 * a.abs().max(1e-3);
            let rate = activation_rate(outputs.stim[i], a + da);
            jac.d_activation[i] = finite((rate - base.activation_rate) / da).min(0.0);
            let dl = muscle_probe_step(&params[i]);
            jac.moved_l_ce[i] = l_ce + dl;
            jac.moved_l_mtu[i] = l_mtu + dl;
        }
        muscles.contraction(
            state.activation,
            &jac.moved_l_ce,
            &outputs.mtu_length,
            |i, c| {
                let (base, dl) = (&outputs.muscles[i], muscle_probe_step(&params[i]));
                jac.d_l_ce[i] = finite((c.v_ce - base.l_ce_rate()) / dl).min(0.0);
                jac.d_force_d_l_ce[i] =
                    finite((c.tendon_force - base.contraction.tendon_force) / dl);
            },
        );
        muscles.contraction(state.activation, state.l_ce, &jac.moved_l_mtu, |i, c| {
            let (base, dl) = (&outputs.muscles[i], muscle_probe_step(&params[i]));
            jac.d_rate_d_mtu[i] = finite((c.v_ce - base.l_ce_rate()) / dl);
            jac.d_force_d_mtu[i] = finite((c.tendon_force - base.contraction.tendon_force) / dl);
        });

        // Geometry, when stale: moment arms R = −∂L/∂q (minus the lengthening speeds at unit
        // speeds) and the contact points' velocity Jacobians.
        let moved = jac
            .arms_q
            .iter()
            .zip(state.q)
            .any(|(a, b)| (a - b).abs() > ARM_REFRESH_DQ);
        let stale = match jac.arms_age {
            None => true,
            Some(age) => moved || age >= ARM_REFRESH_AGE,
        };
        let n_contact = jac.velocities.len();
        if let (true, Some(basis)) = (stale && (n_m > 0 || n_contact > 0), &mut jac.basis) {
            sys.velocity_basis(state.q, basis);
        }
        if stale && n_m > 0 {
            let mut probes = std::mem::take(&mut jac.arm_probes);
            let full = probes.due_for_full_pass();
            probes.run(n, &mut jac.unit, |columns, owners, u| {
                match &jac.basis {
                    Some(basis) => sys.muscle_speeds_from_basis(basis, u, &mut jac.speeds),
                    None => sys.muscle_paths(
                        state.q,
                        u,
                        &mut jac.lengths,
                        &mut jac.speeds,
                        &mut jac.lines,
                    ),
                }
                for i in 0..n_m {
                    if let Some(k) = ColumnProbes::owner(columns, owners, i) {
                        jac.arms[i * n + k] = -jac.speeds[i];
                    }
                }
            });
            if full {
                for i in 0..n_m {
                    jac.crossed[i].clear();
                    for k in 0..n {
                        if jac.arms[i * n + k].abs() > ARM_NEGLIGIBLE {
                            jac.crossed[i].push(k);
                        } else {
                            jac.arms[i * n + k] = 0.0;
                        }
                    }
                }
                probes.colour(n, &jac.crossed);
            }
            jac.arm_probes = probes;
            jac.arm_entries.clear();
            for i in 0..n_m {
                jac.arm_offsets[i] = jac.arm_entries.len();
                let row = &jac.arms[i * n..(i + 1) * n];
                jac.arm_entries
                    .extend(jac.crossed[i].iter().map(|&k| (k, row[k])));
            }
            jac.arm_offsets[n_m] = jac.arm_entries.len();
            // By coordinate: a counting sort of the entries, muscle order kept.
            jac.crossing_offsets.fill(0);
            for &(k, _) in &jac.arm_entries {
                jac.crossing_offsets[k + 1] += 1;
            }
            for k in 0..n {
                jac.crossing_offsets[k + 1] += jac.crossing_offsets[k];
            }
            jac.crossing.clear();
            jac.crossing.resize(jac.arm_entries.len(), (0, 0.0));
            let mut next = std::mem::take(&mut jac.crossing_next);
            next.copy_from_slice(&jac.crossing_offsets[..n]);
            for i in 0..n_m {
                for &(k, arm) in &jac.arm_entries[jac.arm_offsets[i]..jac.arm_offsets[i + 1]] {
                    jac.crossing[next[k]] = (i, arm);
                    next[k] += 1;
                }
            }
            jac.crossing_next = next;
        }
        if stale && n_contact > 0 {
            // Contact velocity Jacobians: the velocities are linear in u, and a contact point's
            // velocity depends only on the coordinates above its foot.
            let mut probes = std::mem::take(&mut jac.contact_probes);
            let full = probes.due_for_full_pass();
            if full {
                jac.columns.fill([0.0; 3]);
            }
            probes.run(n, &mut jac.unit, |columns, owners, u| {
                match &jac.basis {
                    Some(basis) => sys.contact_velocities_from_basis(basis, u, &mut jac.velocities),
                    None => {
                        sys.contact_kinematics(state.q, u, &mut jac.positions, &mut jac.velocities)
                    }
                }
                for c in 0..n_contact {
                    if let Some(k) = ColumnProbes::owner(columns, owners, c) {
                        jac.columns[c * n + k] = jac.velocities[c];
                    }
                }
            });
            if full {
                for (c, s) in jac.support_of.iter_mut().enumerate() {
                    s.clear();
                    s.extend((0..n).filter(|&k| jac.columns[c * n + k] != [0.0; 3]));
                }
                probes.colour(n, &jac.support_of);
            }
            jac.contact_probes = probes;
        }
        if stale {
            jac.arms_q.copy_from_slice(state.q);
            jac.arms_age = Some(0);
        } else if let Some(age) = &mut jac.arms_age {
            *age += 1;
        }

        // C = Σ_c J_cᵀ (∂F_c/∂v) J_c and K = Σ_c J_cᵀ (∂F_c/∂y) e_yᵀ J_c (both not
        // symmetric: the friction limit depends on the normal force); points off the floor
        // have no force.
        jac.damping.fill(0.0);
        jac.stiffness.fill(0.0);
        for c in 0..n_contact {
            let (p, v) = (outputs.contact_positions[c], outputs.contact_velocities[c]);
            let ContactDerivatives {
                velocity: d,
                height,
            } = contact_derivatives(&contact, p, v);
            // A point swinging above the floor feels ~1e-10 N: nothing to add.
            let negligible = 1e-9;
            if d.iter()
                .flatten()
                .chain(&height)
                .all(|x| x.abs() < negligible)
            {
                continue;
            }
            let cols = &jac.columns[c * n..(c + 1) * n];
            let support = &jac.support_of[c];
            for &l in support {
                let jl = cols[l];
                // Row l of J_cᵀ (∂F/∂v) and of J_cᵀ (∂F/∂y).
                let dl = [0, 1, 2].map(|k| jl[0] * d[0][k] + jl[1] * d[1][k] + jl[2] * d[2][k]);
                let hl = jl[0] * height[0] + jl[1] * height[1] + jl[2] * height[2];
                let damping = &mut jac.damping[l * n..(l + 1) * n];
                let stiffness = &mut jac.stiffness[l * n..(l + 1) * n];
                for &k in support {
                    let jk = cols[k];
                    damping[k] += dl[0] * jk[0] + dl[1] * jk[1] + dl[2] * jk[2];
                    stiffness[k] += hl * jk[1];
                }
            }
        }
        for spring in &support.springs {
            let k = spring.coordinate;
            jac.damping[k * n + k] -= spring.damping.max(0.0);
            jac.stiffness[k * n + k] -= spring.stiffness.max(0.0);
        }
        for (k, law) in sys.passive_moments() {
            let kk = *k * n + *k;
            jac.stiffness[kk] += law.stiffness(state.q[*k]).min(0.0);
            jac.damping[kk] -= law.damping.max(0.0);
        }

        sys.mass_matrix(state.q, &mut jac.mass);
        transpose(&jac.mass, n, &mut jac.mass_t);
        jac.factored_shift = None;
        Ok(())
    }

    /// With `W`'s blocks `q' : ∂/∂u = I`; `u' : M⁻¹(K − Rᵀ diag(F'_MTU) R, C, Rᵀ diag(F'_L))`
    /// for `(q, u, L_CE)`; `activation' : diag`; `L_CE' : (−diag(V'_MTU) R, diag)`,
    /// eliminating `z_q` and `z_L` leaves one dense `n_q × n_q` system for the speeds:
    ///
    /// ```text
    /// A = M − cC − c²K + Rᵀ diag(c²·F'_MTU + c³·F'_L·g·V'_MTU) R,   g = 1 / (1 − c·∂L_CE'/∂L_CE)
    /// A z_u = M v_u + cK v_q − c Rᵀ(F'_MTU ∘ R v_q) + c Rᵀ(F'_L ∘ g ∘ (v_L − c V'_MTU ∘ R v_q))
    /// z_q = v_q + c z_u,   z_L = g ∘ (v_L − c V'_MTU ∘ R z_q),   z_a = v_a / (1 − c ∂a'/∂a)
    /// ```
    ///
    /// Per factorisation `B = cK − c Rᵀ diag(F'_MTU + c·F'_L·g·V'_MTU) R` is formed once
    /// (then `A = M − cC − cB`), so that each solve's right-hand side is
    /// `M v_u + B v_q + c Rᵀ(F'_L ∘ g ∘ v_L)`: one pass over the moment arms fewer per solve.
    fn solve_shifted(&mut self, c: f64, v: &mut [f64]) -> Result<(), OdeError> {
        let layout = self.layout();
        let sys = self.system();
        let (n, n_m) = (layout.n_q, layout.n_muscle);
        let (_, jac, _, _) = self.jacobian_parts();
        if jac.factored_shift != Some(c) {
            // B first; then A = M − cC − cB (the tendon terms of A are −c times B's).
            for (b, k) in jac.from_q.iter_mut().zip(&jac.stiffness) {
                *b = c * k;
            }
            for i in 0..n_m {
                jac.g_l_ce[i] = 1.0 / (1.0 - c * jac.d_l_ce[i]);
                jac.g_activation[i] = 1.0 / (1.0 - c * jac.d_activation[i]);
                let f = [
                    -c * jac.d_force_d_mtu[i],
                    c * jac.d_force_d_l_ce[i] * jac.g_l_ce[i],
                    c * jac.d_rate_d_mtu[i],
                ];
                jac.coupling[i] = f;
                let beta = f[0] - f[1] * f[2];
                let entries = &jac.arm_entries[jac.arm_offsets[i]..jac.arm_offsets[i + 1]];
                for &(k, rk) in entries {
                    let row = &mut jac.from_q[k * n..(k + 1) * n];
                    let beta_rk = beta * rk;
                    for &(l, rl) in entries {
                        row[l] = beta_rk.mul_add(rl, row[l]);
                    }
                }
            }
            for (a, ((m, d), b)) in jac
                .lu
                .iter_mut()
                .zip(jac.mass.iter().zip(&jac.damping).zip(&jac.from_q))
            {
                *a = (-c).mul_add(d + b, *m);
            }
            transpose(&jac.from_q, n, &mut jac.from_q_t);
            lu_factor(&mut jac.lu, n, &mut jac.pivots).map_err(|k| {
                OdeError::new(format!(
                    "model `{}`: the implicit step's matrix is singular at coordinate {k}",
                    sys.name()
                ))
            })?;
            transpose(&jac.lu, n, &mut jac.lu_columns);
            jac.factored_shift = Some(c);
        }
        let (vq, rest) = v.split_at_mut(n);
        let (vu, rest) = rest.split_at_mut(n);
        let (va, vl) = rest.split_at_mut(n_m);
        two_products(&jac.mass_t, vu, &jac.from_q_t, vq, &mut jac.rhs);
        // + c Rᵀ(F'_L ∘ g ∘ v_L), coordinate by coordinate over the muscles crossing it (in
        // muscle order, the same sums as muscle by muscle into the coordinates).
        for ((t, f), v_l) in jac
            .tendon_terms
            .iter_mut()
            .zip(&jac.coupling)
            .zip(vl.iter())
        {
            *t = f[1] * v_l;
        }
        for (k, bounds) in jac.crossing_offsets.windows(2).enumerate() {
            let mut r = jac.rhs[k];
            for &(i, arm) in &jac.crossing[bounds[0]..bounds[1]] {
                r = arm.mul_add(jac.tendon_terms[i], r);
            }
            jac.rhs[k] = r;
        }
        lu_solve_by_columns(&jac.lu_columns, n, &jac.pivots, &mut jac.rhs, &mut jac.sums);
        vu.copy_from_slice(&jac.rhs);
        for (q, u) in vq.iter_mut().zip(vu.iter()) {
            *q = c.mul_add(*u, *q);
        }
        let offsets = jac.arm_offsets.windows(2);
        for (((bounds, f), g), v_l) in offsets.zip(&jac.coupling).zip(&jac.g_l_ce).zip(vl) {
            let entries = &jac.arm_entries[bounds[0]..bounds[1]];
            let arm_zq = entries.iter().fold(-0.0, |s, &(k, r)| r.mul_add(vq[k], s));
            *v_l = g * (-f[2]).mul_add(arm_zq, *v_l);
        }
        for (z, g) in va.iter_mut().zip(&jac.g_activation) {
            *z *= g;
        }
        Ok(())
    }
}

/// The forward-difference step of a muscle's CE and MTU lengths (m).
#[inline]
fn muscle_probe_step(p: &MuscleParams) -> f64 {
    1e-7 * p.l_ce_opt
}

/// `out = a·x + b·y` for square `n × n` matrices `a` and `b` given transposed
/// (`a_t[j·n + r] = a[r][j]`), each row's two sums taken in column order from −0.0 with each
/// term one fused multiply-add (`out[r] = Σ_j a[r][j]·x[j] + Σ_j b[r][j]·y[j]`, the bits of
/// the row's own dot products taken that way).
/// Eight rows at a time: the loop over a block's rows has no reduction in it, so it runs in
/// SIMD lanes where a row's dot product cannot (its order fixes the result).
fn two_products(a_t: &[f64], x: &[f64], b_t: &[f64], y: &[f64], out: &mut [f64]) {
    const ROWS: usize = 8;
    let n = out.len();
    let mut r0 = 0;
    while r0 + ROWS <= n {
        let (mut s, mut t) = ([-0.0; ROWS], [-0.0; ROWS]);
        for j in 0..n {
            let a: &[f64; ROWS] = a_t[j * n + r0..j * n + r0 + ROWS].try_into().expect("rows");
            let b: &[f64; ROWS] = b_t[j * n + r0..j * n + r0 + ROWS].try_into().expect("rows");
            for l in 0..ROWS {
                s[l] = a[l].mul_add(x[j], s[l]);
                t[l] = b[l].mul_add(y[j], t[l]);
            }
        }
        for l in 0..ROWS {
            out[r0 + l] = s[l] + t[l];
        }
        r0 += ROWS;
    }
    for r in r0..n {
        let (mut s, mut t) = (-0.0, -0.0);
        for j in 0..n {
            s = a_t[j * n + r].mul_add(x[j], s);
            t = b_t[j * n + r].mul_add(y[j], t);
        }
        out[r] = s + t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{contact_force, THESIS};
    use crate::solve::fused_dot;

    #[test]
    fn two_products_are_the_row_dot_products_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for n in [1, 7, 8, 9, 24, 25] {
            let mut v = |k: usize| -> Vec<f64> {
                (0..k)
                    .map(|i| match i % 13 {
                        0 => 0.0,
                        1 => -0.0,
                        _ => rng.gen_range(-1e3..1e3) * 10f64.powi(rng.gen_range(-8..8)),
                    })
                    .collect()
            };
            let (a, b, x, y) = (v(n * n), v(n * n), v(n), v(n));
            let (mut a_t, mut b_t) = (vec![0.0; n * n], vec![0.0; n * n]);
            transpose(&a, n, &mut a_t);
            transpose(&b, n, &mut b_t);
            let mut out = vec![0.0; n];
            two_products(&a_t, &x, &b_t, &y, &mut out);
            for r in 0..n {
                let expected =
                    fused_dot(&a[r * n..(r + 1) * n], &x) + fused_dot(&b[r * n..(r + 1) * n], &y);
                assert_eq!(out[r].to_bits(), expected.to_bits(), "n {n} row {r}");
            }
        }
        // All-zero products with negative zeros: the sums' sign of zero as a sum from −0.0.
        let (a_t, x) = (vec![-0.0; 64], vec![1.0; 8]);
        let mut out = vec![1.0; 8];
        two_products(&a_t, &x, &a_t, &x, &mut out);
        assert!(out.iter().all(|o| *o == 0.0 && o.is_sign_negative()));
    }

    #[test]
    fn coloured_probes_recover_a_sparse_linear_map() {
        // y = A u with rows depending on {0, 1}, {1, 2}, {3}, {0, 4}; coordinate 5 unused.
        let a = [
            [1.0, 2.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 3.0, 4.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 5.0, 0.0, 0.0],
            [6.0, 0.0, 0.0, 0.0, 7.0, 0.0],
        ];
        let (n, rows) = (6, 4);
        let mut probes = ColumnProbes::default();
        let mut unit = vec![0.0; n];
        let mut recovered = vec![[0.0; 6]; rows];
        let mut evaluations = 0;
        for pass in 0..2 {
            for r in &mut recovered {
                r.fill(0.0);
            }
            let full = probes.due_for_full_pass();
            assert_eq!(full, pass == 0);
            probes.run(n, &mut unit, |columns, owners, u| {
                evaluations += 1;
                for (r, row) in a.iter().enumerate() {
                    let y: f64 = row.iter().zip(u).map(|(a, u)| a * u).sum();
                    if let Some(k) = ColumnProbes::owner(columns, owners, r) {
                        recovered[r][k] = y;
                    }
                }
            });
            if full {
                let pattern: Vec<Vec<usize>> = a
                    .iter()
                    .map(|row| (0..n).filter(|&k| row[k] != 0.0).collect())
                    .collect();
                probes.colour(n, &pattern);
            }
            assert_eq!(recovered, a.to_vec(), "pass {pass}");
        }
        assert_eq!(probes.probes(), 2);
        assert_eq!(evaluations, n + 2);
    }

    #[test]
    fn contact_derivatives_match_central_differences() {
        // Loaded, sliding in every direction, nearly sticking, lifting off, and at the
        // elastic exponent's cap (deep penetration).
        for (p, v) in [
            ([0.1, -0.004, 0.2], [0.0, -0.1, 0.0]),
            ([0.1, -0.004, 0.2], [0.01, 0.05, -0.02]),
            ([0.1, -0.004, 0.2], [0.3, -0.2, 0.1]),
            ([0.1, -0.002, 0.2], [-0.05, 0.01, 0.02]),
            ([0.1, -0.004, 0.2], [1e-6, 0.0, 0.0]),
            ([0.0, 0.0005, 0.0], [0.02, -0.01, 0.01]),
            ([0.0, -0.05, 0.0], [0.02, -0.01, 0.01]),
        ] {
            let d = contact_derivatives(&THESIS, p, v);
            let scale = contact_force(p, v, &THESIS)
                .iter()
                .fold(1.0_f64, |m, f| m.max(f.abs()));
            for k in 0..3 {
                let h = 1e-8;
                let (mut vp, mut vm) = (v, v);
                vp[k] += h;
                vm[k] -= h;
                let (fp, fm) = (contact_force(p, vp, &THESIS), contact_force(p, vm, &THESIS));
                for r in 0..3 {
                    let fd = (fp[r] - fm[r]) / (2.0 * h);
                    assert!(
                        (fd - d.velocity[r][k]).abs() <= 1e-5 * fd.abs().max(scale),
                        "p {p:?} v {v:?}: dF{r}/dv{k} = {} vs {fd}",
                        d.velocity[r][k]
                    );
                }
            }
            let h = 1e-9;
            let (mut pp, mut pm) = (p, p);
            pp[1] += h;
            pm[1] -= h;
            let (fp, fm) = (contact_force(pp, v, &THESIS), contact_force(pm, v, &THESIS));
            for r in 0..3 {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                assert!(
                    (fd - d.height[r]).abs() <= 1e-5 * fd.abs().max(scale),
                    "p {p:?} v {v:?}: dF{r}/dy = {} vs {fd}",
                    d.height[r]
                );
            }
        }
        // Swinging 5 cm above the floor: the force is ~1e-10 N, and so are its derivatives.
        let d = contact_derivatives(&THESIS, [0.0, 0.05, 0.0], [0.5, 0.1, 0.0]);
        assert!(
            d.velocity
                .iter()
                .flatten()
                .chain(&d.height)
                .all(|x| x.abs() < 1e-6),
            "{d:?}"
        );
        // Above the floor with an upward speed the damping cancels the spring: no force.
        let d = contact_derivatives(&THESIS, [0.0, 0.002, 0.0], [0.0, 10.0, 0.0]);
        assert_eq!(d, ContactDerivatives::default());
    }
}
