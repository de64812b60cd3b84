//! Equations of motion by Kane's method, derived symbolically into an expression [`Graph`].
//!
//! Input: the kinematic tree of single-axis joints ([`runtime::tree::Tree`]). Output:
//! [`Equations`], the expressions of `M(q) u' = F(q, u, loads)` (with `q' = u`) and of the
//! kinematic outputs, all in one hash-consed graph so that shared subexpressions are computed
//! once per generated function.
//!
//! The derivation, in SymPy mechanics' vocabulary:
//! 1. Kinematics ([`kinematics`]), link by link from the ground: the rotation of each link
//!    relative to its parent, its angular velocity `ω` and the velocity `v` of its origin, and
//!    the acceleration remainders `α_r`, `a_r` (the accelerations with `u' = 0`), all expressed
//!    in the link's own frame so that inertia tensors stay constant.
//! 2. Rigid groups: links welded together (`Fixed` joints, e.g. the arms on the thorax) move as
//!    one rigid body, so their mass properties are combined numerically into the frame of the
//!    group's moving link; Kane's sums then run over groups, not links.
//! 3. Partial velocities `∂v/∂u_k` and partial angular velocities `∂ω/∂u_k`, by symbolic
//!    differentiation of the velocity expressions with respect to each speed.
//! 4. Generalised inertia forces: `F*_k = -Σ_b [∂v_b/∂u_k · m_b a_b + ∂ω_b/∂u_k · (I_b α_b +
//!    ω_b × I_b ω_b)]`. Because `a_b = a_r + Σ_l (∂v_b/∂u_l) u'_l` (and likewise for `α_b`), the
//!    coefficient of `u'_l` gives the mass matrix `M_kl = Σ_b m_b ∂v_b/∂u_k · ∂v_b/∂u_l +
//!    ∂ω_b/∂u_k · I_b ∂ω_b/∂u_l`, and the rest goes to the forcing.
//! 5. Generalised active forces: gravity `Σ_b ∂v_b/∂u_k · m_b g`, the generalised force `τ_k`
//!    of each coordinate, and every applied point force `Σ_p ∂v_p/∂u_k · f_p`.
//!    `F_k = F_k(active) + F*_k(u' = 0)`.

mod kinematics;

use crate::expr::{Graph, Id, Mat3, Var, Vec3};
use runtime::tree::Tree;

pub use kinematics::LinkKinematics;

/// The symbolic inputs of the generated functions.
#[derive(Clone, Debug)]
pub struct Inputs {
    /// Coordinates `q`, one per coordinate.
    pub q: Vec<Id>,
    /// Generalised speeds `u`.
    pub u: Vec<Id>,
    /// Generalised forces `τ` (one per coordinate).
    pub tau: Vec<Id>,
    /// Applied forces at the force points, ground frame.
    pub point_forces: Vec<Vec3>,
}

/// Mass properties of a rigid group, in the frame of its moving link.
#[derive(Clone, Debug)]
pub struct Group {
    /// The link whose frame the group's properties are expressed in (`None`: the ground).
    pub link: Option<usize>,
    pub mass: f64,
    pub com: [f64; 3],
    /// Inertia about the group's centre of mass.
    pub inertia: [[f64; 3]; 3],
}

/// Everything the code generator emits, as expressions of one graph.
pub struct Equations {
    pub graph: Graph,
    pub inputs: Inputs,
    pub n_q: usize,
    /// Rigid groups carrying mass.
    pub groups: Vec<Group>,
    /// Mass matrix `M`, row-major `n_q × n_q`, symmetric.
    pub mass_matrix: Vec<Id>,
    /// Forcing `F` of `M u' = F`.
    pub forcing: Vec<Id>,
    /// Body frame rotations (body to ground), in model body order.
    pub body_rotation: Vec<Mat3>,
    /// Body frame origins in the ground frame.
    pub body_origin: Vec<Vec3>,
    /// Named point positions, ground frame.
    pub point_position: Vec<Vec3>,
    /// Named point velocities, ground frame.
    pub point_velocity: Vec<Vec3>,
    pub kinetic_energy: Id,
    pub potential_energy: Id,
    /// Whole-body centre of mass, ground frame.
    pub center_of_mass: Vec3,
    /// Per link kinematics (kept for later stages such as muscle paths).
    pub links: Vec<LinkKinematics>,
}

