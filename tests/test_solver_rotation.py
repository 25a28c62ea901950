"""Taylor-Couette accuracy of the reference solver's default scheme (issue 12), behind ``-m slow``.

The default scheme now holds the rotation options of reference_solver/gradient.py (the pressure
gradient on the step's start geometry, the min-form repulsion about the local linear pressure,
the corrected divergence) and remeshes when the disorder std(n/n0) passes 0.4 %
(reference_solver/remesh.py), against the start-up solution; relative L2 error of the fluid
velocity vectors. Measured figures are in reference_solver/README.md, sections "Rotation: the
pressure gradient" and "Remeshing".
"""

import json

import numpy as np
import pytest

import reference_solver as rs

mpsshear = pytest.importorskip("mpsshear")
from mpsshear import analytic  # noqa: E402

pytestmark = pytest.mark.slow

#: the scheme before (issue 12's rotation options off, no remeshing), for the side-by-side easy cases
PREVIOUS = {"gradient_at_start": False, "residual_min": False, "repulsion": 1.0, "corrective_divergence": False,
            "remesh_disorder": 0.0}

# bounds: issue 12's, and measured figures (2026-12-24, measure_late.py, snapshots every 0.1 s) with a margin
OMEGA50_BOUND = 0.015  # issue 12's 1.5 % at every snapshot; measured 0.41-0.65 % (the scheme before: 5.9 % at 1 s)
SPREAD_BOUND = 0.0065  # m/s; the rotation options alone measured max |u_theta - exact| 0.0057 (issue 11: 0.007)
OMEGA5_BOUND = 0.005  # issue 12's 0.5 % at t = 1 s; measured 0.47 % (no remesh needed: disorder <= 0.36 %)


def history(out):
    """Per snapshot after the first: (t [s], relative L2 velocity error, std of n/n_init over the fluid)."""
    ds = mpsshear.open_series(out)
    case = json.loads(ds.attrs["case"])
    n_init = ds.number_density.values[0][ds.kind.values[0] == 0]
    rows = []
    for k in range(1, ds.sizes["time"]):
        t = float(ds.time.values[k])
        fluid = ds.kind.values[k] == 0
        x, v = ds.position.values[k][fluid], ds.velocity.values[k][fluid]
        exact = analytic.velocity(case, x, t)
        rows.append((t, float(np.linalg.norm(v - exact) / np.linalg.norm(exact)), float(np.std(ds.number_density.values[k][fluid] / n_init))))
    return rows


def outer_ring_spread(out, t, resolution):
    """(min, max, exact mean) of u_theta [m/s] of the fluid 0.5-2.5 ring gaps from the outer cylinder at time ``t``."""
    ds = mpsshear.open_series(out)
    case = json.loads(ds.attrs["case"])
    k = int(np.argmin(np.abs(ds.time.values - t)))
    fluid = ds.kind.values[k] == 0
    x, v = ds.position.values[k][fluid], ds.velocity.values[k][fluid]
    r = np.linalg.norm(x, axis=1)
    e_theta = np.stack([-x[:, 1], x[:, 0]], 1) / r[:, None]
    ut, exact = (v * e_theta).sum(1), (analytic.velocity(case, x, float(ds.time.values[k])) * e_theta).sum(1)
    gaps = (0.125 - r) / (0.075 / round(resolution))
    sel = (gaps > 0.5) & (gaps <= 2.5)
    return float(ut[sel].min()), float(ut[sel].max()), float(exact[sel].mean())


@pytest.fixture(scope="module")
def omega50(tmp_path_factory):
    """Taylor-Couette omega = 50 rad/s, resolution 40 (13,194 particles, about 6,700 steps) to t = 1 s."""
    out = tmp_path_factory.mktemp("tc50") / "run"
    return rs.run_scene("taylor_couette", resolution=40, params={"omega": 50.0}, t_end=1.0, dt_out=0.25,
                        out_dir=out, progress=False)


def test_omega50_resolution40_error_and_disorder_stay_bounded_to_1s(omega50):
    rows = history(omega50)
    assert [round(t, 6) for t, _, _ in rows] == [0.25, 0.5, 0.75, 1.0]
    errors = [e for _, e, _ in rows]
    assert max(errors) <= OMEGA50_BOUND, errors
    assert max(d for _, _, d in rows) < 0.01


def test_omega50_outer_ring_is_nearly_axisymmetric_at_quarter_second(omega50):
    lo, hi, exact = outer_ring_spread(omega50, 0.25, 40)
    assert 0 < exact < 0.004
    assert lo > exact - SPREAD_BOUND and hi < exact + SPREAD_BOUND, (lo, hi, exact)


def test_omega5_resolution40_error_at_1s(tmp_path):
    out = rs.run_scene("taylor_couette", resolution=40, params={"omega": 5.0}, t_end=1.0, dt_out=0.5,
                       out_dir=tmp_path / "tc5", progress=False)
    assert history(out)[-1][1] <= OMEGA5_BOUND


def test_easy_cases_no_worse_than_the_scheme_before(tmp_path):
    """Poiseuille a = 0.5 (resolution 20, t = 1 s) and Taylor-Couette omega = 5 (resolution 15,
    t = 0.5 s), each run with the default and with the scheme before, side by side: measured
    0.17 / 0.73 % against 0.60 / 1.18 %."""
    for scene, res, params, t_end in (("poiseuille", 20, {"accel": 0.5}, 1.0), ("taylor_couette", 15, {"omega": 5.0}, 0.5)):
        now = rs.run_scene(scene, resolution=res, params=params, t_end=t_end, dt_out=t_end / 2,
                           out_dir=tmp_path / f"{scene}_now", progress=False)
        before = rs.run_scene(scene, resolution=res, params={**params, **PREVIOUS}, t_end=t_end, dt_out=t_end / 2,
                              out_dir=tmp_path / f"{scene}_before", progress=False)
        assert history(now)[-1][1] <= history(before)[-1][1], scene
