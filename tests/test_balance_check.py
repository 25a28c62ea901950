"""The default's wall momentum balance checked against the particles (issue 22 items 1 and 2).

Each row of issue 22's table that is about the balance, rebuilt on the exact steady channel (63 Pa at
both walls, MPS lattice, resolution 20), case without a reference flow (as real output comes): the
mistaken input first. Before the check the default gave 51.45 Pa (sign flipped), 68.78 Pa (doubled),
57.2 Pa (gravity across the walls), 5.82 Pa (kinematic viscosity as dynamic; shear rate 5194 1/s
against 44.6) and 5775 Pa (mm positions and case, SI fluid and body force), every point ok. Now each
gives the exact value within 1 %, or warns with the cause named and no point ok.

Tolerances: the quadratic fallback is exact on the steady parabola to round-off (condition ~50 at 3.6
spacings: 1e-9 relative is far above 50^2 * eps); the 1 % of the issue is the bound for the others.
"""

from __future__ import annotations

import copy
import json
import warnings

import numpy as np
import pytest

import mpsshear
from mpsshear import synthetic
from mpsshear.datamodel import case_of
from mpsshear.estimators import status as st

TAU = 63.0  # rho g H / 2 = 1260 * 0.5 * 0.1 Pa


def _channel():
    ds = synthetic.poiseuille_channel(20)
    case = case_of(ds)
    case["reference"] = None
    case["body_force"] = [0.5, 0.0]
    return ds, case


def _run(ds, case, **kw):
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(ds, case=case, **kw)
    return res, [str(w.message) for w in said if "balance" in str(w.message)]


def test_right_balance_is_consistent_and_silent():
    ds, case = _channel()
    res, said = _run(ds, case)
    assert not said
    assert (res["status"].values == st.OK).all()
    np.testing.assert_allclose(np.abs(res["wall_shear_stress"].values), TAU, rtol=1e-9)
    src = json.loads(res.attrs["balance_sources"])
    assert all(s["check"].startswith("consistent with the particles") for s in src.values())


@pytest.mark.parametrize("row,body_force,named", [
    ("sign flipped", [-0.5, 0.0], "its sign is flipped"),
    ("doubled", [1.0, 0.0], "2 times the measured"),
    ("gravity across the walls", [0.0, -0.5], "declares none along the wall"),
])
def test_wrong_body_force_is_caught_and_named(row, body_force, named):
    ds, case = _channel()
    case["body_force"] = body_force
    res, said = _run(ds, case)
    # the plain fit: exact (it was 51.45 / 68.78 / 57.2 Pa)
    np.testing.assert_allclose(np.abs(res["wall_shear_stress"].values), TAU, rtol=1e-9)
    assert (res["status"].values == st.BALANCE_UNKNOWN).all()
    assert len(said) == 2 and all(named in s and "the particles show 0.5 m/s^2" in s.replace("-0.5", "0.5")
                                  for s in said), said
    src = json.loads(res.attrs["balance_sources"])
    assert all(s["check"].startswith("contradicted by the particles") for s in src.values())


def test_kinematic_viscosity_given_as_dynamic_is_named():
    ds, case = _channel()
    case["fluid"]["viscosity"] = case["fluid"]["viscosity"] / case["fluid"]["density"]
    res, said = _run(ds, case)
    # the shear rate is the particles' again (it was 5194 1/s against 44.6), the stress cannot be right:
    # every point flagged and the cause named with the ratio the density
    rate = 2 * TAU / 0.2 / 1.412 * 0.1  # rho g H / (2 mu) [1/s]
    np.testing.assert_allclose(np.abs(res["shear_rate"].values), rate, rtol=1e-9)
    assert not (res["status"].values == st.OK).any()
    assert len(said) == 2 and all("viscosity looks kinematic" in s and "density 1260" in s for s in said), said


def test_mm_geometry_with_si_terms_is_named():
    ds, _ = _channel()
    mm = synthetic.transform_scene(ds, length_scale=1000.0)  # positions, spacing, planes in mm; velocities m/s
    case = case_of(mm)
    case["reference"] = None
    case["fluid"] = case_of(ds)["fluid"]
    case["body_force"] = [0.5, 0.0]
    res, said = _run(mm, case)
    # it was 5775 Pa, ok; the unit mismatch alone gives 0.063 Pa, which is what the plain fit returns, flagged
    np.testing.assert_allclose(np.abs(res["wall_shear_stress"].values), TAU / 1000, rtol=1e-9)
    assert not (res["status"].values == st.OK).any()
    assert len(said) == 2 and all("lengths look like" in s and "mm with velocities in m/s" in s for s in said), said