/// Derives the equations of motion of `tree`.
pub fn derive(tree: &Tree) -> Equations {
    let mut g = Graph::new();
    let n = tree.n_q();
    let q: Vec<Id> = (0..n).map(|k| g.var(format!("q{k}"))).collect();
    let u: Vec<Id> = (0..n).map(|k| g.var(format!("u{k}"))).collect();
    let tau: Vec<Id> = (0..n).map(|k| g.var(format!("tau{k}"))).collect();
    let force_points = tree.force_points();
    let point_forces: Vec<Vec3> = (0..force_points.len())
        .map(|j| [0, 1, 2].map(|c| g.var(format!("f{j}_{c}"))))
        .collect();
    let inputs = Inputs {
        q,
        u,
        tau,
        point_forces,
    };
    let u_vars: Vec<Var> = inputs
        .u
        .iter()
        .map(|&id| g.as_var(id).expect("speeds are variables"))
        .collect();

    let links = kinematics::links(&mut g, tree, &inputs);
    let groups = rigid_groups(tree);

    // Partial (angular) velocities of each group's centre of mass, and the group's
    // velocity-dependent remainders, all in the group link's frame.
    struct GroupTerms {
        mass: Id,
        inertia: Mat3,
        partial_v: Vec<Vec3>,
        partial_w: Vec<Vec3>,
        /// `m (g - a_r)`: gravity minus the inertia force remainder.
        force: Vec3,
        /// `-(I α_r + ω × I ω)`.
        torque: Vec3,
        v_com: Vec3,
        omega: Vec3,
        r_com: Vec3,
    }
    let mut terms = Vec::new();
    for group in &groups {
        let mass = g.constant(group.mass);
        let inertia = g.mat3_const(group.inertia);
        let com = g.vec3_const(group.com);
        let Some(l) = group.link else {
            // Welded to the ground: no velocity, constant potential energy.
            let zero = g.zero();
            terms.push(GroupTerms {
                mass,
                inertia,
                partial_v: vec![[zero; 3]; n],
                partial_w: vec![[zero; 3]; n],
                force: [zero; 3],
                torque: [zero; 3],
                v_com: [zero; 3],
                omega: [zero; 3],
                r_com: com,
            });
            continue;
        };
        let k = &links[l];
        let w_x_c = g.cross(k.omega, com);
        let v_com = g.vec_add(k.velocity, w_x_c);
        let partial_v: Vec<Vec3> = u_vars
            .iter()
            .map(|&uv| v_com.map(|c| g.derivative(c, uv)))
            .collect();
        let partial_w: Vec<Vec3> = u_vars
            .iter()
            .map(|&uv| k.omega.map(|c| g.derivative(c, uv)))
            .collect();
        // a_r(com) = a_r + α_r × c + ω × (ω × c).
        let ac1 = g.cross(k.alpha_rem, com);
        let ac2 = g.cross(k.omega, w_x_c);
        let ac = g.vec_add(k.accel_rem, ac1);
        let a_com = g.vec_add(ac, ac2);
        let g_minus_a = g.vec_sub(k.gravity, a_com);
        let force = g.vec_scale(mass, g_minus_a);
        let i_alpha = g.mat_vec(&inertia, k.alpha_rem);
        let i_w = g.mat_vec(&inertia, k.omega);
        let w_x_iw = g.cross(k.omega, i_w);
        let t = g.vec_add(i_alpha, w_x_iw);
        let zero3 = [g.zero(); 3];
        let torque = g.vec_sub(zero3, t);
        let rc = g.mat_vec(&k.rotation_to_ground, com);
        let r_com = g.vec_add(k.origin, rc);
        terms.push(GroupTerms {
            mass,
            inertia,
            partial_v,
            partial_w,
            force,
            torque,
            v_com,
            omega: k.omega,
            r_com,
        });
    }

    // Mass matrix, lower triangle computed, mirrored.
    let zero = g.zero();
    let mut mass_matrix = vec![zero; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut acc = g.zero();
            for t in &terms {
                let vv = g.dot(t.partial_v[i], t.partial_v[j]);
                let mvv = g.mul(t.mass, vv);
                let iw = g.mat_vec(&t.inertia, t.partial_w[j]);
                let wiw = g.dot(t.partial_w[i], iw);
                acc = g.add(acc, mvv);
                acc = g.add(acc, wiw);
            }
            mass_matrix[i * n + j] = acc;
            mass_matrix[j * n + i] = acc;
        }
    }

    // Forcing.
    let mut forcing = Vec::with_capacity(n);
    for k in 0..n {
        let mut acc = inputs.tau[k];
        for t in &terms {
            let a = g.dot(t.partial_v[k], t.force);
            let b = g.dot(t.partial_w[k], t.torque);
            acc = g.add(acc, a);
            acc = g.add(acc, b);
        }
        forcing.push(acc);
    }
    // Applied point forces: ∂v_p/∂u_k · f_p, with the force brought into the link frame.
    for (j, &p) in force_points.iter().enumerate() {
        let point = &tree.points[p];
        let k = &links[point.link];
        let r = g.vec3_const(point.position);
        let w_x_r = g.cross(k.omega, r);
        let v_p = g.vec_add(k.velocity, w_x_r);
        let f_local = g.mat_t_vec(&k.rotation_to_ground, inputs.point_forces[j]);
        for (c, &uv) in u_vars.iter().enumerate() {
            let dv = v_p.map(|x| g.derivative(x, uv));
            let work = g.dot(dv, f_local);
            forcing[c] = g.add(forcing[c], work);
        }
    }

    // Energies and centre of mass.
    let half = g.constant(0.5);
    let mut kinetic = g.zero();
    let mut potential = g.zero();
    let mut moment = [g.zero(); 3];
    let gravity = g.vec3_const(tree.gravity);
    for t in &terms {
        let vv = g.dot(t.v_com, t.v_com);
        let mvv = g.mul(t.mass, vv);
        let iw = g.mat_vec(&t.inertia, t.omega);
        let wiw = g.dot(t.omega, iw);
        let twice = g.add(mvv, wiw);
        let ke = g.mul(half, twice);
        kinetic = g.add(kinetic, ke);
        let gr = g.dot(gravity, t.r_com);
        let mgr = g.mul(t.mass, gr);
        potential = g.sub(potential, mgr);
        let mr = g.vec_scale(t.mass, t.r_com);
        moment = g.vec_add(moment, mr);
    }
    let total_mass: f64 = groups.iter().map(|gr| gr.mass).sum();
    let center_of_mass = if total_mass > 0.0 {
        let inv = g.constant(1.0 / total_mass);
        g.vec_scale(inv, moment)
    } else {
        [g.zero(); 3]
    };

    let body_rotation = tree
        .bodies
        .iter()
        .map(|b| links[b.link].rotation_to_ground)
        .collect();
    let body_origin = tree.bodies.iter().map(|b| links[b.link].origin).collect();
    let mut point_position = Vec::new();
    let mut point_velocity = Vec::new();
    for point in &tree.points {
        let k = &links[point.link];
        let r = g.vec3_const(point.position);
        let rr = g.mat_vec(&k.rotation_to_ground, r);
        point_position.push(g.vec_add(k.origin, rr));
        let w_x_r = g.cross(k.omega, r);
        let v_local = g.vec_add(k.velocity, w_x_r);
        point_velocity.push(g.mat_vec(&k.rotation_to_ground, v_local));
    }

    Equations {
        graph: g,
        inputs,
        n_q: n,
        groups,
        mass_matrix,
        forcing,
        body_rotation,
        body_origin,
        point_position,
        point_velocity,
        kinetic_energy: kinetic,
        potential_energy: potential,
        center_of_mass,
        links,
    }
}

