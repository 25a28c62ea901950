"""Stability of the reference solver on the hard cases (issue 4, item 6), behind ``-m slow``.

Poiseuille a = 10 m/s^2 at resolution 40 (about 10^4 steps, ~10 s) and Taylor-Couette
omega = 50 rad/s at resolution 40 (about 6,700 steps of 13,194 particles, ~6 min on a quiet
2-core machine), both to t = 1 s: no blow-up, a bounded particle disorder (the spread of the
number density) and a velocity error against the start-up solution. Measured (2026-12-15, the
scheme before remeshing): Poiseuille error 0.34 %, disorder 0.34 %; Taylor-Couette error 5.9 %
(3.8 % at t = 0.5 s), disorder 1.1 %. With the remeshing default (2026-12-24, snapshots every
0.1 s) Taylor-Couette is 0.41 % at t = 1 s; tests/test_solver_rotation.py asserts issue 12's 1.5 %
on that run, these bounds stay the stability check.
"""

import json

import numpy as np
import pytest

import reference_solver as rs

mpsshear = pytest.importorskip("mpsshear")
from mpsshear import analytic  # noqa: E402

pytestmark = pytest.mark.slow


def measures(out):
    """(relative L2 velocity error, std of n/n0 over the fluid) of the last snapshot."""
    ds = mpsshear.open_series(out)
    case = json.loads(ds.attrs["case"])
    k = ds.sizes["time"] - 1
    fluid = ds.kind.values[k] == 0
    x, v = ds.position.values[k][fluid], ds.velocity.values[k][fluid]
    exact = analytic.velocity(case, x, float(ds.time.values[k]))
    n = ds.number_density.values[k][fluid]
    n_init = ds.number_density.values[0][fluid]
    return float(ds.time.values[k]), float(np.linalg.norm(v - exact) / np.linalg.norm(exact)), float(np.std(n / n_init))


def test_poiseuille_a10_resolution_40_is_stable_to_1s(tmp_path):
    out = rs.run_scene("poiseuille", resolution=40, params={"accel": 10.0}, t_end=1.0, dt_out=0.5, out_dir=tmp_path / "p", progress=False)
    t, error, disorder = measures(out)
    assert t == pytest.approx(1.0)
    assert error < 0.02
    assert disorder < 0.02


def test_taylor_couette_omega50_resolution_40_is_stable_to_1s(tmp_path):
    out = rs.run_scene("taylor_couette", resolution=40, params={"omega": 50.0}, t_end=1.0, dt_out=0.5, out_dir=tmp_path / "tc", progress=False)
    t, error, disorder = measures(out)
    assert t == pytest.approx(1.0)
    assert error < 0.10  # a hard case: bounded, not accurate (measured 5.9 %; 7.1 % before the PPE change)
    assert disorder < 0.03