def test_check_does_not_fire_on_developing_flows():
    """The start-up channel at res 20, t = 0.5 and 1 s, lattice and jittered: the free fit's curvature
    carries the developing profile's truncation, which the two-radius extrapolation takes out (measured
    effect 0.5 % / 0.03 %, against the 3 % threshold): compatible's number, every point ok."""
    for t in (0.5, 1.0):
        for layout, jitter in (("lattice", 0.0), ("jittered", 0.2)):
            ds = synthetic.poiseuille_channel(20, t=t, layout=layout, jitter=jitter, seed=3)
            res, said = _run(ds, None)
            assert not said, (t, layout, said)
            assert (res["status"].values == st.OK).all()
    # thinner layers (t = 0.25 s; accel 10 m/s^2 at t = 0.1 s): the check's own cubic term is 0.47 / 0.67 of
    # its slope term, beyond its extrapolation; not checked, said, compatible's number kept (quadratic is far
    # worse there)
    for ds in (synthetic.poiseuille_channel(20, t=0.25), synthetic.poiseuille_channel(20, accel=10.0, t=0.1)):
        res, said = _run(ds, None)
        assert not said
        assert not (res["status"].values == st.BALANCE_UNKNOWN).any()
        assert all(s["check"].startswith("not checked: the profile varies within the check's stencil")
                   for s in json.loads(res.attrs["balance_sources"]).values())


def test_pressure_field_jump_is_contradicted_point_by_point():
    """The pressure-driven start-up channel, its linear pressure fitted across the periodic seam: the
    walls near the seam see the jump (a wrong tangential gradient there), the others are right. The
    check flags those points alone (quadratic there, balance_unknown), the rest keeps compatible's
    number within 0.5 %."""
    ds = synthetic.poiseuille_channel(20, t=1.0, strip_length=0.8, layout="jittered", jitter=0.1, seed=4)
    case = case_of(ds)
    rho, a = case["fluid"]["density"], case["reference"]["accel"]
    case["body_force"] = [0.0, 0.0]
    x = ds["position"].values[0][:, 0]
    ds["pressure"] = (("time", "particle"), (1e4 - rho * a * x)[None])
    res, said = _run(ds, case, pressure_gradient="field")
    status = res["status"].values[0]
    sel = res["body"].values[0] == "bottom"
    pos = res["position"].values[0][sel][:, 0]
    seam = (pos < 0.1) | (pos > 0.7)
    assert (status[sel][~seam] == st.OK).all()
    assert (status[sel][seam] == st.BALANCE_UNKNOWN).any()
    assert any("points the wall momentum balance is contradicted" in s for s in said)
    from mpsshear import analytic

    exact = analytic.wall_shear_stress(case_of(ds), "bottom", 1.0)
    err = res["wall_shear_stress"].values[0][sel][~seam] / exact - 1
    assert np.abs(err).max() <= 0.005


def test_a_developing_layer_is_not_claimed_as_a_contradiction(tmp_path):
    """The demo's Taylor-Couette start-up (solver, resolution 15, omega = 5, t = 0.1 s): the layer's truncation
    showed as a contradicted balance (effect 5.4 %, cubic term 0.13 of the slope) and the wall fell back to
    quadratic with every point flagged; a wrong term shows in a steady profile, so the claim waits: said not
    checked, the points ok."""
    import reference_solver as rs
    from mpsshear.io import list_snapshots, read_snapshot

    out = rs.run_scene("taylor_couette", resolution=15, params={"omega": 5.0}, t_end=0.1, dt_out=0.1,
                       out_dir=tmp_path / "tc", progress=False)
    ref = [r for r in list_snapshots(out) if abs(r.time - 0.1) < 1e-9][0]
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(read_snapshot(ref))
    assert not [w for w in said if "contradicted by the particles" in str(w.message)]
    check = json.loads(res.attrs["balance_sources"])["inner"]["check"]
    assert check.startswith("not checked: the profile is still developing"), check
    inner = res["body"].values[0] == "inner"
    assert not (res["status"].values[0][inner] == st.BALANCE_UNKNOWN).any()
