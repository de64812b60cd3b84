"""Cross-check an exported OpenSim model (.osim) against `nmsim eval`.

`cargo xtask crosscheck` exports a muscle model with `nmsim export --format osim` and runs this
script in its virtual environment (which has the `opensim` 4.6 package). The script loads the
file with OpenSim, and at random configurations (and speeds) compares, muscle by muscle, the
musculotendon length (GeometryPath length), the lengthening speed and the moment arm
(`Muscle.computeMomentArm`, OpenSim's -dL/dq, the same sign convention as ours) about every
coordinate with what `nmsim eval` prints; it also compares the mass matrix
(`SimbodyMatterSubsystem.calcM`) and, given the model file, each passive joint moment
(`ExpressionBasedCoordinateForce`) with the model file's formula. It prints the worst absolute differences, writes them to a
JSON summary, and exits non-zero if a length or moment arm differs by more than the tolerance
(m) or the mass matrix by more than `--mass-tolerance` (relative).
"""

import argparse
import json
import subprocess
import sys
import time
import tomllib

import numpy as np
import opensim


def run_eval(nmsim, model, states, path):
    with open(path, "w") as f:
        json.dump(states, f)
    out = subprocess.run([nmsim, "eval", "--model", model, "--state", path],
                         capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"nmsim eval failed for {model}: {out.stderr.strip()}")
    result = json.loads(out.stdout)
    return result if isinstance(result, list) else [result]


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--nmsim", required=True)
    p.add_argument("--model", required=True)
    p.add_argument("--osim", required=True)
    p.add_argument("--samples", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--tolerance", type=float, default=1e-6)
    p.add_argument("--mass-tolerance", type=float, default=1e-8)
    p.add_argument("--model-file", help="the model's TOML file: its passive moments are checked")
    p.add_argument("--passive-tolerance", type=float, default=1e-9,
                   help="largest relative passive-moment difference")
    p.add_argument("--workdir", required=True)
    p.add_argument("--summary")
    a = p.parse_args()

    opensim.Logger.setLevelString("warn")
    started = time.perf_counter()
    om = opensim.Model(a.osim)
    state = om.initSystem()
    version = opensim.GetVersion()

    coordinates = [om.getCoordinateSet().get(i).getName() for i in range(om.getNumCoordinates())]
    n = len(coordinates)
    probe = run_eval(a.nmsim, a.model, {"q": [0.0] * n, "u": [0.0] * n},
                     f"{a.workdir}/{a.model}-osim-probe.json")[0]
    ours_coordinates = probe["coordinates"]
    if sorted(ours_coordinates) != sorted(coordinates):
        sys.exit(f"coordinates differ: ours {ours_coordinates}, OpenSim {coordinates}")
    muscles = probe["muscles"]
    cs = om.getCoordinateSet()
    coord = [cs.get(name) for name in ours_coordinates]
    muscle_set = om.getMuscles()
    osim_muscles = []
    for name in muscles:
        if muscle_set.getIndex(name) < 0:
            sys.exit(f"OpenSim model has no muscle {name!r}")
        osim_muscles.append(muscle_set.get(name))
    if muscle_set.getSize() != len(muscles):
        sys.exit(f"OpenSim model has {muscle_set.getSize()} muscles, ours {len(muscles)}")

    # State index of each of our coordinates (one q and one u per single-axis mobilizer).
    index = []
    for k, c in enumerate(coord):
        for j in range(state.getNQ()):
            state.updQ().set(j, 0.0)
        c.setValue(state, 0.125, False)
        q = np.array([state.getQ().get(j) for j in range(state.getNQ())])
        hits = np.flatnonzero(q != 0.0)
        if len(hits) != 1 or state.getNQ() != n or state.getNU() != n:
            sys.exit(f"coordinate {ours_coordinates[k]} does not map to one state entry")
        index.append(int(hits[0]))

    # Passive moments from the model file, evaluated here with runtime::passive's formula,
    # including its exponent cap (EXPONENT_CAP = 30: exp up to the cap, its tangent line beyond).
    passive = []
    if a.model_file:
        with open(a.model_file, "rb") as f:
            spec = tomllib.load(f)
        for pm in spec.get("passive_moments", []):
            force = om.getForceSet().get(f"passive_{pm['coordinate']}")
            force = opensim.ExpressionBasedCoordinateForce.safeDownCast(force)
            if force is None:
                sys.exit(f"OpenSim force passive_{pm['coordinate']} is not an "
                         "ExpressionBasedCoordinateForce")
            passive.append((pm, ours_coordinates.index(pm["coordinate"]), force))

    def capped_exp(x, cap=30.0):
        return np.exp(x) if x <= cap else np.exp(cap) * (1.0 + (x - cap))

    def passive_moment(pm, q, qdot):
        return (pm.get("k0", 0.0) + pm["k1"] * capped_exp(pm["k2"] * (q - pm["theta"]))
                + pm["k3"] * capped_exp(pm["k4"] * (q - pm["phi"])) - pm.get("damping", 0.0) * qdot)

    # Conditional path points of each muscle (they are left out of OpenSim's current path
    # while inactive).
    conditional = []
    for mus in osim_muscles:
        pps = mus.getGeometryPath().getPathPointSet()
        conditional.append(sum(pps.get(j).getConcreteClassName() == "ConditionalPathPoint"
                               for j in range(pps.getSize())))
    coverage = {"conditional_active": 0, "conditional_inactive": 0}

    rng = np.random.default_rng(a.seed)
    states = [{"q": rng.uniform(-1.5, 1.5, n).tolist(), "u": rng.uniform(-2.0, 2.0, n).tolist()}
              for _ in range(a.samples)]
    ours = run_eval(a.nmsim, a.model, states, f"{a.workdir}/{a.model}-osim-eval.json")

    worst = {"muscle_length": 0.0, "muscle_speed": 0.0, "moment_arm": 0.0, "mass_matrix": 0.0,
             "passive_moment": 0.0}
    where = {k: "" for k in worst}
    matter = om.getMatterSubsystem()

    def record(quantity, value, place):
        if value > worst[quantity]:
            worst[quantity] = value
            where[quantity] = place

    for s, e in zip(states, ours):
        for k in range(n):
            state.updQ().set(index[k], s["q"][k])
            state.updU().set(index[k], s["u"][k])
        om.realizeVelocity(state)
        m = opensim.Matrix()
        matter.calcM(state, m)
        m_osim = np.array([[m.get(index[i], index[j]) for j in range(n)] for i in range(n)])
        m_ours = np.array(e["mass_matrix"])
        d = np.abs(m_osim - m_ours)
        i, j = np.unravel_index(int(d.argmax()), d.shape)
        record("mass_matrix", float(d[i, j] / np.abs(m_ours).max()),
               f"{ours_coordinates[i]}, {ours_coordinates[j]}: ours {m_ours[i, j]:.9g}, "
               f"OpenSim {m_osim[i, j]:.9g}")
        arms = np.array(e["moment_arms"])
        for pm, k, force in passive:
            ours_m = passive_moment(pm, s["q"][k], s["u"][k])
            theirs = force.calcExpressionForce(state)
            record("passive_moment", abs(theirs - ours_m) / max(1.0, abs(ours_m)),
                   f"{pm['coordinate']}: ours {ours_m:.9g}, OpenSim {theirs:.9g} N m")
        for i, (name, mus) in enumerate(zip(muscles, osim_muscles)):
            if conditional[i]:
                total = mus.getGeometryPath().getPathPointSet().getSize()
                active = mus.getGeometryPath().getCurrentPath(state).getSize() - (total - conditional[i])
                coverage["conditional_active"] += active
                coverage["conditional_inactive"] += conditional[i] - active
            record("muscle_length", abs(mus.getLength(state) - e["muscle_lengths"][i]), name)
            record("muscle_speed", abs(mus.getLengtheningSpeed(state) - e["muscle_speeds"][i]), name)
            for k in range(n):
                r = mus.computeMomentArm(state, coord[k])
                record("moment_arm", abs(r - arms[i][k]), f"{name} about {ours_coordinates[k]}")

    elapsed = time.perf_counter() - started
    print(f"  {a.model}: OpenSim {version}, {len(muscles)} muscles, {n} coordinates, "
          f"{a.samples} random states ({elapsed:.1f} s)")
    print(f"    worst |muscle length difference| = {worst['muscle_length']:.3e} m  "
          f"({where['muscle_length']})")
    print(f"    worst |lengthening speed difference| = {worst['muscle_speed']:.3e} m/s  "
          f"({where['muscle_speed']})")
    print(f"    worst |moment arm difference| = {worst['moment_arm']:.3e} m  ({where['moment_arm']})")
    print(f"    worst relative mass-matrix difference = {worst['mass_matrix']:.3e}  "
          f"({where['mass_matrix']})")
    print(f"    worst relative passive-moment difference = {worst['passive_moment']:.3e}  "
          f"({len(passive)} passive moments; {where['passive_moment']})")
    print(f"    conditional via points: {coverage['conditional_active']} active, "
          f"{coverage['conditional_inactive']} inactive over the states")
    failed = [k for k in ("muscle_length", "muscle_speed", "moment_arm")
              if not worst[k] <= a.tolerance]
    if not worst["mass_matrix"] <= a.mass_tolerance:
        failed.append("mass_matrix")
    if not worst["passive_moment"] <= a.passive_tolerance:
        failed.append("passive_moment")
    if a.summary:
        with open(a.summary, "w") as f:
            json.dump({"model": a.model, "opensim": version, "samples": a.samples,
                       "worst": worst, "where": where, "coverage": coverage, "tolerance": a.tolerance,
                       "mass_tolerance": a.mass_tolerance, "failed": failed}, f, indent=2)
    if failed:
        sys.exit(f"{a.model}: OpenSim disagrees on {', '.join(failed)}")


if __name__ == "__main__":
    main()
