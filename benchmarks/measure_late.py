"""Issue 12: the reference solver's error history on one case, with the diagnostics that showed
why the hard channel cases degrade at late times (reference_solver/README.md, "Late times").

Per snapshot: relative L2 velocity error against the start-up solution, disorder std(n/n0);
for channels also the error of the row-mean profile, the rms transverse velocity and the rms
distance of the particles from their lattice rows (both relative: to the exact centre speed and
to l0), and the first fluid row's mean speed against exact. Drives ``Simulation`` directly (no
files), landing on the snapshot times in equal steps as ``run_scene`` does.

Run: ``.venv/bin/python benchmarks/measure_late.py poiseuille 20 4 0.25 '{"accel": 5}'``
(scene, resolution, t_end [s], dt_out [s], parameters and scheme options as JSON).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from mpsshear import analytic  # noqa: E402

from reference_solver.run import split_params  # noqa: E402
from reference_solver.scenes import BUILDERS  # noqa: E402
from reference_solver.solver import Simulation  # noqa: E402


def channel_diagnostics(sim: Simulation, case: dict, x: np.ndarray, v: np.ndarray, exact: np.ndarray) -> str:
    l0 = sim.l0
    row = np.rint(x[:, 1] / l0).astype(int)
    rows, inverse = np.unique(row, return_inverse=True)
    mean_u = np.bincount(inverse, v[:, 0]) / np.bincount(inverse)
    exact_row = analytic.velocity(case, np.c_[np.zeros(len(rows)), rows * l0], sim.t)[:, 0]
    profile = np.linalg.norm(mean_u - exact_row) / np.linalg.norm(exact_row)
    umax = np.abs(exact[:, 0]).max()
    vy = np.sqrt(np.mean(v[:, 1] ** 2)) / umax
    ydev = np.sqrt(np.mean((x[:, 1] - row * l0) ** 2)) / l0
    return (f", profile {100 * profile:6.2f} %, v_y rms {100 * vy:5.2f} % of u_max, rows {ydev:5.3f} l0, "
            f"first row {mean_u[0] / exact_row[0]:5.3f} x exact")


def main() -> None:
    scene, res, t_end, dt_out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    params = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
    scene_p, scheme = split_params(scene, params)
    built = BUILDERS[scene](res, scene_p, scheme["re_factor"])
    sim = Simulation(built, scheme)
    fluid = sim.fluid
    c0, k, worst = time.process_time(), 1, 0.0
    print(f"{scene} resolution {res:g} {params}: {sim.N} particles, {int(fluid.sum())} fluid", flush=True)
    while sim.t < t_end - 1e-9 * dt_out:
        target = min(float(f"{k * dt_out:.12g}"), t_end)
        remaining = target - sim.t
        sim.step(remaining / max(1, math.ceil(remaining / sim.time_step() - 1e-9)))
        if target - sim.t < 1e-9 * dt_out:
            sim.t = target
        reason = sim.check()
        if reason:
            print(f"  blow-up at t = {sim.t:.4g} s: {reason}")
            break
        if sim.t < target - 1e-9 * dt_out:
            continue
        k += 1
        x, v = sim.pos[fluid], sim.vel[fluid]
        exact = analytic.velocity(built.case, x, sim.t)
        err = float(np.linalg.norm(v - exact) / np.linalg.norm(exact))
        worst = max(worst, err)
        extra = channel_diagnostics(sim, built.case, x, v, exact) if scene != "taylor_couette" else ""
        print(f"  t {sim.t:6.3f} s, {sim.steps:7d} steps: error {100 * err:6.2f} %, disorder {100 * sim.disorder():5.2f} %"
              f"{extra}; {time.process_time() - c0:6.1f} s CPU", flush=True)
    print(f"worst error {100 * worst:.2f} %, {sim.steps} steps, {sim.remeshes} remeshes, {time.process_time() - c0:.1f} s CPU")


if __name__ == "__main__":
    main()
