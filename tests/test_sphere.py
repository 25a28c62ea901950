"""The sphere surface kind (mpsshear.geometry.sphere) and 3D cylinders along any axis: exact distances,
foot points and frames, closing surface elements, the case schema and --wall-sphere, and the fluid
samples the estimators fit (true distance, frame at the sample's own foot)."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from mpsshear import case_flags, geometry
from mpsshear.case import load_case
from mpsshear.datamodel import DUMMY, FLUID, WALL, snapshot_dataset
from mpsshear.errors import CaseError
from mpsshear.estimators.gather import gather
from mpsshear.estimators.scene import build_scene
from mpsshear.geometry.sphere import Sphere, sphere_points
from mpsshear.neighbors import make_box

EPS = np.finfo(float).eps
A, L0 = 0.1, 0.02  # sphere radius [m] and spacing: a / l0 = 5


def _layout(a=A, l0=L0, shell=5.0, fluid_inside=False):
    """A cubic fluid lattice from one spacing out to ``shell`` spacings out, an MPS wall row on the sphere
    (equal-area points) and 2 dummy rows inside; the fluid moving as a rigid-free shear-like field."""
    n = int(np.ceil((a + shell * l0) / l0)) + 1
    g = (np.arange(-n, n + 1) + 0.5) * l0
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    r = np.linalg.norm(lattice, axis=1)
    fluid = lattice[(r >= a + l0) & (r <= a + shell * l0)]
    rows = [(a - k * l0) * sphere_points(int(round(2 * np.pi * (a - k * l0) ** 2 / l0 ** 2))) for k in range(3)]
    pos = np.concatenate([fluid] + rows)
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(rows[0]), WALL),
                           np.full(len(rows[1]) + len(rows[2]), DUMMY)]).astype(np.int8)
    vel = np.zeros_like(pos)
    vel[: len(fluid)] = np.column_stack([fluid[:, 1], fluid[:, 2] ** 2, np.sin(fluid[:, 0] / a)])  # any field
    return pos, vel, kind


def _case(declared=True):
    wall = {"name": "ball", "surface": {"sphere": {"center": [0, 0, 0], "radius": A}} if declared else None}
    return load_case({"schema": "mpsshear-case/1", "dimension": 3, "fluid": {"viscosity": 1e-3},
                      "spacing": L0, "walls": [wall]})


def test_sphere_distance_foot_normal_curvature_exact():
    rng = np.random.default_rng(3)
    c = np.array([0.3, -0.2, 0.5])
    s = geometry.parse_surface({"sphere": {"center": c.tolist(), "radius": 0.7}}, 3, "ball")
    assert isinstance(s, Sphere) and s.curved and not s.flat and s.fit_circle is None
    x = c + rng.normal(size=(200, 3))
    r = np.linalg.norm(x - c, axis=1)
    d, n = s.signed_distance(x)
    np.testing.assert_allclose(d, r - 0.7, rtol=0, atol=10 * EPS)
    np.testing.assert_allclose(n, (x - c) / r[:, None], rtol=0, atol=10 * EPS)
    foot = s.foot(x)
    np.testing.assert_allclose(np.linalg.norm(foot - c, axis=1), 0.7, rtol=0, atol=10 * EPS)
    np.testing.assert_allclose(s.curvatures(x), 1 / 0.7, rtol=10 * EPS)
    # the fluid inside (a spherical tank): the side flips, the distance is positive inside
    s.orient(c + 0.5 * (x - c) / r[:, None], band=1.0)
    assert s.side == -1.0
    d_in, n_in = s.signed_distance(c[None, :] + [[0.2, 0, 0]])
    assert d_in[0] == pytest.approx(0.5, abs=10 * EPS) and n_in[0] == pytest.approx([-1, 0, 0])
    # frames: orthonormal, right-handed with the normal
    t = s.frame(n)
    np.testing.assert_allclose(np.einsum("nkd,nd->nk", t, n), 0, atol=10 * EPS)
    np.testing.assert_allclose(np.cross(t[:, 0], t[:, 1]), n, atol=10 * EPS)


def test_sphere_sample_points_close():
    """Walls as geometry: equal areas that sum to 4 pi a^2, n dS summing to zero (antipodal pairs)."""
    s = Sphere(np.array([1.0, 2.0, 3.0]), 0.25)
    samples = s.sample_points(0.01, make_box(None, 3), np.zeros((0, 3)))
    area = 4 * np.pi * 0.25 ** 2
    k = len(samples.element)
    assert k == 2 * round(2 * np.pi * 0.25 ** 2 / 0.01 ** 2)
    assert samples.element.sum() == pytest.approx(area, rel=k * EPS)
    closure = np.linalg.norm((samples.normal * samples.element[:, None]).sum(axis=0))
    assert closure <= k * EPS * area
    np.testing.assert_allclose(np.abs(s.signed_distance(samples.point)[0]), 0, atol=10 * EPS)
    # near-uniform (a Fibonacci lattice per hemisphere): no sample farther than 1.3 spacings from its
    # nearest; the two hemispheres' points meet at the equator, some half a spacing apart
    from scipy.spatial import cKDTree

    nn = cKDTree(samples.point).query(samples.point, k=2)[0][:, 1] / 0.01
    assert 0.5 < nn.min() and nn.max() < 1.3


def test_sphere_case_schema_and_flag():
    case = _case()
    assert case["walls"][0]["surface"] == {"sphere": {"center": [0.0, 0.0, 0.0], "radius": A}}
    with pytest.raises(CaseError, match=r"surface.sphere' is 3D only"):
        load_case({"schema": "mpsshear-case/1", "dimension": 2, "fluid": {"viscosity": 1e-3},
                   "walls": [{"name": "b", "surface": {"sphere": {"center": [0, 0], "radius": 1}}}]})
    with pytest.raises(CaseError, match=r"walls\[b\].surface.sphere is 3D only"):
        geometry.parse_surface({"sphere": {"center": [0, 0], "radius": 1.0}}, 2, "b")
    parser = argparse.ArgumentParser()
    case_flags.add_arguments(parser)
    args = parser.parse_args(["--wall-sphere", "ball:center=0,0,0.5:radius=0.1:velocity=1,0,0"])
    assert case_flags.case_from_flags(args)["walls"] == [
        {"name": "ball", "surface": {"sphere": {"center": [0.0, 0.0, 0.5], "radius": 0.1}},
         "motion": {"velocity": [1.0, 0.0, 0.0]}}]
    with pytest.raises(CaseError, match=r"--wall-sphere 'ball:center=0,0,0': radius is missing; give center=X,Y,Z"):
        case_flags.case_from_flags(parser.parse_args(["--wall-sphere", "ball:center=0,0,0"]))
    with pytest.raises(CaseError, match=r"unknown key 'omega'"):
        case_flags.case_from_flags(parser.parse_args(["--wall-sphere", "ball:center=0,0,0:radius=1:omega=2"]))


def _scene(declared):
    pos, vel, kind = _layout()
    return build_scene(pos, vel, kind, _case(declared), spacing=L0, box=make_box(None, 3), search_radius=4 * L0,
                       wall_offset=0.0), pos, vel, kind


def test_declared_sphere_samples_true_distance_and_foot_frame():
    """Every fluid sample of a declared sphere: d is its true distance |x| - a, u its velocity along the
    frame at its own foot (tangent there, continued from its wall point's frame); the wall elements are
    the Voronoi cells of the foot points, summing to the sphere's area."""
    scene, pos, vel, kind = _scene(True)
    assert scene.n_walls == int((kind == WALL).sum())
    assert scene.element.sum() == pytest.approx(4 * np.pi * A ** 2, rel=1e-9)
    smp = gather(scene, 3 * L0)
    x = scene.fluid_position[smp.fluid]
    r = np.linalg.norm(x, axis=1)
    np.testing.assert_allclose(smp.d, r - A, rtol=0, atol=100 * EPS * A)
    n_foot = x / r[:, None]
    v = scene.fluid_velocity[smp.fluid]
    v_t = v - np.sum(v * n_foot, axis=1)[:, None] * n_foot
    np.testing.assert_allclose(np.linalg.norm(smp.u, axis=1), np.linalg.norm(v_t, axis=1), rtol=0,
                               atol=1e-12 * np.abs(v).max())
    # the frame continues the wall point's: its first vector is the wall's t1 made tangent at the foot
    t1_w = scene.tangents[smp.wall, 0]
    t1_f = t1_w - np.sum(t1_w * n_foot, axis=1)[:, None] * n_foot
    t1_f /= np.linalg.norm(t1_f, axis=1)[:, None]
    np.testing.assert_allclose(smp.u[:, 0], np.sum(v * t1_f, axis=1), rtol=0, atol=1e-12 * np.abs(v).max())


def test_sphere_given_as_geometry_only():
    """No wall particles: the declared sphere's own sample points, their areas the whole sphere's."""
    import warnings

    import mpsshear

    pos, vel, kind = _layout()
    fluid = kind == FLUID
    case = _case()
    ds = snapshot_dataset(pos[fluid], vel[fluid], kind[fluid], 0.0, case=case)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpsshear.wall_shear(ds, case=case, method="quadratic")
    el = res["surface_element"].values[0]
    assert (res["particle"].values[0] == -1).all()
    assert el.sum() == pytest.approx(4 * np.pi * A ** 2, rel=len(el) * EPS)
    n = res["normal"].values[0]
    assert np.linalg.norm((n * el[:, None]).sum(axis=0)) <= len(el) * EPS * 4 * np.pi * A ** 2


def test_cylinder_along_any_axis_3d():
    """A 3D cylinder along (1, 2, 2)/3: exact distances, the frame (swirl, axis), sample areas."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    c = np.array([0.1, 0.0, -0.2])
    s = geometry.parse_surface({"cylinder": {"center": c.tolist(), "radius": 0.3, "axis": (3 * axis).tolist()}}, 3)
    rng = np.random.default_rng(5)
    x = c + rng.normal(size=(100, 3))
    rel = x - c
    radial = rel - (rel @ axis)[:, None] * axis
    rho = np.linalg.norm(radial, axis=1)
    d, n = s.signed_distance(x)
    np.testing.assert_allclose(d, rho - 0.3, atol=20 * EPS)
    np.testing.assert_allclose(n, radial / rho[:, None], atol=20 * EPS)
    t = s.frame(n)
    np.testing.assert_allclose(t[:, 1], np.broadcast_to(-axis, t[:, 1].shape) if t[0, 1] @ axis < 0 else
                               np.broadcast_to(axis, t[:, 1].shape), atol=20 * EPS)
    np.testing.assert_allclose(s.curvatures(x), np.tile([1 / 0.3, 0.0], (100, 1)), rtol=20 * EPS)
    near = c + np.outer(np.linspace(-1.0, 1.0, 11), axis) + 0.35 * np.cross(axis, [1.0, 0, 0]) / np.linalg.norm(
        np.cross(axis, [1.0, 0, 0]))
    samples = s.sample_points(0.02, make_box(None, 3), near)
    length = 2.0 + 0.02  # the fluid's axial extent, each particle standing for +- h/2
    assert samples.element.sum() == pytest.approx(2 * np.pi * 0.3 * length, rel=1e-12)
    np.testing.assert_allclose(s.signed_distance(samples.point)[0], 0, atol=20 * EPS)


def test_tilted_pipe_poiseuille_with_wall_particles():
    """Hagen-Poiseuille flow in a pipe along (1, 2, 2)/3 (not a coordinate axis, not periodic), wall rows on
    the declared cylinder: u = G (R^2 - rho^2) / 4 mu is quadratic in the true wall distance, so the fit
    is exact: the shear rate G R / 2 mu along the axis at every wall point away from the open ends, to
    1e-8 relative (an exact fit: only round-off, eps times the scaled fit's condition number, remains)."""
    import mpsshear
    from mpsshear.estimators import status as st

    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    frame = np.column_stack([e1, np.cross(axis, e1), axis])  # local (x', y', z' along the axis) -> global
    h, R, mu, G = 0.01, 0.08, 1e-3, 0.5
    g = np.arange(-12, 13) * h
    local = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    rho = np.linalg.norm(local[:, :2], axis=1)
    fluid = local[rho <= R - h]
    rows = []
    for k in range(3):  # the wall row on the surface, 2 dummy rows outside it
        r_k = R + k * h
        n_theta = int(round(2 * np.pi * r_k / h))
        t, z = np.meshgrid(2 * np.pi * np.arange(n_theta) / n_theta, g, indexing="ij")
        rows.append(np.column_stack([r_k * np.cos(t.ravel()), r_k * np.sin(t.ravel()), z.ravel()]))
    pos_local = np.concatenate([fluid] + rows)
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(rows[0]), WALL),
                           np.full(len(rows[1]) + len(rows[2]), DUMMY)]).astype(np.int8)
    vel = np.zeros_like(pos_local)
    vel[: len(fluid)] = np.outer(G / (4 * mu) * (R ** 2 - np.sum(fluid[:, :2] ** 2, axis=1)), axis)
    pos = pos_local @ frame.T + np.array([0.3, -0.1, 0.2])
    case = load_case({"schema": "mpsshear-case/1", "dimension": 3, "fluid": {"viscosity": mu}, "spacing": h,
                      "walls": [{"name": "pipe", "surface": {"cylinder": {
                          "center": [0.3, -0.1, 0.2], "radius": R, "axis": (3 * axis).tolist()}}}]})
    ds = snapshot_dataset(pos, vel, kind, 0.0, case=case)
    res = mpsshear.wall_shear(ds, case=case, method="quadratic")
    along = (res["position"].values[0] - [0.3, -0.1, 0.2]) @ axis
    inner = np.abs(along) < 12 * h - 4.5 * h  # the fit's reach from the open ends
    rate = res["shear_rate"].values[0][inner]
    assert inner.sum() > 100 and (res["status"].values[0][inner] < st.FAILED).all()
    np.testing.assert_allclose(rate, np.outer(np.full(inner.sum(), G * R / (2 * mu)), axis), rtol=0,
                               atol=1e-8 * G * R / (2 * mu))
