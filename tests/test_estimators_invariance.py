"""Invariance: rotating or translating the whole scene, or changing units consistently, changes the
result only as physics says (shear rate along the tangent unchanged; scaled by V/L and the stress by
M/(L T^2) under a change of units)."""

import copy
import json

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hs

import mpsshear
from mpsshear import synthetic
from mpsshear.datamodel import case_of


def _base(method):
    # a start-up field (not exactly representable by the fit) in a non-periodic strip
    ds = synthetic.poiseuille_channel(10, t=0.5, layout="jittered", jitter=0.2, strip_length=0.4, seed=3)
    case = case_of(ds)
    case["periodic"] = {}
    case["reference"] = None
    ds.attrs["case"] = json.dumps(case)
    return ds


BASE = {m: _base(m) for m in ("quadratic", "lsq2d")}
REF = {m: mpsshear.wall_shear(BASE[m], method=m) for m in BASE}

common = settings(max_examples=8, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@common
@given(angle=hs.floats(0, 2 * np.pi), dx=hs.floats(-10, 10), dy=hs.floats(-10, 10),
       method=hs.sampled_from(["quadratic", "lsq2d"]))
def test_rigid_transform_of_the_scene(angle, dx, dy, method):
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    moved = synthetic.transform_scene(BASE[method], rotation=rot, translation=[dx, dy])
    res = mpsshear.wall_shear(moved, method=method)
    ref = REF[method]
    np.testing.assert_array_equal(res["particle"].values, ref["particle"].values)
    scale = np.abs(ref["shear_rate"].values).max()
    np.testing.assert_allclose(res["shear_rate"].values, ref["shear_rate"].values, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(res["normal"].values[0], ref["normal"].values[0] @ rot.T, atol=1e-9)
    np.testing.assert_array_equal(res["status"].values, ref["status"].values)


@common
@given(length=hs.floats(1e-3, 1e3), velocity=hs.floats(1e-4, 1e4), mass=hs.floats(1e-3, 1e3))
def test_change_of_units(length, velocity, mass):
    ds = BASE["quadratic"]
    scaled = synthetic.transform_scene(ds, length_scale=length, velocity_scale=velocity, mass_scale=mass)
    res = mpsshear.wall_shear(scaled)
    ref = REF["quadratic"]
    time = length / velocity
    np.testing.assert_allclose(res["shear_rate"].values, ref["shear_rate"].values / time, rtol=1e-9)
    np.testing.assert_allclose(res["wall_shear_stress"].values,
                               ref["wall_shear_stress"].values * mass / (length * time**2), rtol=1e-9)
    np.testing.assert_allclose(res["std_error"].values, ref["std_error"].values / time, rtol=1e-6)
    np.testing.assert_allclose(res["condition"].values, ref["condition"].values, rtol=1e-8)
    np.testing.assert_allclose(res["surface_element"].values, ref["surface_element"].values * length, rtol=1e-9)
