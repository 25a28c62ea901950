"""The synthetic body layouts (mpsshear.synthetic_bodies) carry what they say: wall rows on and under the
surface, the jitter asked for, the exact fields, and surface rows whose sums give the exact forces."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mpsshear import analytic, synthetic_bodies as sb
from mpsshear.case import load_case
from mpsshear.datamodel import DUMMY, FLUID, WALL, case_of
from mpsshear.errors import InputError

A = sb.RADIUS


def _arrays(ds):
    return (ds["position"].values[0], ds["kind"].values[0], ds["velocity"].values[0],
            json.loads(ds.attrs["body_flow"]))


@pytest.mark.parametrize("style, rows", [("mps", [(WALL, 0.0), (DUMMY, 1.0), (DUMMY, 2.0)]),
                                         ("sph", [(WALL, 0.5), (WALL, 1.5), (WALL, 2.5)])])
def test_wall_rows_follow_the_surface(style, rows):
    ds = sb.cylinder_in_shear(5, wall_style=style)
    pos, kind, vel, _ = _arrays(ds)
    l0 = A / 5
    r = np.linalg.norm(pos, axis=1)
    solid = kind != FLUID
    depth = (A - r[solid]) / l0
    for k, (code, want) in enumerate(rows):
        row = np.abs(depth - want) < 0.25
        assert np.all(kind[solid][row] == code)
        # on its circle to round-off (1e-12 m on a 0.05 m body), arc spacing l0 to the rounding of the count
        np.testing.assert_allclose(r[solid][row], A - want * l0, rtol=0, atol=1e-12)
        n = row.sum()
        assert n == round(2 * np.pi * (A - want * l0) / l0)
        theta = np.sort(np.arctan2(pos[solid][row, 1], pos[solid][row, 0]))
        np.testing.assert_allclose(np.diff(theta), 2 * np.pi / n, rtol=0, atol=1e-12)
    assert solid.sum() == sum(round(2 * np.pi * (A - w * l0) / l0) for _, w in rows)
    assert np.all(vel[solid] == 0)
    assert ds.attrs["wall_surface_offset_spacings"] == (0.0 if style == "mps" else 0.5)


@pytest.mark.parametrize("style, cut", [("mps", 0.5), ("sph", 0.25)])
def test_fluid_lattice_jitter_and_gap(style, cut):
    l0 = A / 5
    pos, kind, lattice = sb.body_layout(A, l0, 2, wall_style=style, jitter=0.15, seed=4)
    fluid = kind == FLUID
    off = (pos[fluid] - lattice[fluid]) / l0
    # uniform on [-0.15, 0.15] per axis: mean 0, std 0.15 / sqrt(3); for N samples the sample mean has
    # std 0.0866 / sqrt(N) and the sample std a relative std of about 0.45 / sqrt(N): 5 sigma bounds
    n = off.size
    assert np.abs(off).max() <= 0.15
    assert np.abs(off.mean()) < 5 * 0.0866 / np.sqrt(n)
    assert off.std() == pytest.approx(0.15 / np.sqrt(3), rel=5 * 0.45 / np.sqrt(n))
    # sites on the lattice (half-integer multiples of l0), fluid kept from `cut` spacings off the surface
    np.testing.assert_allclose(np.mod(lattice[fluid] / l0, 1.0), 0.5, atol=1e-9)
    d = (np.linalg.norm(pos[fluid], axis=1) - A) / l0
    assert d.min() >= cut
    # and no gap beyond it: the first spacing-thick shell holds its area's worth of particles (lattice
    # sites against a circle: within 20 %; measured 0.90-1.07 at a / l0 = 5-20)
    shell = np.count_nonzero((d >= cut) & (d < cut + 1))
    assert shell == pytest.approx(2 * np.pi * (5 + cut + 0.5), rel=0.2)
    # the box: 8 spacings of fluid beyond the surface on every side
    assert np.abs(pos[fluid]).max() / l0 == pytest.approx(5 + 8, abs=0.5 + 0.15)
    # the same seed gives the same layout; another seed another jitter
    again, _, _ = sb.body_layout(A, l0, 2, wall_style=style, jitter=0.15, seed=4)
    other, _, _ = sb.body_layout(A, l0, 2, wall_style=style, jitter=0.15, seed=5)
    assert np.array_equal(again, pos) and not np.array_equal(other[: fluid.sum()], pos[: fluid.sum()])


@pytest.mark.parametrize("builder, key, fn", [
    (sb.cylinder_in_strain, "strain_rate", analytic.cylinder_strain_velocity),
    (sb.cylinder_in_shear, "shear_rate", analytic.cylinder_shear_velocity),
])
def test_2d_fields_are_the_exact_flow(builder, key, fn):
    ds = builder(5, background_pressure=1e3)
    pos, kind, vel, flow = _arrays(ds)
    fluid = kind == FLUID
    np.testing.assert_array_equal(vel[fluid], fn(pos[fluid], radius=A, **{key: flow[key]}))
    p = ds["pressure"].values[0]
    want = analytic.body_flow_field(flow, "pressure", pos[fluid]) + 1e3
    np.testing.assert_allclose(p[fluid], want, rtol=1e-15, atol=0)
    # solid particles carry the surface pressure at their foot point
    foot, _ = analytic.surface_points(pos[~fluid], radius=A)
    np.testing.assert_allclose(p[~fluid], analytic.body_flow_field(flow, "pressure", foot) + 1e3, rtol=1e-15)
    assert "pressure" not in builder(5, pressure=False)


def test_2d_case_declares_the_cylinder_or_nothing():
    case = load_case(case_of(sb.cylinder_in_strain(5)))
    assert case["walls"][0]["surface"] == {"cylinder": {"center": [0.0, 0.0], "radius": A}}
    assert case["dimension"] == 2 and case["spacing"] == pytest.approx(A / 5)
    bare = load_case(case_of(sb.cylinder_in_strain(5, declare_surface=False)))
    assert bare["walls"][0]["surface"] is None and bare["walls"][0]["motion"] is None


@pytest.mark.parametrize("flow, builder", [("cylinder_strain", sb.cylinder_in_strain),
                                           ("cylinder_shear", sb.cylinder_in_shear)])
def test_2d_wall_row_sums_give_the_exact_forces(flow, builder):
    """The traction on the wall row (n equal arcs of 2 pi a / n) is a trigonometric polynomial of degree 3
    in theta: the row's sum is its integral to round-off (the trapezoid rule is exact below degree n)."""
    ds = builder(5)
    pos, kind, _, spec = _arrays(ds)
    wall = pos[kind == WALL]
    foot, normal = analytic.surface_points(wall, radius=A)
    trac = analytic.body_flow_traction(spec, wall)
    ds_el = 2 * np.pi * A / len(wall)
    p = analytic.body_flow_field(spec, "pressure", foot)
    force_v = (trac * ds_el).sum(axis=0)
    force_p = -(p[:, None] * normal * ds_el).sum(axis=0)
    torque = ((foot[:, 0] * trac[:, 1] - foot[:, 1] * trac[:, 0]) * ds_el).sum()
    want = analytic.body_flow_field(spec, "forces")
    scale = spec["mu"] * 1.0 * A  # mu x rate x a: the force scale per unit length
    np.testing.assert_allclose(force_v, want["viscous_force"], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(force_p, want["pressure_force"], rtol=0, atol=1e-12 * scale)
    assert torque == pytest.approx(want["torque"], rel=0, abs=1e-12 * scale * A)
    if flow == "cylinder_shear":
        assert want["torque"] == pytest.approx(-2 * np.pi * spec["mu"] * spec["shear_rate"] * A**2, rel=1e-15)


def test_sphere_layout_and_exact_forces():
    """a / l0 = 5: 314 points on the wall sphere. The Fibonacci set's equal-area bands integrate a
    smooth function of z to O(1/N^2) (midpoint rule in z) and the golden-angle spiral leaves an O(1/N)
    residue in the azimuthal moments: the drag sums are held to 2/N of the exact values."""
    ds = sb.sphere_in_stream(5)
    pos, kind, vel, spec = _arrays(ds)
    l0 = A / 5
    r = np.linalg.norm(pos, axis=1)
    wall = kind == WALL
    np.testing.assert_allclose(r[wall], A, rtol=0, atol=1e-12)
    assert wall.sum() == round(4 * np.pi * 25)
    for k in (1, 2):
        row = (kind == DUMMY) & (np.abs(r - (A - k * l0)) < 1e-12)
        assert row.sum() == round(4 * np.pi * (5 - k) ** 2)
    assert (kind == DUMMY).sum() == round(4 * np.pi * 16) + round(4 * np.pi * 9)
    fluid = kind == FLUID
    np.testing.assert_array_equal(vel[fluid], analytic.sphere_stokes_velocity(pos[fluid], stream=spec["stream"],
                                                                              radius=A))
    assert np.all(vel[~fluid] == 0)
    # nearest-neighbour spacing on the wall sphere near l0 (quasi-uniform)
    from scipy.spatial import cKDTree
    d, _ = cKDTree(pos[wall]).query(pos[wall], k=2)
    assert 0.8 < np.median(d[:, 1]) / l0 < 1.2
    foot, normal = analytic.surface_points(pos[wall], radius=A)
    n = wall.sum()
    el = 4 * np.pi * A**2 / n
    force_v = (analytic.body_flow_traction(spec, pos[wall]) * el).sum(axis=0)
    force_p = -(analytic.body_flow_field(spec, "pressure", foot)[:, None] * normal * el).sum(axis=0)
    want = analytic.body_flow_field(spec, "forces")
    scale = 6 * np.pi * spec["mu"] * A * spec["stream"][0]
    np.testing.assert_allclose(force_v, want["viscous_force"], rtol=0, atol=2 / n * scale)
    np.testing.assert_allclose(force_p, want["pressure_force"], rtol=0, atol=2 / n * scale)
    # the surface elements close: sum of n dS is zero to the same order
    assert np.linalg.norm((normal * el).sum(axis=0)) < 2 / n * 4 * np.pi * A**2


def test_sphere_case_dict_declares_a_sphere_or_nothing():
    case = case_of(sb.sphere_in_stream(5))
    assert case["walls"][0]["surface"] == {"sphere": {"center": [0.0, 0.0, 0.0], "radius": A}}
    bare = load_case(case_of(sb.sphere_in_stream(5, declare_surface=False)))
    assert bare["dimension"] == 3 and bare["walls"][0]["surface"] is None


def test_bad_layout_arguments():
    with pytest.raises(InputError, match="wall_style 'lattice' is unknown"):
        sb.body_layout(A, A / 5, 2, wall_style="lattice")
    with pytest.raises(InputError, match=r"jitter 0.5 must be in \[0, 0.5\)"):
        sb.body_layout(A, A / 5, 2, jitter=0.5)
    with pytest.raises(InputError, match="must exceed three spacings"):
        sb.cylinder_in_strain(2)
    with pytest.raises(ValueError, match="body flow 'x' is unknown"):
        analytic.body_flow_field({"flow": "x"}, "velocity", np.ones((1, 2)))
