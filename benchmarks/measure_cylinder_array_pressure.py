"""Issue 20: the reference solver's pressure and near-wall velocity round the cylinder, step by step,
against the finite-element reference of the same built cell (the hypotheses table of
docs/cylinder_array.md, "What was wrong").

Drives ``Simulation`` as ``run_scene`` does (ten output intervals, steps of equal length within
each) and, over every step of the last third: the time mean of the wall ring's pressure and of the
first fluid ring's (the particles that start on it, compared at their initial points), each with
its mean removed, as L2 over the ring / the FEM's max there; the wall ring's pressure force
``-sum p n_x ds`` against the FEM's on the same points, and its spread from step to step; the
superficial velocity against the FEM's; every 10th step the RMS of |u - u_FEM| over the fluid
within 2 spacings of the circle over the RMS |u_FEM| there (FEM interpolated from a polar grid),
with its tangential and normal parts.

Run: ``.venv/bin/python benchmarks/measure_cylinder_array_pressure.py A_OVER_L0 RE [K=V ...]``
(e.g. ``10 0.1 density_positions=false laplacian=mps``, the scheme before issue 20). The end
time is the scene's default (8 time constants).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.interpolate import RegularGridInterpolator  # noqa: E402

from mpsshear.references.cylinder_array import reference, solve  # noqa: E402
from reference_solver import cylinder_array as ca  # noqa: E402
from reference_solver.run import split_params  # noqa: E402
from reference_solver.scenes import BUILDERS  # noqa: E402
from reference_solver.solver import Simulation  # noqa: E402


def l2(p: np.ndarray, pf: np.ndarray) -> float:
    """L2 of (p - mean) - (pf - mean) over the points, over max |pf - mean|."""
    e = (p - p.mean()) - (pf - pf.mean())
    return math.sqrt(float(np.mean(e ** 2))) / float(np.max(np.abs(pf - pf.mean())))


def main(argv: list[str]) -> None:
    res, re_ = float(argv[0]), float(argv[1])
    params = {"reynolds": re_}
    for kv in argv[2:]:
        k, v = kv.split("=", 1)
        params[k] = v
    scene_p, scheme = split_params("cylinder_array", params)
    scene = BUILDERS["cylinder_array"](res, scene_p, scheme["re_factor"])
    sim = Simulation(scene, scheme)
    g = ca._geometry(res, scene_p)
    tau = ca.cylinder_tau(scene_p, g)
    t_end = ca.T_END_TAUS * tau
    a, L, H, l0 = g["a"], g["L"], g["H"], g["l0"]
    centre = np.array([L / 2, H / 2])
    fem_params = dict(radius=a, length=L, height=H, accel=float(scene.accel[0]), density=scene.density,
                      viscosity=scene.viscosity, inertia=re_ > 0.1, n_theta=128, n_radial=32)
    ref = reference(**fem_params)
    d0 = scene.pos - centre
    r0 = np.linalg.norm(d0, axis=1)
    wall = np.flatnonzero((scene.kind == 1) & (np.abs(r0 - a) < 1e-9 * a))
    ring1 = np.flatnonzero((scene.kind == 0) & (np.abs(r0 - a - l0) < 1e-9 * a))
    probed = solve(**fem_params, probe=np.concatenate([d0[wall] * (1 + 1e-6), d0[ring1]])).probed["pressure"]
    pf_w, pf_1 = probed[:len(wall)], probed[len(wall):]
    nx = np.cos(np.arctan2(d0[wall, 1], d0[wall, 0]))
    ds = 2 * math.pi * a / len(wall)
    rg = a + np.linspace(1e-6 * a, 3.2 * l0, 17)
    tg = np.linspace(-np.pi, np.pi, 721)
    RG, TG = np.meshgrid(rg, tg, indexing="ij")
    grid = np.stack([(RG * np.cos(TG)).ravel(), (RG * np.sin(TG)).ravel()], axis=1)
    u_grid = solve(**fem_params, probe=grid).probed["velocity"].reshape(len(rg), len(tg), 2)
    interp = RegularGridInterpolator((rg, tg), u_grid)
    fluid = scene.kind == 0
    phi = 1 - math.pi * a * a / (L * H)
    hist_w, hist_1, speeds, near = [], [], [], []
    t0 = time.process_time()
    for k in range(1, 11):
        t_out = t_end * k / 10
        while sim.t < t_out - 1e-12:
            remaining = t_out - sim.t
            sim.step(remaining / max(1, math.ceil(remaining / sim.time_step() - 1e-9)))
            reason = sim.check()
            if reason:
                sys.exit(f"blow-up at t = {sim.t:.4g} s: {reason}")
            if sim.t <= t_end * 2 / 3:
                continue
            hist_w.append(sim.pressure[wall].copy())
            hist_1.append(sim.pressure[ring1].copy())
            speeds.append(phi * sim.vel[fluid, 0].mean())
            if sim.steps % 10 == 0:
                d = sim.pos - centre
                d -= np.round(d / [L, H]) * [L, H]
                r, th = np.hypot(d[:, 0], d[:, 1]), np.arctan2(d[:, 1], d[:, 0])
                sel = fluid & (r - a < 2 * l0)
                du = sim.vel[sel] - interp(np.stack([r[sel], th[sel]], axis=1))
                scale = math.sqrt(float(np.mean(np.sum(interp(np.stack([r[sel], th[sel]], axis=1)) ** 2, axis=1))))
                dt_ = -du[:, 0] * np.sin(th[sel]) + du[:, 1] * np.cos(th[sel])
                dn = du[:, 0] * np.cos(th[sel]) + du[:, 1] * np.sin(th[sel])
                near.append((math.sqrt(float(np.mean(np.sum(du ** 2, axis=1)))) / scale,
                             math.sqrt(float(np.mean(dt_ ** 2))) / scale, math.sqrt(float(np.mean(dn ** 2))) / scale))
    cpu = time.process_time() - t0
    hist_w, hist_1 = np.array(hist_w), np.array(hist_1)
    force = -(hist_w * nx).sum(axis=1) * ds
    f_fem = -float(np.sum(pf_w * nx)) * ds
    nr = np.mean(near, axis=0)
    print(f"a/l0 = {res:g}, Re = {ref.reynolds:.3g}, options {argv[2:] or 'scene defaults'}: {sim.steps} steps, "
          f"{sim.remeshes} remeshes, CPU {cpu:.1f} s")
    print(f"  U {np.mean(speeds) / ref.superficial_velocity - 1:+.2%}; time-mean p L2/max: wall ring {l2(hist_w.mean(0), pf_w):.3f}, "
          f"ring 1 {l2(hist_1.mean(0), pf_1):.3f}; F_p(wall ring) {force.mean() / f_fem - 1:+.1%} of the FEM's, "
          f"step-to-step std {np.std(force) / f_fem:.1%}")
    print(f"  near-wall velocity RMS error {nr[0]:.3f} (tangential {nr[1]:.3f}, normal {nr[2]:.3f})")


if __name__ == "__main__":
    main(sys.argv[1:])
