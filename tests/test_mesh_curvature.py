"""Curvature of 3D triangle meshes (geometry.mesh_curvature) and the areas of undeclared curved 3D wall
rows (geometry.rows.density_elements).

Tolerances:
- the sphere and cylinder fits are linear in their parameters and exact for vertices on a sphere
  (cylinder): the radii are right to round-off of the normal equations (vertices of order 0.1 m, patch
  offsets of order 0.01 m: ~1e-9 relative with the condition numbers of these fits, bound 1e-6);
- a mesh sphere's forces: the targets of issue 18 for a declared sphere at a/l0 = 10 (viscous within
  3 % of 4 pi mu a U, pressure 3 % of 2 pi mu a U, total 2 % of 6 pi mu a U);
- density areas: the Gaussian is cut at 4 widths, where it is exp(-8) = 3e-4 of its peak: lattice sums
  and quasi-uniform rows are right to a few times that (bound 1e-3); a plane lattice row keeps the
  nearest-distance areas, l0^2 to round-off (1e-12).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import pyvista as pv

import mpsshear
from mpsshear import geometry
from mpsshear import synthetic_bodies as sb
from mpsshear.estimators import status as st
from mpsshear.geometry.mesh_curvature import mesh_osculating
from mpsshear.neighbors import make_box


def _oriented(mesh: pv.PolyData, outward: bool = True):
    """Vertices, vertex normals, face centroids and face normals of a closed mesh, normals outward."""
    mesh = mesh.triangulate().compute_normals(cell_normals=True, point_normals=True, auto_orient_normals=True)
    faces = mesh.faces.reshape(-1, 4)[:, 1:]
    pts = np.asarray(mesh.points, dtype=float)
    sign = 1.0 if outward else -1.0
    return (pts, sign * np.asarray(mesh.point_data["Normals"], float), pts[faces].mean(axis=1),
            sign * np.asarray(mesh.cell_data["Normals"], float))


def test_sphere_and_cylinder_fitted_exactly_and_box_edges_refused():
    r = 0.05
    v, vn, c, cn = _oriented(pv.Sphere(radius=r, theta_resolution=60, phi_resolution=60))
    rng = np.random.default_rng(0)
    k = rng.choice(len(c), 50, replace=False)  # samples at face centroids: inside the sphere by the sag
    osc = mesh_osculating(c[k], cn[k], v, vn, c, cn, 0.015)
    assert osc["sphere"].all()
    np.testing.assert_allclose(osc["sphere_radius"], r, rtol=1e-6)
    np.testing.assert_allclose(osc["sphere_center"], 0.0, atol=1e-6 * r)
    assert (osc["sphere_side"] == 1.0).all()  # the fluid outside
    # the sag: the centroid's depth, at most the deepest point of a face (its plane's foot of the centre)
    assert (osc["sag"] > 0).all() and osc["sag"].max() <= r - np.abs(np.einsum("td,td->t", c, cn)).min() + 1e-12
    # the fluid inside (a spherical tank): the side and the curvature's sign flip
    inside = mesh_osculating(c[k], -cn[k], v, -vn, c, -cn, 0.015)
    assert (inside["sphere_side"] == -1.0).all()
    np.testing.assert_allclose(inside["sphere_radius"], r, rtol=1e-6)
    # a cylinder about z: an osculating cylinder with its axis along z and the (swirl, axial) frame
    n, nz = 100, 40  # facets 3.1 mm x 5 mm around z over [-0.1, 0.1]
    th, zz = np.meshgrid(np.arange(n) * 2 * np.pi / n, np.linspace(-0.1, 0.1, nz + 1), indexing="ij")
    pts = np.column_stack([r * np.cos(th.ravel()), r * np.sin(th.ravel()), zz.ravel()])
    i, j = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(nz), indexing="ij"))
    at = lambda i, j: (i % n) * (nz + 1) + j  # noqa: E731
    faces = np.concatenate([np.column_stack([at(i, j), at(i + 1, j), at(i + 1, j + 1)]),
                            np.column_stack([at(i, j), at(i + 1, j + 1), at(i, j + 1)])])
    cen = pts[faces].mean(axis=1)
    radial = cen.copy()
    radial[:, 2] = 0.0
    fn = radial / np.linalg.norm(radial, axis=1, keepdims=True)
    vnorm = pts.copy()
    vnorm[:, 2] = 0.0
    vnorm /= np.linalg.norm(vnorm, axis=1, keepdims=True)
    mid = np.flatnonzero(np.abs(cen[:, 2]) < 0.05)[::7]
    osc = mesh_osculating(cen[mid], fn[mid], pts, vnorm, cen, fn, 0.015)
    assert osc["cylinder"].all() and not osc["sphere"].any()
    np.testing.assert_allclose(osc["circle_radius"], r, rtol=1e-6)
    np.testing.assert_allclose(np.abs(osc["circle_axis"][:, 2]), 1.0, rtol=1e-6)  # (the quadric's direction)
    np.testing.assert_allclose(np.abs(osc["tangents"][:, 1, 2]), 1.0, rtol=1e-6)  # tangent 2 along the axis
    # a box's edges and corners are neither: no fit there
    v, vn, c, cn = _oriented(pv.Box(bounds=(0, 0.1, 0, 0.1, 0, 0.1)).triangulate().subdivide(3))
    edge = np.flatnonzero(np.sum((c < 0.01) | (c > 0.09), axis=1) >= 2)
    osc = mesh_osculating(c[edge], cn[edge], v, vn, c, cn, 0.015)
    assert not osc["sphere"].any() and not osc["cylinder"].any()


def _mesh_sphere(tmp_path, resolution, n, **kw):
    ds = sb.sphere_in_stream(resolution, declare_surface=False, **kw)
    path = tmp_path / f"sphere{n}.stl"
    pv.Sphere(radius=sb.RADIUS, theta_resolution=n, phi_resolution=n).triangulate().save(path)
    case = json.loads(ds.attrs["case"])
    case["walls"][0]["surface"] = {"mesh": str(path)}
    ds.attrs["case"] = json.dumps(case)
    return ds, case


def test_mesh_sphere_forces_as_a_declared_sphere(tmp_path):
    """A Stokes sphere a/l0 = 10 declared as an STL mesh (40 x 40): osculating spheres from the mesh, the
    issue's targets for a declared sphere met; its motion is fitted from its wall particles (no 'taken at
    rest' warning: the wall HAS particles, set aside for the mesh's samples)."""
    ds, case = _mesh_sphere(tmp_path, 10, 40)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(ds)
        forces = mpsshear.drag(res)
    assert not [w for w in said if "no wall particles" in str(w.message)]
    mu, a, u = case["fluid"]["viscosity"], sb.RADIUS, sb.STREAM_SPEED
    scale = np.pi * mu * a * u
    viscous, pressure, total = (forces[k].values.ravel()[0] for k in ("viscous_force", "pressure_force", "total_force"))
    assert viscous == pytest.approx(4 * scale, rel=0.03)
    assert pressure == pytest.approx(2 * scale, rel=0.03)
    assert total == pytest.approx(6 * scale, rel=0.02)
    curvature = json.loads(res.attrs["wall_curvature"])["body"]
    assert curvature["osculating_sphere"] == res.sizes["wall"] and "unestimated" not in curvature
    assert not (res["status"].values == st.NO_CURVATURE).any()


def test_too_coarse_mesh_flagged(tmp_path):
    """An 8 x 8 sphere at a/l0 = 5: facets 0.38 spacings below the sphere at their centroids (above 0.2):
    every sample flagged surface_offset (soft: the numbers kept), one warning with the fix; a 24 x 24 one
    (sag 0.04 spacings) is not."""
    ds, _ = _mesh_sphere(tmp_path, 5, 8)
    with pytest.warns(UserWarning, match=r"wall 'body': the mesh is too coarse for its curvature: .* refine the mesh"):
        res = mpsshear.wall_shear(ds, method="quadratic")
    status = res["status"].values[0]
    assert (status == st.SURFACE_OFFSET).mean() > 0.9 and np.isfinite(res["shear_rate"].values).all()
    ds, _ = _mesh_sphere(tmp_path, 5, 24)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(ds, method="quadratic")
    assert not [w for w in said if "too coarse" in str(w.message)]
    assert not (res["status"].values == st.SURFACE_OFFSET).any()


def test_density_areas_on_rows():
    """Areas per point from a row's density: l0^2 on a square lattice, (sqrt(3)/2) a^2 on a hexagonal one,
    arc x l0 on a cylinder's rectangular rows (arcs across the axis), 4 pi a^2 / N on a Fibonacci sphere
    (where the nearest-distance areas are 2.8-4.6 % large); not taken at a row's open edge."""
    h = 0.01
    g = np.arange(30) * h
    x, y = np.meshgrid(g, g)
    square = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    hexa = np.array([(i * h + (j % 2) * h / 2, j * h * np.sqrt(3) / 2, 0.0) for i in range(30) for j in range(34)])
    for pts, cell in ((square, h * h), (hexa, np.sqrt(3) / 2 * h * h)):
        normal = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
        area, inner = geometry.density_elements(pts, normal, np.zeros(len(pts), int), h)
        middle = np.all(np.abs(pts[:, :2] - pts[:, :2].mean(axis=0)) < 0.08, axis=1)
        assert inner[middle].all() and not inner[np.argmin(pts[:, 0] + pts[:, 1])]  # a corner is an edge
        np.testing.assert_allclose(area[middle], cell, rtol=1e-3)
    # a cylinder of radius 0.05 about z, rings of n points, 20 layers h apart (periodic along z)
    r, n, layers = 0.05, 31, 20
    th, z = np.meshgrid(np.arange(n) * 2 * np.pi / n, (np.arange(layers) + 0.5) * h, indexing="ij")
    pts = np.column_stack([r * np.cos(th.ravel()), r * np.sin(th.ravel()), z.ravel()])
    normal = pts.copy()
    normal[:, 2] = 0.0
    normal /= r
    box = make_box({"z": [0.0, layers * h]}, 3)
    area, inner = geometry.density_elements(pts, normal, np.zeros(len(pts), int), h, box=box,
                                            axis=np.tile([0.0, 0.0, 1.0], (len(pts), 1)), radius=np.full(len(pts), r))
    assert inner.all()
    np.testing.assert_allclose(area, 2 * np.pi * r / n * h, rtol=1e-3)
    # a period shorter than twice the reach: minimum images would miss neighbours; not taken
    short = make_box({"z": [0.0, 6 * h]}, 3)
    six = pts[z.ravel() < 6 * h]
    assert not geometry.density_elements(six, normal[: len(six)], np.zeros(len(six), int), h, box=short)[1].any()
    for res_ in (5, 10, 20):
        a = 0.05
        l0 = a / res_
        count = round(4 * np.pi * a * a / l0 ** 2)
        p = sb.fibonacci_sphere(count, a)
        area, inner = geometry.density_elements(p, p / a, np.zeros(count, int), l0)
        assert inner.all()
        assert area.sum() == pytest.approx(4 * np.pi * a * a, rel=1e-3)
        old = geometry.surface_elements(p, geometry.tangent_basis(p / a), np.zeros(count, int), l0)
        assert old.sum() > 1.02 * 4 * np.pi * a * a  # what the density areas replace


