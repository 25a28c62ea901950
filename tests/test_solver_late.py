"""Issue 12, Poiseuille side: the reference solver on the paper's hardest channel cases to late
times, against the start-up solution at every snapshot (PHYSICS.md section 3), default scheme.

Acceptance: resolution 20, a = 5 and 10 m/s^2, to t = 8 s: velocity L2 error <= 3 % at every
snapshot and a bounded disorder; resolution 40, a = 10, to t = 4 s: <= 2 %; the easy case
(a = 0.5, resolution 20, t = 1 s) no worse than before.

The default scheme holds them since it remeshes (reference_solver/remesh.py: the fluid put
back on its initial layout whenever the disorder std(n/n0) passes 0.4 %) with the rotation
options of gradient.py. Measured 2026-12-24 (``benchmarks/measure_late.py``, same steps as
``run_scene``, snapshots every 0.5 s): a = 5 worst 0.92 % (287 remeshes in 52,732 steps),
a = 10 worst 1.10 % (564 in 105,805), resolution 40 a = 10 worst 0.95 % (104 in 68,037);
disorder at most 0.33 %. The scheme before (no remeshing) broke up next to the walls at
t = 3-3.5 s (a = 5) and ended at 38.5 / 47.4 % (a = 5 / 10) and 24.0 % (resolution 40 at 4 s).
"""

import json

import numpy as np
import pytest

import reference_solver as rs

mpsshear = pytest.importorskip("mpsshear")
from mpsshear import analytic  # noqa: E402

def history(out):
    """(times, relative L2 velocity errors, disorders std(n/n0)) over every snapshot after t = 0."""
    ds = mpsshear.open_series(out)
    case = json.loads(ds.attrs["case"])
    times, errors, disorder = [], [], []
    n_init = ds.number_density.values[0]
    for k in range(1, ds.sizes["time"]):
        fluid = ds.kind.values[k] == 0
        t = float(ds.time.values[k])
        x, v = ds.position.values[k][fluid], ds.velocity.values[k][fluid]
        exact = analytic.velocity(case, x, t)
        times.append(t)
        errors.append(float(np.linalg.norm(v - exact) / np.linalg.norm(exact)))
        disorder.append(float(np.std(ds.number_density.values[k][fluid] / n_init[fluid])))
    return np.array(times), np.array(errors), np.array(disorder)


def check_late(tmp_path, resolution, accel, t_end, tolerance):
    out = rs.run_scene("poiseuille", resolution=resolution, params={"accel": accel}, t_end=t_end, dt_out=0.5,
                       out_dir=tmp_path / "p", progress=False)
    t, err, dis = history(out)
    assert t[-1] == pytest.approx(t_end)
    worst = int(np.argmax(err))
    assert err.max() <= tolerance, f"velocity error {100 * err[worst]:.2f} % at t = {t[worst]:g} s (tolerance {100 * tolerance:g} %)"
    assert dis.max() < 0.01, f"disorder std(n/n0) {100 * dis.max():.2f} %"


@pytest.mark.slow
@pytest.mark.parametrize("accel", [5.0, 10.0])
def test_poiseuille_resolution_20_to_8s(tmp_path, accel):
    check_late(tmp_path, 20, accel, 8.0, 0.03)


@pytest.mark.slow
def test_poiseuille_resolution_40_a10_to_4s(tmp_path):
    check_late(tmp_path, 40, 10.0, 4.0, 0.02)


def test_easy_case_no_worse(tmp_path):
    """a = 0.5, resolution 20, t = 1 s, snapshots every 0.1 s: measured 0.17 % at t = 1 s and at most
    0.30 % (at t = 0.1 s, where the flow is small), no remesh; the scheme before issue 12's work
    gave 0.60 % (the issue's 0.12 % is an older README figure) and 1.10 % at t = 0.1 s."""
    out = rs.run_scene("poiseuille", resolution=20, params={"accel": 0.5}, t_end=1.0, dt_out=0.1,
                       out_dir=tmp_path / "p", progress=False)
    t, err, dis = history(out)
    assert t[-1] == pytest.approx(1.0)
    assert err[-1] <= 0.0025
    assert err.max() <= 0.006
    assert dis.max() < 0.01
