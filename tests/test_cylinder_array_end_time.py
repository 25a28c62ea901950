"""The cylinder_array scene's default end time (issue 20 item 1: steady to 0.5 %), against the
finite-element Stokes start-up from rest (:mod:`mpsshear.references.startup`).

The scene's tables (reference_solver.cylinder_array.STEADY_TAUS, CHANNEL_STEADY) were measured on
the 64x16 O-grid with 1500-3000 steps; here the 32x8 grid and a few hundred steps, a second measurement
of the same number: the time to 0.5 % moves by 0.001 of its unit between the meshes and
is read to one step, so the bound is two steps. The cylinder-free channel's entry is the series
solution's ``ln(96 / (pi^4 0.005))``.
"""

import math

import pytest

pytest.importorskip("skfem")

from mpsshear.references.startup import settle_time, startup  # noqa: E402
from reference_solver import cylinder_array as ca  # noqa: E402
from reference_solver.scenes import SCENES, default_times  # noqa: E402

PYSPH = {**ca.CYLINDER_ARRAY_SPEC["params"], "channel": True, "accel": 2.5e-4, "density": 1000.0, "viscosity": 0.1}


def test_pysph_channel_steady_time_against_the_fem_start_up():
    g = ca._geometry(10, PYSPH)
    tau = ca.cylinder_tau(PYSPH, g)  # H^2 / (pi^2 nu) = 6.48 s
    assert tau == pytest.approx(0.08 ** 2 / (math.pi ** 2 * 1e-4), rel=1e-12)
    steps, horizon = 300, 1.5 * tau
    t, U, steady = startup(radius=g["a"], length=g["L"], height=g["H"], accel=2.5e-4, density=1000.0, viscosity=0.1,
                           channel=True, t_end=horizon, steps=steps, n_theta=32, n_radial=8)
    measured = settle_time(t, U, steady, 5e-3)
    assert measured == pytest.approx(ca.steady_time(PYSPH, g), abs=2 * horizon / steps)
    # the default end time: the 0.5 % time times the margin, the last third steady to 0.5 %
    t_end, _ = default_times("cylinder_array", 10, PYSPH)
    assert t_end == pytest.approx(ca.T_END_MARGIN * measured, abs=2 * ca.T_END_MARGIN * horizon / steps + 0.005 * t_end)
    assert measured <= 2 / 3 * t_end + 2 * horizon / steps  # steady to 0.5 % over the last third
    assert t_end < 8 * tau / 7  # the old default, 8 tau, was 8x too long


def test_array_steady_time_against_the_fem_start_up():
    c = 0.2
    L = math.sqrt(math.pi / c)  # a = 1, rho = mu = g = 1
    p = {**ca.CYLINDER_ARRAY_SPEC["params"], "density": 1.0, "viscosity": 1.0}
    g = {"L": L, "H": L, "c": c, "channel": False, "a": 1.0}
    tau = ca.cylinder_tau(p, g)
    steps, horizon = 600, 12 * tau
    t, U, steady = startup(radius=1.0, length=L, height=L, accel=1.0, density=1.0, viscosity=1.0,
                           t_end=horizon, steps=steps, n_theta=32, n_radial=8)
    measured = settle_time(t, U, steady, 5e-3)
    assert measured == pytest.approx(ca.steady_time(p, g), abs=2 * horizon / steps)
    # the old default (8 tau) was not steady to 0.5 % over its last third
    assert abs(U[int(round(steps * (2 / 3) * 8 / 12))] / steady - 1) > 0.01
    assert measured > 7.5 * tau


def test_cylinder_free_channel_entry_is_the_series_solution():
    # U(t)/U = 1 - sum_odd 96 / (pi^4 n^4) exp(-n^2 t / tau): the first term alone below 0.5 % from
    # ln(96 / (pi^4 0.005)) tau on (the others are below 1e-8 there)
    for row in ca.CHANNEL_STEADY.values():
        assert row[0.0] == pytest.approx(math.log(96 / (math.pi ** 4 * 0.005)), abs=5e-4)


def test_default_array_end_time_holds_the_table_and_margin():
    p = dict(ca.CYLINDER_ARRAY_SPEC["params"])
    assert SCENES["cylinder_array"]["t_end"] is None
    for resolution in (5, 10, 20):
        g = ca._geometry(resolution, p)
        t_end, dt_out = default_times("cylinder_array", resolution, p)
        steady = ca.steady_time(p, g) / ca.cylinder_tau(p, g)
        # c = 0.196 (a/l0 5, 10) or 0.201 (20): next to the c = 0.2 entry, on the lines to its neighbours
        assert abs(steady - 7.93) < abs(g["c"] - 0.2) * (8.67 - 7.04) / 0.1 + 1e-9
        assert t_end == pytest.approx(ca.T_END_MARGIN * ca.steady_time(p, g), rel=5e-3)  # 3 significant digits
        assert dt_out == pytest.approx(t_end / 10)