def test_undeclared_sphere_areas_and_planes_unchanged():
    """The scene of an undeclared sphere (a/l0 = 5): its osculating-sphere rows' areas sum to 4 pi a^2; an
    undeclared 3D channel's flat lattice rows keep l0^2 exactly."""
    from mpsshear import synthetic

    ds = sb.sphere_in_stream(5, declare_surface=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpsshear.wall_shear(ds, method="quadratic")
    assert res["surface_element"].values[0].sum() == pytest.approx(4 * np.pi * sb.RADIUS ** 2, rel=1e-3)
    ds = synthetic.poiseuille_channel(10, dimension=3, declare_surfaces=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpsshear.wall_shear(ds, method="quadratic")
    h = json.loads(ds.attrs["case"])["spacing"]
    np.testing.assert_allclose(res["surface_element"].values, h * h, rtol=1e-12)


def test_mesh_surface_curvatures_from_an_stl(tmp_path):
    """The Surface protocol's curvatures of a mesh sphere read from an STL (float32 vertices, relative error
    6e-8: the fitted curvature's ~1e-6, bound 1e-5): 1 / a both ways at every sample, the sphere's
    osculating spheres on its samples, their sag below the sphere positive and under a tenth of a spacing."""
    from mpsshear.geometry.mesh import mesh_surface

    a, h = 0.05, 0.005
    path = tmp_path / "s.stl"
    pv.Sphere(radius=a, theta_resolution=40, phi_resolution=40).triangulate().save(path)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(4000, 3))
    fluid = d / np.linalg.norm(d, axis=1, keepdims=True) * (a + rng.uniform(0.5 * h, 3 * h, (4000, 1)))
    surface = mesh_surface(str(path), 3, fluid, h, box=make_box(None, 3))
    smp = surface.samples
    np.testing.assert_allclose(surface.curvatures(smp.point), 1 / a, rtol=1e-5)
    np.testing.assert_allclose(smp.sphere_radius, a, rtol=1e-5)
    assert (smp.sphere_side == 1.0).all() and np.isnan(smp.circle_radius).all()
    assert (surface.facet_sag(smp.point) > 0).all() and surface.facet_sag(smp.point).max() < 0.1 * h
