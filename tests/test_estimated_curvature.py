"""Undeclared curved 3D walls (issue 18 item 2): the curvature estimated from the wall particles' local
quadric and used as a declared surface would be (true distance to the osculating sphere, the frame at
each sample's foot); where it cannot be estimated, the wall says so (status, result attrs, a warning)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import mpsshear
from mpsshear.datamodel import snapshot_dataset
from mpsshear.estimators import status as st
from mpsshear.estimators.gather import gather
from mpsshear.estimators.scene_flags import wall_curvature
from mpsshear.geometry import osculating_surfaces
from mpsshear.geometry.sphere import sphere_points
from test_sphere import A, L0, _case, _layout, _scene


def test_osculating_surfaces_tell_sphere_cylinder_plane():
    """Exact points on a sphere, a cylinder and a plane: the sphere fit's curvature is 1/a, the cylinder's
    1/R, and only the sphere is sphere-like, only the cylinder cylindrical."""
    h = 0.02
    ball = 0.1 * sphere_points(int(round(2 * np.pi * 0.1 ** 2 / h ** 2)))
    t, z = np.meshgrid(np.arange(0, 2 * np.pi, h / 0.1), np.arange(-0.2, 0.2, h), indexing="ij")
    pipe = np.column_stack([0.1 * np.cos(t.ravel()), 0.1 * np.sin(t.ravel()), z.ravel()])
    g = np.arange(-0.2, 0.2, h)
    plate = np.column_stack([np.repeat(g, len(g)), np.tile(g, len(g)), np.zeros(len(g) ** 2)])
    for pts, normal in ((ball, ball / 0.1), (pipe, np.column_stack([pipe[:, :2] / 0.1, np.zeros(len(pipe))])),
                        (plate, np.tile([0.0, 0.0, 1.0], (len(plate), 1)))):
        out = osculating_surfaces(pts, normal, np.zeros(len(pts), int), 3.5 * h)
        inner = np.abs(pts[:, 2]) < 0.1  # (away from the pipe's and plate's open ends)
        if pts is ball:
            assert out["spherical"].all() and not out["cylindrical"].any()
            np.testing.assert_allclose(out["sphere_curvature"], 10.0, rtol=0.03)
        elif pts is pipe:
            assert out["cylindrical"][inner].all() and not out["spherical"][inner].any()
            np.testing.assert_allclose(out["curvature"][inner], 10.0, rtol=1e-6)
        else:
            np.testing.assert_allclose(out["largest"], 0.0, atol=1e-9)


def test_undeclared_sphere_measured_on_its_osculating_spheres():
    """No surface declared: every facing point gets an osculating sphere (radius within 3 % of a, the
    normals' PCA error), samples are measured to it (the true distance to 0.2 spacings, the flat
    wall's error was above that), no point is flagged no_curvature."""
    scene, pos, vel, kind = _scene(False)
    assert wall_curvature(scene) == {"ball": {"flat": 0, "osculating_cylinder": 0, "osculating_sphere": scene.n_walls,
                                              "unestimated": 0}}
    np.testing.assert_allclose(scene.sphere_radius, A, rtol=0.03)
    assert np.median(np.abs(scene.sphere_radius / A - 1)) < 0.01
    smp = gather(scene, 3 * L0)
    true = np.linalg.norm(scene.fluid_position[smp.fluid], axis=1) - A
    assert np.abs(smp.d - true).max() < 0.2 * L0
    assert np.median(np.abs(smp.d - true)) < 0.02 * L0
    ds = snapshot_dataset(pos, vel, kind, 0.0, case=_case(False))
    res = mpsshear.wall_shear(ds, case=_case(False), method="quadratic")
    assert not (res["status"].values == st.NO_CURVATURE).any()
    assert json.loads(res.attrs["wall_curvature"])["ball"]["osculating_sphere"] == scene.n_walls
    declared = mpsshear.wall_shear(ds, case=_case(True), method="quadratic")
    assert json.loads(declared.attrs["wall_curvature"]) == {"ball": {"declared": "sphere"}}


def test_curvature_not_estimated_is_said():
    """A wall that curves but is neither sphere- nor cylinder-like (a saddle z = (x^2 - y^2) / 2R): its
    points are no_curvature, the result's wall_curvature attr counts them with the reason, and one warning
    line names the wall."""
    h, R = 0.02, 0.15
    g = np.arange(-0.3, 0.3 + h / 2, h)
    x, y = np.meshgrid(g, g, indexing="ij")
    x, y = x.ravel(), y.ravel()
    rows = [np.column_stack([x, y, (x * x - y * y) / (2 * R) - k * h]) for k in range(3)]
    fluid = np.concatenate([np.column_stack([x, y, (x * x - y * y) / (2 * R) + k * h]) for k in range(1, 7)])
    pos = np.concatenate([fluid] + rows)
    kind = np.concatenate([np.zeros(len(fluid)), np.ones(len(x)), np.full(2 * len(x), 2)]).astype(np.int8)
    vel = np.zeros_like(pos)
    vel[: len(fluid), 0] = fluid[:, 2] + 0.3
    case = {"schema": "mpsshear-case/1", "dimension": 3, "fluid": {"viscosity": 1e-3}, "spacing": h,
            "walls": [{"name": "saddle"}]}
    ds = snapshot_dataset(pos, vel, kind, 0.0, case=case)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(ds, case=case, method="quadratic")
    entry = json.loads(res.attrs["wall_curvature"])["saddle"]
    inner = (np.abs(res["position"].values[0, :, :2]) < 0.15).all(axis=1)
    # (the status is the highest soft flag: noise_dominated, from the misfit of the flat profile, may cover it)
    status = res["status"].values[0]
    assert (status[inner] >= st.NO_CURVATURE).all() and (status < st.FAILED).all()
    assert entry["unestimated"] >= int(inner.sum()) and entry["osculating_sphere"] == 0
    assert "neither cylinder- nor sphere-like" in entry["reason"]
    lines = [str(w.message) for w in said if "neither cylinder- nor sphere-like" in str(w.message)]
    assert len(lines) == 1 and lines[0].startswith(f"wall 'saddle': {entry['unestimated']} facing wall points")
    assert json.loads(mpsshear.drag(res).attrs["wall_curvature"]) == json.loads(res.attrs["wall_curvature"])