/// Combines the mass of links welded together into groups, one per moving link that carries
/// mass directly or through welded descendants (plus one for links welded to the ground).
pub fn rigid_groups(tree: &Tree) -> Vec<Group> {
    use runtime::tree::LinkJoint;
    // For each link: the moving link (or ground) it is rigidly attached to, and the fixed
    // transform from the link's frame to that link's frame.
    let mut anchor: Vec<(Option<usize>, [[f64; 3]; 3], [f64; 3])> =
        Vec::with_capacity(tree.links.len());
    for (i, link) in tree.links.iter().enumerate() {
        let moving = !matches!(link.joint, LinkJoint::Fixed);
        if moving {
            anchor.push((Some(i), runtime::tree::IDENTITY, [0.0; 3]));
            continue;
        }
        // Fixed: anchor of the parent, composed with this placement.
        let (a, r_pa, p_pa) = match link.parent {
            Some(p) => anchor[p],
            None => (None, runtime::tree::IDENTITY, [0.0; 3]),
        };
        let r = mat_mul(&r_pa, &link.rotation);
        let t = vec_add(p_pa, mat_vec(&r_pa, link.translation));
        anchor.push((a, r, t));
    }
    // Members of each group (in link order): (mass, COM and inertia about the COM, both in the
    // anchor frame).
    let mut order: Vec<Option<usize>> = Vec::new();
    let mut members: Vec<Vec<(f64, [f64; 3], [[f64; 3]; 3])>> = Vec::new();
    for (i, link) in tree.links.iter().enumerate() {
        if link.mass <= 0.0 {
            continue;
        }
        let (a, r, t) = anchor[i];
        let slot = match order.iter().position(|&o| o == a) {
            Some(s) => s,
            None => {
                order.push(a);
                members.push(Vec::new());
                order.len() - 1
            }
        };
        let c = vec_add(t, mat_vec(&r, link.com));
        let ic = mat_mul(&mat_mul(&r, &link.inertia), &transpose(&r));
        members[slot].push((link.mass, c, ic));
    }
    let mut groups = Vec::with_capacity(order.len());
    for (slot, &link) in order.iter().enumerate() {
        let m: f64 = members[slot].iter().map(|x| x.0).sum();
        let com = if members[slot].len() == 1 {
            members[slot][0].1
        } else {
            [0, 1, 2].map(|k| members[slot].iter().map(|x| x.0 * x.1[k]).sum::<f64>() / m)
        };
        // Parallel-axis theorem about the group's COM; exact for a single member (d = 0).
        let mut inertia = [[0.0; 3]; 3];
        for &(mi, ci, ii) in &members[slot] {
            let shift = parallel_axis(mi, [0, 1, 2].map(|k| ci[k] - com[k]));
            for k in 0..3 {
                for l in 0..3 {
                    inertia[k][l] += ii[k][l] + shift[k][l];
                }
            }
        }
        groups.push(Group {
            link,
            mass: m,
            com,
            inertia,
        });
    }
    groups
}

/// Inertia of a point mass `m` at `c` about the origin: `m (|c|² 1 - c cᵀ)`.
fn parallel_axis(m: f64, c: [f64; 3]) -> [[f64; 3]; 3] {
    let cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    let mut out = [[0.0; 3]; 3];
    for k in 0..3 {
        for l in 0..3 {
            out[k][l] = m * (if k == l { cc } else { 0.0 } - c[k] * c[l]);
        }
    }
    out
}

fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

fn mat_vec(a: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn transpose(a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| a[j][i]))
}

fn vec_add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i] + b[i])
}
