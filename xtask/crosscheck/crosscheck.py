"""Compare one model's generated equations of motion with Pinocchio and MuJoCo.

Run by `cargo xtask crosscheck`, which exports the model to URDF and MJCF with `nmsim export`
and passes the files here. At random states (q, u, u') this script asks `nmsim eval` for the
mass matrix M and forcing F of M u' = F (zero inputs) and `nmsim inverse` for the generalised
forces tau = M u' - F, then evaluates the same quantities with

* Pinocchio: M from crba, tau from rnea, F = -rnea(q, u, 0), u' from aba (compared as M u',
  so that an ill-conditioned M at a random state does not amplify rounding);
* MuJoCo: M from mj_fullM after mj_forward, tau from mj_inverse's qfrc_inverse,
  F = -qfrc_bias, u' from qacc with no constraints, damping or armature.

It also compares the kinematic outputs: the whole-body centre of mass and the kinetic and
potential energy with both peers, and the named points' positions and velocities with MuJoCo's
sites (site_xpos, mj_objectVelocity). For muscles it rebuilds each path from MuJoCo's path-point
sites (the active ones, the conditions read from the model file): length as the sum of segment
lengths, moment arms -dL/dq from the site Jacobians (mj_jacSite), speed dL/dq u; and where no
conditional via point is active it also compares MuJoCo's own spatial tendon (ten_length,
ten_velocity, -ten_J).

Coordinates are matched by joint name (the exporters name each joint after its coordinate),
so the peers' own joint order does not matter. Writes a JSON summary with the worst relative
difference, max |ours - peer| / max(max |ours|, max |peer|), per peer and quantity.
"""

import argparse
import json
import subprocess
import sys

import mujoco
import numpy as np
import pinocchio as pin


def run_nmsim(nmsim, command, model, states, path):
    with open(path, "w") as f:
        json.dump(states, f)
    out = subprocess.run(
        [nmsim, command, "--model", model, "--state", path],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        sys.exit(f"nmsim {command} failed for {model}: {out.stderr.strip()}")
    return json.loads(out.stdout)


def relative(ours, peer):
    ours = np.asarray(ours, dtype=float)
    peer = np.asarray(peer, dtype=float)
    scale = max(np.abs(ours).max(), np.abs(peer).max(), 1e-300)
    return float(np.abs(ours - peer).max() / scale)


def residual(m, ours, peer):
    """Accelerations compared through the equations of motion: relative difference of M u'.

    A nearly singular mass matrix (ball joints near gimbal lock at random states) amplifies
    rounding in u' by its condition number; M u' (the forces) is what both sides solve for.
    """
    return relative(m @ np.asarray(ours), m @ np.asarray(peer))


def pinocchio_index(model, names):
    """Configuration and velocity index of each named joint, checking 1:1 single DOFs."""
    if model.nq != len(names) or model.nv != len(names):
        sys.exit(f"Pinocchio model has nq = {model.nq}, nv = {model.nv}; expected {len(names)}")
    iq, iv = [], []
    for name in names:
        if not model.existJointName(name):
            sys.exit(f"Pinocchio model has no joint named {name!r}")
        joint = model.joints[model.getJointId(name)]
        if joint.nq != 1 or joint.nv != 1:
            sys.exit(f"Pinocchio joint {name!r} has nq = {joint.nq}, nv = {joint.nv}")
        iq.append(joint.idx_q)
        iv.append(joint.idx_v)
    return np.array(iq), np.array(iv)


def mujoco_index(model, names):
    if model.nq != len(names) or model.nv != len(names):
        sys.exit(f"MuJoCo model has nq = {model.nq}, nv = {model.nv}; expected {len(names)}")
    iq, iv = [], []
    for name in names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            sys.exit(f"MuJoCo model has no joint named {name!r}")
        iq.append(model.jnt_qposadr[j])
        iv.append(model.jnt_dofadr[j])
    return np.array(iq), np.array(iv)


def full_mass_matrix(model, data):
    m = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, m)  # MuJoCo >= 4
    except TypeError:
        mujoco.mj_fullM(model, m, data.qM)  # MuJoCo 2.x and 3.x
    return m


