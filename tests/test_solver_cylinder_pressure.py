"""The reference solver's pressure and near-wall velocity round a body in Stokes flow (issue 20),
against the finite-element reference of the same built cell: cylinder_array at a/l0 = 5, Stokes
(Re 0.1), the scene's defaults, the default end time (8 time constants, 10 snapshots).

Before the scene's scheme defaults (density_positions, laplacian=consistent) the mixed source's
density term, gamma rho l0^2/dt^2 (n - n0)/n0 at a diffusion-limited step, was a pressure of the
order of the Stokes flow's own: the wall ring's pressure (mean removed) was 0.099 of the FEM's max
off in L2 per snapshot (0.079 on the mean of the last third; 0.19-0.47 at a/l0 = 10), the
near-wall velocity 5.0 % RMS off. Measured with them: 0.030 per snapshot and 0.032 near the wall
(docs/cylinder_array.md). Bounds: 0.05 (the measured 0.030, 3 % of the max, is the layout's own
error at 5 spacings per radius; the bound leaves 2 % for the last-digit changes of a re-run and the
coarse FEM, itself within 1e-3) and 0.04 near the wall (measured 0.031-0.032; the old scheme's
0.050-0.055 lie above). The wall ring's pressure force is checked against the FEM's to 4 %
(measured +1.5 %, per-step spread 0.5 %; the old scheme's per-step spread was 7.3 %).
"""

import json
import math

import numpy as np
import pytest

pytest.importorskip("skfem")

import reference_solver as rs  # noqa: E402
from mpsshear.io import list_snapshots, read_snapshot  # noqa: E402
from mpsshear.references.cylinder_array import solve  # noqa: E402


@pytest.fixture(scope="module")
def stokes_run(tmp_path_factory):
    out = rs.run_scene("cylinder_array", resolution=5, out_dir=tmp_path_factory.mktemp("cyl") / "run", progress=False)
    case = json.loads((out / "case.json").read_text())
    snaps = [read_snapshot(s) for s in list_snapshots(out)]
    return case, snaps[len(snaps) * 2 // 3:]


def _cell(case):
    cyl = case["walls"][0]["surface"]["cylinder"]
    L = case["periodic"]["x"][1] - case["periodic"]["x"][0]
    H = case["periodic"]["y"][1] - case["periodic"]["y"][0]
    return np.asarray(cyl["center"][:2]), cyl["radius"], L, H


def test_wall_pressure_round_the_cylinder_follows_the_fem_in_stokes_flow(stokes_run):
    case, last = stokes_run
    centre, a, L, H = _cell(case)
    ds = last[0]
    ring = ds["kind"].values[0] == 1
    d = ds["position"].values[0][ring, :2] - centre
    fem = solve(radius=a, length=L, height=H, accel=case["body_force"][0], density=case["fluid"]["density"],
                viscosity=case["fluid"]["viscosity"], n_theta=64, n_radial=16, probe=d * (1 + 1e-6))
    pf = fem.probed["pressure"] - fem.probed["pressure"].mean()
    scale = np.abs(pf).max()
    errors = []
    for snap in last:  # the wall ring does not move: the same particles at the same points
        p = snap["pressure"].values[0][ring]
        errors.append(math.sqrt(np.mean((p - p.mean() - pf) ** 2)) / scale)
    assert max(errors) <= 0.05, errors
    theta = np.arctan2(d[:, 1], d[:, 0])
    ds_len = 2 * math.pi * a / ring.sum()
    force = lambda p: -np.sum(p * np.cos(theta)) * ds_len  # noqa: E731  pressure force along x [N/m]
    mean_p = np.mean([s["pressure"].values[0][ring] for s in last], axis=0)
    assert force(mean_p) == pytest.approx(force(fem.probed["pressure"]), rel=0.04)


def test_near_wall_velocity_follows_the_fem_in_stokes_flow(stokes_run):
    case, last = stokes_run
    centre, a, L, H = _cell(case)
    ds = last[-1]
    d = ds["position"].values[0][:, :2] - centre
    d -= np.round(d / [L, H]) * [L, H]
    r = np.hypot(d[:, 0], d[:, 1])
    near = (ds["kind"].values[0] == 0) & (r - a < 2 * case["spacing"])
    fem = solve(radius=a, length=L, height=H, accel=case["body_force"][0], density=case["fluid"]["density"],
                viscosity=case["fluid"]["viscosity"], n_theta=64, n_radial=16, probe=d[near])
    u, uf = ds["velocity"].values[0][near, :2], fem.probed["velocity"]
    err = math.sqrt(np.mean(np.sum((u - uf) ** 2, axis=1)) / np.mean(np.sum(uf ** 2, axis=1)))
    assert err <= 0.04
