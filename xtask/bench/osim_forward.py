"""Time OpenSim's forward simulation of an exported model (`nmsim export --format osim`).

Loads the .osim file, drives every muscle with a constant excitation through a
PrescribedController, starts from the default (all-zero: upright) configuration at rest with the
muscles equilibrated, and integrates with OpenSim's Manager (its default Runge-Kutta-Merson
integrator) to `--duration` seconds at `--accuracy`. The exported model has no ground contact,
so the model falls: this is a timing benchmark only. Prints one JSON object: the wall time of
the integration alone (`seconds`; its processor time `cpu_seconds`) and of loading plus initialisation (`setup_seconds`), the
integrator's step count, the final time reached and the pelvis-height change as a sanity check.
"""

import argparse
import json
import sys
import time

import opensim


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--osim", required=True)
    p.add_argument("--duration", type=float, default=1.68)
    p.add_argument("--excitation", type=float, default=0.05)
    p.add_argument("--accuracy", type=float, default=1e-3)
    p.add_argument("--repeats", type=int, default=1)
    a = p.parse_args()

    opensim.Logger.setLevelString("warn")
    t0 = time.perf_counter()
    model = opensim.Model(a.osim)
    controller = opensim.PrescribedController()
    controller.setName("constant_excitation")
    muscles = model.getMuscles()
    for i in range(muscles.getSize()):
        controller.addActuator(muscles.get(i))
        controller.prescribeControlForActuator(muscles.get(i).getName(),
                                               opensim.Constant(a.excitation))
    model.addController(controller)
    state = model.initSystem()
    for i in range(muscles.getSize()):
        muscles.get(i).setActivation(state, a.excitation)
    model.equilibrateMuscles(state)
    setup = time.perf_counter() - t0

    times = []
    cpu = []
    steps = 0
    final = None
    for _ in range(a.repeats):
        s = opensim.State(state)
        s.setTime(0.0)
        manager = opensim.Manager(model)
        manager.setIntegratorAccuracy(a.accuracy)
        manager.initialize(s)
        start, start_cpu = time.perf_counter(), time.process_time()
        final = manager.integrate(a.duration)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
        # The Manager records the state after every integrator step (and the initial one).
        steps = manager.getStatesTable().getNumRows() - 1
    model.realizePosition(state)
    model.realizePosition(final)
    pelvis = model.getBodySet().get("pelvis") if model.getBodySet().contains("pelvis") else None
    drop = None
    if pelvis is not None:
        drop = (pelvis.getPositionInGround(final).get(1)
                - pelvis.getPositionInGround(state).get(1))
    print(json.dumps({
        "opensim": opensim.GetVersion(),
        "muscles": muscles.getSize(),
        "coordinates": model.getNumCoordinates(),
        "duration": a.duration,
        "final_time": final.getTime(),
        "accuracy": a.accuracy,
        "excitation": a.excitation,
        "steps": steps,
        "seconds": min(times),
        "all_seconds": times,
        "cpu_seconds": min(cpu),
        "setup_seconds": setup,
        "pelvis_height_change": drop,
    }))
    if abs(final.getTime() - a.duration) > 1e-9:
        sys.exit(f"integration stopped at t = {final.getTime()}")


if __name__ == "__main__":
    main()
