//! Kane's sums evaluated literally, body by body, with partial velocities from symbolic
//! differentiation: `M_kl = Σ_b m_b ∂v_b/∂u_k · ∂v_b/∂u_l + ∂ω_b/∂u_k · I_b ∂ω_b/∂u_l`,
//! `F_k = τ_k + Σ_b (∂v_b/∂u_k · R_b + ∂ω_b/∂u_k · T_b) + Σ_p ∂v_p/∂u_k · f_p`.

use super::{AppliedForce, GroupTerms, Inputs, LinkKinematics};
use crate::expr::{Graph, Id, Var, Vec3};

/// Mass matrix (row-major) and forcing.
pub fn equations(
    g: &mut Graph,
    inputs: &Inputs,
    links: &[LinkKinematics],
    terms: &[GroupTerms],
    applied: &[AppliedForce],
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
    (mass_matrix, forcing)
}
