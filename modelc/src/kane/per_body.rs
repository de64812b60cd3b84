//! Kane's sums evaluated literally, body by body, with partial velocities from symbolic
//! differentiation: `M_kl = Σ_b m_b ∂v_b/∂u_k · ∂v_b/∂u_l + ∂ω_b/∂u_k · I_b ∂ω_b/∂u_l`,
//! `F_k = τ_k + Σ_b (∂v_b/∂u_k · R_b + ∂ω_b/∂u_k · T_b) + Σ_p ∂v_p/∂u_k · f_p`, plus for each
//! applied link wrench `∂v_o/∂u_k · f + ∂ω/∂u_k · n_o` (link origin `o`, link frame).

use super::{AppliedForce, AppliedWrench, GroupTerms, Inputs, LinkKinematics};
use crate::expr::{Graph, Id, Var, Vec3};

/// Mass matrix (row-major) and forcing.
pub fn equations(
    g: &mut Graph,
    inputs: &Inputs,
    links: &[LinkKinematics],
    terms: &[GroupTerms],
    applied: &[AppliedForce],
    wrenches: &[AppliedWrench],
) -> (Vec<Id>, Vec<Id>) {
    let n = inputs.q.len();
    let u_vars: Vec<Var> = inputs
        .u
        .iter()
        .map(|&id| g.as_var(id).expect("speeds are variables"))
        .collect();
    // Partial velocities of each group's COM and partial angular velocities, link frame.
    let partials: Vec<(Vec<Vec3>, Vec<Vec3>)> = terms
        .iter()
        .map(|t| {
            let pv = u_vars
                .iter()
                .map(|&uv| t.v_com.map(|c| g.derivative(c, uv)))
                .collect();
            let pw = u_vars
                .iter()
                .map(|&uv| t.omega.map(|c| g.derivative(c, uv)))
                .collect();
            (pv, pw)
        })
        .collect();

    let zero = g.zero();
    let mut mass_matrix = vec![zero; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut acc = g.zero();
            for (t, (pv, pw)) in terms.iter().zip(&partials) {
                let vv = g.dot(pv[i], pv[j]);
                let mvv = g.mul(t.mass, vv);
                let iw = g.mat_vec(&t.inertia, pw[j]);
                let wiw = g.dot(pw[i], iw);
                acc = g.add(acc, mvv);
                acc = g.add(acc, wiw);
            }
            mass_matrix[i * n + j] = acc;
            mass_matrix[j * n + i] = acc;
        }
    }

    let mut forcing = Vec::with_capacity(n);
    for k in 0..n {
        let mut acc = inputs.tau[k];
        for (t, (pv, pw)) in terms.iter().zip(&partials) {
            let a = g.dot(pv[k], t.force);
            let b = g.dot(pw[k], t.torque);
            acc = g.add(acc, a);
            acc = g.add(acc, b);
        }
        forcing.push(acc);
    }
    // Applied point forces: ∂v_p/∂u_k · f_p, with the force brought into the link frame.
    for a in applied {
        let k = &links[a.link];
        let r = g.vec3_const(a.position);
        let w_x_r = g.cross(k.omega, r);
        let v_p = g.vec_add(k.velocity, w_x_r);
        let f_local = g.mat_t_vec(&k.rotation_to_ground, a.force);
        for (c, &uv) in u_vars.iter().enumerate() {
            let dv = v_p.map(|x| g.derivative(x, uv));
            let work = g.dot(dv, f_local);
            forcing[c] = g.add(forcing[c], work);
        }
    }
    // Applied wrenches (ground frame, moment about the ground origin): as a force at the link
    // origin, `n_o = n_0 − o × f`, and a moment, both brought into the link frame.
    for w in wrenches {
        let k = &links[w.link];
        let o_x_f = g.cross(k.origin, w.force);
        let n_o = g.vec_sub(w.moment, o_x_f);
        let f_local = g.mat_t_vec(&k.rotation_to_ground, w.force);
        let n_local = g.mat_t_vec(&k.rotation_to_ground, n_o);
        for (c, &uv) in u_vars.iter().enumerate() {
            let dv = k.velocity.map(|x| g.derivative(x, uv));
            let dw = k.omega.map(|x| g.derivative(x, uv));
            let force_work = g.dot(dv, f_local);
            let moment_work = g.dot(dw, n_local);
            forcing[c] = g.add(forcing[c], force_work);
            forcing[c] = g.add(forcing[c], moment_work);
        }
    }
    (mass_matrix, forcing)
}