def tendon_jacobian(model, data, tendon):
    """Row `tendon` of the tendon Jacobian, dense (MuJoCo 4 stores it sparse)."""
    ten_j = np.asarray(data.ten_J)
    if ten_j.size == model.ntendon * model.nv and not hasattr(model, "ten_J_rownnz"):
        return ten_j.reshape(model.ntendon, model.nv)[tendon]
    row = np.zeros(model.nv)
    start = model.ten_J_rowadr[tendon]
    for k in range(model.ten_J_rownnz[tendon]):
        row[model.ten_J_colind[start + k]] = ten_j[start + k]
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--nmsim", required=True)
    p.add_argument("--model", required=True)
    p.add_argument("--urdf", required=True)
    p.add_argument("--mjcf", required=True)
    p.add_argument("--muscle-paths", required=True,
                   help="JSON of the model's muscles as modelc resolved them (path points, via-point ranges)")
    p.add_argument("--gravity", required=True, help="gx,gy,gz (m/s^2), as --gravity=...",
                   type=lambda s: [float(x) for x in s.split(",")])
    p.add_argument("--samples", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--workdir", required=True)
    p.add_argument("--summary", required=True)
    p.add_argument("--tolerance", type=float, default=1e-8)
    a = p.parse_args()

    if len(a.gravity) != 3:
        sys.exit(f"--gravity needs three components, got {a.gravity}")
    rng = np.random.default_rng(a.seed)
    pm = pin.buildModelFromUrdf(a.urdf)
    pm.gravity.linear = np.array(a.gravity)
    pd = pm.createData()
    mm = mujoco.MjModel.from_xml_path(a.mjcf)
    md = mujoco.MjData(mm)
    if not np.allclose(mm.opt.gravity, a.gravity, rtol=0, atol=0):
        sys.exit(f"MJCF gravity {mm.opt.gravity} differs from the model's {a.gravity}")

    # The coordinate names, from nmsim itself.
    probe = run_nmsim(a.nmsim, "eval", a.model, {"q": [0.0] * pm.nq, "u": [0.0] * pm.nv},
                      f"{a.workdir}/{a.model}-probe.json")
    names = probe["coordinates"]
    n = len(names)
    pin_q, pin_v = pinocchio_index(pm, names)
    mj_q, mj_v = mujoco_index(mm, names)

    fixed_mass = pm.inertias[0].mass
    fixed_com = np.array(pm.inertias[0].lever)

    states = []
    for _ in range(a.samples):
        states.append({
            "q": rng.uniform(-1.5, 1.5, n).tolist(),
            "u": rng.uniform(-2.0, 2.0, n).tolist(),
            "udot": rng.uniform(-3.0, 3.0, n).tolist(),
        })
    ours = run_nmsim(a.nmsim, "eval", a.model,
                     [{"q": s["q"], "u": s["u"]} for s in states],
                     f"{a.workdir}/{a.model}-eval.json")
    inverse = run_nmsim(a.nmsim, "inverse", a.model, states,
                        f"{a.workdir}/{a.model}-inverse.json")

    quantities = ("mass_matrix", "forcing", "udot", "inverse", "com", "energy")
    worst = {peer: {k: 0.0 for k in quantities} for peer in ("pinocchio", "mujoco")}
    points = probe["points"]
    sites = []
    for name in points:
        site = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, name)
        if site < 0:
            sys.exit(f"MuJoCo model has no site named {name!r}")
        sites.append(site)
    if points:
        worst["mujoco"]["points"] = 0.0

    # Muscle paths: site ids of each path point and the conditions of the conditional ones.
    with open(a.muscle_paths) as f:
        declared = {m["name"]: m for m in json.load(f)}
    muscles = []
    for k, name in enumerate(probe["muscles"]):
        if name not in declared:
            sys.exit(f"muscle {name!r} is not in {a.muscle_paths}")
        path = []
        for i, point in enumerate(declared[name]["path"]):
            site = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, f"{name}_p{i}")
            if site < 0:
                sys.exit(f"MuJoCo model has no site {name}_p{i}")
            condition = None
            if "active_when" in point:
                c = point["active_when"]
                condition = (names.index(c["coordinate"]), np.radians(c["range_deg"]))
            path.append((site, condition))
        tendon = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_TENDON, name)
        muscles.append((path, tendon))
    coverage = {"conditional_active": 0, "conditional_inactive": 0}
    if muscles:
        for quantity in ("muscle_length", "muscle_speed", "moment_arm", "tendon"):
            worst["mujoco"][quantity] = 0.0

    def record(peer, quantity, value):
        worst[peer][quantity] = max(worst[peer][quantity], value)

    for s, e, inv in zip(states, ours, inverse):
        q, u, udot = (np.array(s[k]) for k in ("q", "u", "udot"))
        m_ours = np.array(e["mass_matrix"])
        f_ours = np.array(e["forcing"])
        a_ours = np.array(e["udot"])
        tau_ours = np.array(inv["tau"])

        # Pinocchio, in its own ordering, mapped back to ours.
        qp = np.zeros(pm.nq); qp[pin_q] = q
        vp = np.zeros(pm.nv); vp[pin_v] = u
        ap = np.zeros(pm.nv); ap[pin_v] = udot
        mp = pin.crba(pm, pd, qp)
        mp = np.triu(mp) + np.triu(mp, 1).T
        record("pinocchio", "mass_matrix", relative(m_ours, mp[np.ix_(pin_v, pin_v)]))
        record("pinocchio", "inverse", relative(tau_ours, pin.rnea(pm, pd, qp, vp, ap)[pin_v]))
        record("pinocchio", "forcing",
               relative(f_ours, -pin.rnea(pm, pd, qp, vp, np.zeros(pm.nv))[pin_v]))
        record("pinocchio", "udot",
               residual(m_ours, a_ours, pin.aba(pm, pd, qp, vp, np.zeros(pm.nv))[pin_v]))
        # Pinocchio merges bodies welded to the ground into the universe, whose mass its centre
        # of mass and potential energy leave out; ours (and MuJoCo's) count it.
        com_pin = pin.centerOfMass(pm, pd, qp)
        moving = pd.mass[0]
        com_pin = (moving * com_pin + fixed_mass * fixed_com) / (moving + fixed_mass)
        record("pinocchio", "com", relative(e["center_of_mass"], com_pin))
        energy_ours = [e["kinetic_energy"], e["potential_energy"]]
        energy_pin = [pin.computeKineticEnergy(pm, pd, qp, vp),
                      pin.computePotentialEnergy(pm, pd, qp) - fixed_mass * pm.gravity.linear @ fixed_com]
        record("pinocchio", "energy", relative(energy_ours, energy_pin))

        # MuJoCo.
        md.qpos[:] = 0.0; md.qpos[mj_q] = q
        md.qvel[:] = 0.0; md.qvel[mj_v] = u
        md.qfrc_applied[:] = 0.0
        md.ctrl[:] = 0.0
        mujoco.mj_forward(mm, md)
        mf = full_mass_matrix(mm, md)
        record("mujoco", "mass_matrix", relative(m_ours, mf[np.ix_(mj_v, mj_v)]))
        record("mujoco", "forcing", relative(f_ours, -md.qfrc_bias[mj_v]))
        record("mujoco", "udot", residual(m_ours, a_ours, md.qacc[mj_v]))
        record("mujoco", "com", relative(e["center_of_mass"], md.subtree_com[0]))
        record("mujoco", "energy", relative(energy_ours, [md.energy[1], md.energy[0]]))
        if points:
            velocity = np.zeros(6)
            mj_points = []
            for site in sites:
                # Linear velocity at the site, in the world frame: entries 3..6.
                mujoco.mj_objectVelocity(mm, md, mujoco.mjtObj.mjOBJ_SITE, site, velocity, 0)
                mj_points.append(np.concatenate([md.site_xpos[site], velocity[3:]]))
            ours_points = np.hstack([e["point_positions"], e["point_velocities"]])
            record("mujoco", "points", relative(ours_points, mj_points))
        if muscles:
            lengths, arms = [], []
            tendon_ours, tendon_mj = [], []
            jacp = np.zeros((3, mm.nv))
            for k, (path, tendon) in enumerate(muscles):
                active = [site for site, c in path
                          if c is None or c[1][0] <= q[c[0]] <= c[1][1]]
                length, gradient = 0.0, np.zeros(mm.nv)
                for s0, s1 in zip(active, active[1:]):
                    d = md.site_xpos[s1] - md.site_xpos[s0]
                    mujoco.mj_jacSite(mm, md, jacp, None, s1)
                    j1 = jacp.copy()
                    mujoco.mj_jacSite(mm, md, jacp, None, s0)
                    length += np.linalg.norm(d)
                    gradient += d @ (j1 - jacp) / np.linalg.norm(d)
                lengths.append(length)
                arms.append(-gradient[mj_v])
                conditional_active = any(c is not None and c[1][0] <= q[c[0]] <= c[1][1]
                                         for _, c in path)
                if any(c is not None for _, c in path):
                    coverage["conditional_active" if conditional_active
                             else "conditional_inactive"] += 1
                if tendon >= 0 and not conditional_active:
                    j = tendon_jacobian(mm, md, tendon)
                    tendon_ours.append([e["muscle_lengths"][k], e["muscle_speeds"][k],
                                        *e["moment_arms"][k]])
                    tendon_mj.append([md.ten_length[tendon], md.ten_velocity[tendon],
                                      *(-j[mj_v])])
            arms = np.array(arms)
            record("mujoco", "muscle_length", relative(e["muscle_lengths"], lengths))
            record("mujoco", "moment_arm", relative(e["moment_arms"], arms))
            record("mujoco", "muscle_speed", relative(e["muscle_speeds"], -arms @ u))
            if tendon_ours:
                record("mujoco", "tendon", relative(tendon_ours, tendon_mj))
        md.qacc[:] = 0.0; md.qacc[mj_v] = udot
        mujoco.mj_inverse(mm, md)
        record("mujoco", "inverse", relative(tau_ours, md.qfrc_inverse[mj_v]))

    summary = {
        "model": a.model,
        "n_q": n,
        "samples": a.samples,
        "pinocchio_version": pin.__version__,
        "mujoco_version": mujoco.__version__,
        "worst": worst,
        "muscle_states_with_conditional_via_points": coverage,
    }
    with open(a.summary, "w") as f:
        json.dump(summary, f, indent=2)
    failed = False
    for peer, quantities in worst.items():
        cells = "  ".join(f"{k} {v:7.1e}" for k, v in quantities.items())
        bad = max(quantities.values()) > a.tolerance
        failed |= bad
        print(f"{a.model:<16} {peer:<10} {cells}  {'FAIL' if bad else 'ok'}", flush=True)
    if sum(coverage.values()):
        print(f"{'':<16} {'':<10} muscle states with a conditional via point active "
              f"{coverage['conditional_active']}, inactive {coverage['conditional_inactive']}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
