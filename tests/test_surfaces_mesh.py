"""Walls as meshes (mpsshear.surfaces_mesh): exact fields with the walls given as VTP/STL/VTK files
written here with pyvista, and no wall particles.

Tolerances:
- flat meshes (a channel's planes as triangles, its lines as polylines) in float64 (VTP): the
  fields are exact for the quadratic fit, 1e-6 relative as for declared planes;
- STL stores float32 coordinates: the wall is where float32 puts it, off by up to
  eps32 |y| (eps32 = 2^-23 ~ 1.2e-7); for Poiseuille gamma(y) moves by a/nu per metre, i.e. a
  relative 2 dy / H, so the bound is 4 eps32 max|y| / H (twice that);
- a faceted circle (2D) of N facets lies within its sag R (1 - cos(pi / N)) of the true circle:
  the distances of the fluid and the osculating circles through its vertices are off by up to
  the sag, and the shear rate by a relative ~ sag / h (measured up to 1.4 sag / h at N = 64 to
  1024, resolutions 15 and 30); bound 2 sag / h;
- a faceted cylinder (3D) gets the osculating cylinders fitted to its vertices (the curved fit of a
  declared cylinder, exact on Taylor-Couette): the exact wall shear up to the facets' sag; bound
  3 sag / h (measured up to 1.2 sag / h with facets about h wide, 2 sag / h with facets h / 4 wide).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import pyvista as pv

from mpsshear import analytic, synthetic
from mpsshear.datamodel import FLUID, case_of
from mpsshear.errors import InputError
from mpsshear.estimators import wall_shear
from mpsshear.forces import drag
from mpsshear.geometry.mesh import frame_mesh

EPS32 = 2.0 ** -23
pytestmark = pytest.mark.filterwarnings("ignore:wall .* has no declared motion")


def fluid_only(ds):
    return ds.isel(particle=np.flatnonzero(ds["kind"].isel(time=0).values == FLUID))


def per_wall(res, name):
    return res.isel(time=0, wall=np.flatnonzero(res["body"].isel(time=0).values == name))


def polyline(path, points):
    pts = np.column_stack([np.asarray(points, float), np.zeros(len(points))]) if np.shape(points)[1] == 2 else points
    pv.lines_from_points(np.asarray(pts, dtype=float)).save(path)
    return str(path)


def plane_mesh(path, y, length, depth, nx, nz, reverse=False):
    """A triangulated rectangle y = const over [0, length] x [0, depth] (nx x nz quads), float64."""
    x, z = np.linspace(0, length, nx + 1), np.linspace(0, depth, nz + 1)
    gx, gz = np.meshgrid(x, z, indexing="ij")
    pts = np.column_stack([gx.ravel(), np.full(gx.size, y), gz.ravel()])
    k = lambda i, j: i * (nz + 1) + j  # noqa: E731
    i, j = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
    i, j = i.ravel(), j.ravel()
    tri = np.concatenate([np.column_stack([k(i, j), k(i + 1, j), k(i + 1, j + 1)]),
                          np.column_stack([k(i, j), k(i + 1, j + 1), k(i, j + 1)])])
    if reverse:
        tri = tri[:, ::-1]
    pv.PolyData(pts, np.column_stack([np.full(len(tri), 3), tri]).ravel()).save(path)
    return str(path)


def with_meshes(case, paths, motion=True):
    walls = [{"name": w["name"], "surface": {"mesh": paths[w["name"]]}, "motion": w["motion"] if motion else None}
             for w in case["walls"]]
    return {**case, "walls": walls}


@pytest.mark.parametrize("flow", ["poiseuille", "couette"])
def test_line_meshes_2d_exact(tmp_path, flow):
    ds = synthetic.poiseuille_channel(20) if flow == "poiseuille" else synthetic.couette_channel(20)
    case = case_of(ds)
    lo, hi = case["periodic"]["x"]
    paths = {"bottom": polyline(tmp_path / "bottom.vtp", [[lo, 0.0], [0.3 * hi, 0.0], [hi, 0.0]]),
             # the top line written right to left: orientation comes from the fluid, not the file
             "top": polyline(tmp_path / "top.vtp", [[hi, 0.2], [lo, 0.2]])}
    mcase = with_meshes(case, paths, motion=flow == "couette")
    res = wall_shear(fluid_only(ds), case=mcase)
    h = case["spacing"]
    forces = drag(res, mcase)
    for name in ("bottom", "top"):
        w = per_wall(res, name)
        assert w.sizes["wall"] == round((hi - lo) / h)
        np.testing.assert_allclose(w["shear_rate"].values, analytic.wall_shear_rate(case, name, np.inf), rtol=1e-6)
        np.testing.assert_allclose(w["normal"].values[:, 1], 1.0 if name == "bottom" else -1.0)
        assert w["surface_element"].sum().item() == pytest.approx(hi - lo, rel=1e-12)
        np.testing.assert_allclose(forces["drag_force"].sel(body=name).isel(time=0).values,
                                   analytic.drag_per_length(case, name, np.inf), rtol=1e-6, atol=1e-12)
    assert (res["status"].values == 0).all() and (res["particle"].values == -1).all()


@pytest.mark.parametrize("fmt", ["vtp", "stl"])
def test_triangle_meshes_3d_poiseuille(tmp_path, fmt):
    ds = synthetic.poiseuille_channel(10, dimension=3)
    case = case_of(ds)
    h = case["spacing"]
    length, depth = case["periodic"]["x"][1], case["periodic"]["z"][1]
    # quads of 2h x h: triangles of area h^2, one sample each (area / h^2 samples)
    nx, nz = round(length / (2 * h)), round(depth / h)
    paths = {"bottom": plane_mesh(tmp_path / f"bottom.{fmt}", 0.0, length, depth, nx, nz),
             "top": plane_mesh(tmp_path / f"top.{fmt}", 0.2, length, depth, nx, nz, reverse=True)}
    mcase = with_meshes(case, paths)
    res = wall_shear(fluid_only(ds), case=mcase)
    rtol = 1e-6 if fmt == "vtp" else 4 * EPS32 * 0.2 / 0.2
    area_tol = 1e-12 if fmt == "vtp" else 4 * EPS32
    assert (res["status"].values == 0).all()  # flat: no no_curvature flag
    forces = drag(res, mcase)
    for name in ("bottom", "top"):
        w = per_wall(res, name)
        exact = analytic.wall_shear_rate(case, name, np.inf)
        assert w.sizes["wall"] == round(length * depth / h**2)
        np.testing.assert_allclose(w["shear_rate"].values[:, 0], abs(exact), rtol=rtol)
        np.testing.assert_allclose(w["shear_rate"].values[:, 1:], 0.0, atol=rtol * abs(exact))
        assert w["surface_element"].sum().item() == pytest.approx(length * depth, rel=area_tol)
        np.testing.assert_allclose(forces["drag_force"].sel(body=name).isel(time=0).values[0],
                                   analytic.drag_per_length(case, name, np.inf)[0] * depth, rtol=2 * rtol)


@pytest.mark.parametrize("facets", [64, 256])
def test_faceted_circles_2d_taylor_couette(tmp_path, facets):
    ds = synthetic.taylor_couette_annulus(15)
    case = case_of(ds)
    h = case["spacing"]
    theta = np.linspace(0.0, 2 * np.pi, facets + 1)
    paths = {name: polyline(tmp_path / f"{name}.vtp", np.column_stack([r * np.cos(theta), r * np.sin(theta)]))
             for name, r in (("inner", 0.05), ("outer", 0.125))}
    mcase = with_meshes(case, paths)
    res = wall_shear(fluid_only(ds), case=mcase)
    forces = drag(res, mcase)
    for name, radius in (("inner", 0.05), ("outer", 0.125)):
        w = per_wall(res, name)
        sag = radius * (1 - np.cos(np.pi / facets))
        perimeter = 2 * facets * radius * np.sin(np.pi / facets)  # the polygon's
        assert w.sizes["wall"] == round(perimeter / h)
        assert w["surface_element"].sum().item() == pytest.approx(perimeter, rel=1e-12)
        exact = analytic.wall_shear_rate(case, name, np.inf)
        assert np.abs(w["shear_rate"].values / exact - 1).max() <= 2 * sag / h
        torque = forces["torque"].sel(body=name).isel(time=0).item()
        exact_torque = analytic.torque_per_length(case, name, np.inf)
        assert abs(torque / exact_torque - 1) <= 2 * sag / h + (1 - perimeter / (2 * np.pi * radius))


def cylinder_mesh(path, radius, depth, h, fine=1):
    """A faceted open cylinder about z over [0, depth]: facets about h / fine wide, triangles of area
    ~ (h / fine)^2."""
    n = fine * round(2 * np.pi * radius / h)
    width = 2 * np.pi * radius / n
    nz = max(1, round(depth / (2 * (h / fine) ** 2 / width)))
    theta, z = np.arange(n) * 2 * np.pi / n, np.linspace(0.0, depth, nz + 1)
    gt, gz = np.meshgrid(theta, z, indexing="ij")
    pts = np.column_stack([radius * np.cos(gt.ravel()), radius * np.sin(gt.ravel()), gz.ravel()])
    k = lambda i, j: (i % n) * (nz + 1) + j  # noqa: E731
    i, j = np.meshgrid(np.arange(n), np.arange(nz), indexing="ij")
    i, j = i.ravel(), j.ravel()
    tri = np.concatenate([np.column_stack([k(i, j), k(i + 1, j), k(i + 1, j + 1)]),
                          np.column_stack([k(i, j), k(i + 1, j + 1), k(i, j + 1)])])
    pv.PolyData(pts, np.column_stack([np.full(len(tri), 3), tri]).ravel()).save(path)
    return str(path)


@pytest.mark.parametrize("fine", [1, 4])
def test_faceted_cylinders_3d_curvature_from_the_mesh(tmp_path, fine):
    """3D curved meshes get the curvature fitted to their own vertices (geometry.mesh_curvature:
    osculating cylinders, the curvature-aware fit of a declared cylinder): the exact Taylor-Couette
    wall shear up to the facets' sag (the plain quadratic's 6.2 % / 2.8 % truncation is gone), every
    point ok. ``fine=4``: faces a quarter of the spacing wide, whose samples are merged (count within
    10 % of area / h^2)."""
    from mpsshear.estimators import status as st

    ds = synthetic.taylor_couette_annulus(10, dimension=3)
    case = case_of(ds)
    h, depth = case["spacing"], case["periodic"]["z"][1]
    paths = {name: cylinder_mesh(tmp_path / f"{name}.vtp", r, depth, h, fine)
             for name, r in (("inner", 0.05), ("outer", 0.125))}
    mesh = wall_shear(fluid_only(ds), case=with_meshes(case, paths), method="quadratic")
    for name, r in (("inner", 0.05), ("outer", 0.125)):
        n = fine * round(2 * np.pi * r / h)
        sag = r * (1 - np.cos(np.pi / n))
        polygon_area = n * 2 * r * np.sin(np.pi / n) * depth
        got = np.linalg.norm(per_wall(mesh, name)["shear_rate"].values, axis=1)
        exact = abs(analytic.wall_shear_rate(case, name, np.inf))
        assert np.abs(got / exact - 1).max() <= 3 * sag / h
        w = per_wall(mesh, name)
        assert set(w["status"].values) == {st.OK}
        assert json.loads(mesh.attrs["wall_curvature"])[name]["osculating_cylinder"] == w.sizes["wall"]
        assert w.sizes["wall"] == pytest.approx(polygon_area / h**2, rel=0.02 if fine == 1 else 0.10)
        assert w["surface_element"].sum().item() == pytest.approx(polygon_area, rel=1e-12)


def test_wall_particles_of_a_meshed_wall_are_set_aside(tmp_path):
    """Couette with every wall particle kept, the top wall also named by a mesh: the top wall is
    estimated once, at its mesh samples; the bottom at its particles."""
    ds = synthetic.couette_channel(20)
    case = case_of(ds)
    lo, hi = case["periodic"]["x"]
    mcase = {**case, "walls": [case["walls"][0], {"name": "top", "surface": {"mesh": polyline(
        tmp_path / "top.vtp", [[lo, 0.2], [hi, 0.2]])}, "motion": case["walls"][1]["motion"]}]}
    res = wall_shear(ds, case=mcase)
    top, bottom = per_wall(res, "top"), per_wall(res, "bottom")
    assert sorted(set(res["body"].values[0])) == ["bottom", "top"]
    assert (top["particle"].values == -1).all() and (bottom["particle"].values >= 0).all()
    assert top.sizes["wall"] == round((hi - lo) / case["spacing"])
    for w, name in ((top, "top"), (bottom, "bottom")):
        np.testing.assert_allclose(w["shear_rate"].values, analytic.wall_shear_rate(case, name, np.inf), rtol=1e-6)


def test_per_frame_meshes(tmp_path):
    for n in (1, 2, 10):
        (tmp_path / f"rb_data_0_{n}.vtk").write_text("x")
    snap = str(tmp_path / "ParticleData_Fluid_10.vtk")
    assert frame_mesh(str(tmp_path / "rb_data_0_1.vtk"), snap) == str(tmp_path / "rb_data_0_10.vtk")
    assert frame_mesh(str(tmp_path / "rb_data_0_1.vtk"), str(tmp_path / "ParticleData_Fluid_7.vtk")) == \
        str(tmp_path / "rb_data_0_1.vtk")  # no such frame: the named file
    assert frame_mesh(str(tmp_path / "rb_data_0_{frame}.vtk"), snap) == str(tmp_path / "rb_data_0_10.vtk")
    with pytest.raises(InputError, match=r"'\{frame\}' needs the snapshot's file number"):
        frame_mesh(str(tmp_path / "rb_{frame}.vtk"), None)


def test_moving_mesh_each_frame_its_own(tmp_path):
    """Two snapshots whose files are numbered 1 and 2, a per-frame top-wall mesh at y = 0.2 and 0.19:
    each snapshot's samples lie on its own frame's mesh."""
    import xarray as xr

    one = fluid_only(synthetic.couette_channel(20))
    case = case_of(one)
    lo, hi = case["periodic"]["x"]
    for n, y in ((1, 0.2), (2, 0.19)):
        polyline(tmp_path / f"rb_data_0_{n}.vtp", [[lo, y], [hi, y]])
    two = xr.concat([one, one.assign_coords(time=[2.0])], dim="time")
    two.attrs["files"] = [str(tmp_path / "fluid_1.vtk"), str(tmp_path / "fluid_2.vtk")]
    mcase = {**case, "walls": [case["walls"][0], {"name": "top", "surface": {
        "mesh": str(tmp_path / "rb_data_0_1.vtp")}, "motion": case["walls"][1]["motion"]}]}
    res = wall_shear(two, case=mcase)
    top = res["body"].values == "top"
    ys = [np.unique(res["position"].values[t][top[t], 1]) for t in range(2)]
    np.testing.assert_allclose(ys[0], 0.2)
    np.testing.assert_allclose(ys[1], 0.19)


def test_bad_mesh_files(tmp_path):
    ds = fluid_only(synthetic.couette_channel(10))
    case = case_of(ds)
    missing = {**case, "walls": [{"name": "top", "surface": {"mesh": str(tmp_path / "nope.vtp")}, "motion": None}]}
    with pytest.raises(InputError, match=r"nope\.vtp: wall mesh not found; give the mesh path in walls\[\*\]\.surface"):
        wall_shear(ds, case=missing)
    pv.PolyData(np.array([[0.0, 5.0, 0.0]])).save(tmp_path / "point.vtp")
    lonely = {**case, "walls": [{"name": "top", "surface": {"mesh": str(tmp_path / "point.vtp")}, "motion": None}]}
    with pytest.raises(InputError, match=r"point\.vtp: the wall mesh has no lines"):
        wall_shear(ds, case=lonely)


def test_wall_mesh_flag_grammar(tmp_path):
    from mpsshear.case_flags import parse_wall_mesh
    from mpsshear.errors import CaseError

    (tmp_path / "top.vtp").write_text("x")
    assert parse_wall_mesh(f"top:{tmp_path / 'top.vtp'}:velocity=0.1,0") == {
        "name": "top", "surface": {"mesh": str(tmp_path / "top.vtp")}, "motion": {"velocity": [0.1, 0.0]}}
    assert parse_wall_mesh("body:rb_data_0_1.vtk:omega=5:center=0,0") == {
        "name": "body", "surface": {"mesh": "rb_data_0_1.vtk"}, "motion": {"angular_velocity": 5.0, "center": [0.0, 0.0]}}
    with pytest.raises(CaseError, match=r"^command line --wall-mesh 'top:velocity=1,0': the mesh path is missing; "
                                        r"give NAME:PATH, e.g. body:body.stl$"):
        parse_wall_mesh("top:velocity=1,0")
    with pytest.raises(CaseError, match=r"^command line --wall-mesh 'top:a.vtp:speed=1': unknown key 'speed'; "
                                        r"use center, omega, velocity$"):
        parse_wall_mesh("top:a.vtp:speed=1")


def splishsplash_run(tmp_path):
    """SPlisHSPlasH-style output (fluid particles only, float32, frames 1 and 2) of the exact steady
    Poiseuille channel, and a line mesh of its top wall beside it."""
    from mpsshear.io.testing import write_splishsplash

    ds = fluid_only(synthetic.poiseuille_channel(20))
    case = case_of(ds)
    pos = ds["position"].values[0]
    data = tmp_path / "run"
    data.mkdir()
    for frame in (1, 2):
        write_splishsplash(data, "Fluid", frame, {"position": np.column_stack([pos, np.zeros(len(pos))]),
                                                  "velocity": np.column_stack([ds["velocity"].values[0], np.zeros(len(pos))]),
                                                  "density": np.full(len(pos), 1000.0)})
    lo, hi = case["periodic"]["x"]
    polyline(data / "top.vtp", [[lo, 0.2], [hi, 0.2]])
    flags = ["--dimension", "2", "--spacing", str(case["spacing"]), "--viscosity", str(case["fluid"]["viscosity"]),
             "--periodic", f"x={lo}:{hi}", "--wall-plane", "bottom:point=0,0:normal=0,1:velocity=0,0",
             "--wall-mesh", "top:top.vtp:velocity=0,0"]
    return data, case, flags


def test_wall_flags_on_fluid_only_files(tmp_path):
    """The reader's files with the case from the flags (one wall a plane, one a mesh): the exact
    Poiseuille wall shear, to float32: velocities rounded by up to eps32 U_max move the fitted slope
    by up to condition x eps32 U_max / radius; positions by a relative 8 eps32 (as for STL)."""
    import argparse

    from mpsshear import case_flags
    from mpsshear.case import load_case
    from mpsshear.io import list_snapshots, read_snapshot

    data, case, flags = splishsplash_run(tmp_path)
    parser = argparse.ArgumentParser()
    case_flags.add_arguments(parser)
    flag_case = load_case(case_flags.merge_case(None, case_flags.case_from_flags(parser.parse_args(flags))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "files without a snapshot number ignored: ['top.vtp']"
        refs = list_snapshots(data, case=flag_case)
    assert len(refs) == 2
    for ref in refs:
        res = wall_shear(read_snapshot(ref, check=False), case=flag_case)
        lo, hi = case["periodic"]["x"]
        for name in ("bottom", "top"):
            w = per_wall(res, name)
            assert w.sizes["wall"] == round((hi - lo) / case["spacing"])
            exact = analytic.wall_shear_rate(case, name, np.inf)
            u_max = np.abs(read_snapshot(ref, check=False)["velocity"].values).max()
            tol = w["condition"].values * EPS32 * u_max / (abs(exact) * res.attrs["radius"]) + 8 * EPS32
            assert (np.abs(w["shear_rate"].values / exact - 1) <= tol).all()


def test_solver_without_wall_particles_end_to_end(tmp_path, capsys):
    """The same from the command line: ``mpsshear analyze`` with the wall flags."""
    import xarray as xr

    from mpsshear.cli import main

    data, case, flags = splishsplash_run(tmp_path)
    lo, hi = case["periodic"]["x"]
    out = tmp_path / "out"
    code = main(["analyze", str(data), "--out", str(out)] + flags)
    assert code == 0, capsys.readouterr().err
    res = xr.open_dataset(out / "shear.nc")
    for name in ("bottom", "top"):
        sel = res["wall_body"].values == name
        assert sel.sum() == 2 * round((hi - lo) / case["spacing"])
        np.testing.assert_allclose(res["shear_rate"].values[sel], analytic.wall_shear_rate(case, name, np.inf),
                                   rtol=1e-4)  # float32 data: see test_wall_flags_on_fluid_only_files


def test_container_box_mesh_in_2d(tmp_path):
    """A solver's 2D rigid body exported as a 3D box (legacy VTK, quads): sliced at z = 0 into its
    outline, oriented by the fluid inside; a tank filled to y = 0.1 with u = (0, 2 x): exact on the
    three wetted faces, the dry lid dropped."""
    from mpsshear.case import load_case
    from mpsshear.datamodel import snapshot_dataset

    h = 0.01
    gx, gy = np.meshgrid((np.arange(12) + 0.5) * h, (np.arange(10) + 0.5) * h, indexing="ij")
    pos = np.column_stack([gx.ravel(), gy.ravel()])
    vel = np.column_stack([np.zeros(len(pos)), 2.0 * pos[:, 0]])
    path = tmp_path / "rb_data_0_1.vtk"
    pv.Box(bounds=(0.0, 0.12, 0.0, 0.3, -0.05, 0.05)).save(path, binary=True)
    case = load_case({"dimension": 2, "fluid": {"viscosity": 1.0}, "spacing": h,
                      "walls": [{"name": "tank", "surface": {"mesh": str(path)}, "motion": {}}]})
    res = wall_shear(snapshot_dataset(pos, vel, np.zeros(len(pos), np.int8), np.inf, case=case)).isel(time=0)
    from mpsshear.estimators import status as st

    p, n, rate = res["position"].values, res["normal"].values, res["shear_rate"].values
    # samples above the fluid but within reach of its top row have too few neighbours at first: fallback
    status = res["status"].values
    # no periodic tangent and no pressure field: the default (compatible) gives quadratic's number, said once per
    # wall (balance_sources), the points ok
    assert set(status[p[:, 1] < 0.1]) == {st.OK} and set(status) <= {st.OK, st.FALLBACK_RADIUS}
    left, right, bottom = np.isclose(p[:, 0], 0.0), np.isclose(p[:, 0], 0.12), np.isclose(p[:, 1], 0.0)
    assert (left | right | bottom).all() and p[:, 1].max() < 0.1 + res.attrs["radius"]
    np.testing.assert_allclose(n[left & ~bottom], [[1.0, 0.0]] * int((left & ~bottom).sum()), atol=1e-12)
    np.testing.assert_allclose(rate[(left | right) & ~bottom], -2.0, rtol=1e-6)
    np.testing.assert_allclose(rate[bottom & ~left & ~right], 0.0, atol=1e-6)
    assert int((bottom & ~left & ~right).sum()) >= 10
