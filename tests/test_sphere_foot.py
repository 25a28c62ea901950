"""sphere_foot_components (blocks of pairs, per-wall tables gathered per block, no frames formed) against
the frames formed explicitly (continued_frame at each foot normal): distances exact, velocity components
to round-off; one declared sphere (scalars) and osculating spheres (tables)."""

import numpy as np
import pytest

from mpsshear.geometry import base
from mpsshear.geometry.base import continued_frame, sphere_foot_components


@pytest.mark.parametrize("tables", [False, True, "outside"])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_components_are_those_along_the_continued_frames(side, tables, monkeypatch):
    monkeypatch.setattr(base, "FOOT_BLOCK", 1000)  # several blocks, the last one short
    rng = np.random.default_rng(5)
    n_walls, n_pairs = 300, 4321
    wall = np.sort(rng.integers(0, n_walls, n_pairs))
    tangent = rng.normal(size=(n_walls, 3))
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    if tables:  # osculating spheres: a centre, radius and side per wall point
        centre, radius = rng.normal(size=(n_walls, 3)), rng.uniform(0.5, 2.0, n_walls)
        # ("outside": one side for every wall point, a table of +1 or -1: the products by +1 skipped)
        sd = (rng.choice([-1.0, 1.0], n_walls) if tables is True else np.ones(n_walls)) * side
        c_p, r_p, s_p = centre[wall], radius[wall], sd[wall]
    else:
        centre, radius, sd = rng.normal(size=3), 1.3, side
        c_p, r_p, s_p = centre, radius, sd
    x = np.asfortranarray(c_p + rng.normal(size=(n_pairs, 3)))
    x[7] = c_p[7] if tables else c_p  # a sample at the centre: t1 = t0, t2 = 0
    vel = np.asfortranarray(rng.normal(size=(n_pairs, 3)))
    d, u = sphere_foot_components(x, wall, centre, radius, sd, tangent, vel)
    rel = x - c_p
    r = np.linalg.norm(rel, axis=1)
    normal = np.reshape(s_p, (-1, 1)) * rel / np.where(r > 0, r, 1.0)[:, None]
    t0 = tangent[wall]
    frames = continued_frame(t0[:, None, :], normal)
    frames[7] = [t0[7], np.zeros(3)]
    expected = np.einsum("pkd,pd->pk", frames, vel)
    np.testing.assert_array_equal(d, s_p * (r - r_p))
    # round-off: a few dozen operations of size |v| each, divided by |t1| >= 0.01 here
    assert np.all(np.linalg.norm(t0 - np.einsum("pd,pd->p", t0, normal)[:, None] * normal, axis=1)[r > 0] > 0.01)
    assert np.abs(u - expected).max() <= 1e-12 * np.abs(vel).max()
    assert np.isfinite(u).all()
    d2, u2 = np.empty(n_pairs), np.empty((n_pairs, 2))
    assert sphere_foot_components(x, wall, centre, radius, sd, tangent, vel, out=(d2, u2))[0] is d2
    np.testing.assert_array_equal(u2, u)


def test_samples_and_velocities_given_as_rows_are_the_same_numbers(monkeypatch):
    """``offset`` (the samples as point[wall] + offset) and ``velocity_rows`` (the velocities as rows of a
    table), formed block by block: the same bits as forming the arrays first."""
    monkeypatch.setattr(base, "FOOT_BLOCK", 777)
    rng = np.random.default_rng(6)
    n_walls, n_fluid, n_pairs = 200, 900, 3000
    wall = np.sort(rng.integers(0, n_walls, n_pairs))
    point = rng.normal(size=(n_walls, 3))
    tangent = rng.normal(size=(n_walls, 3))
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    offset = np.asfortranarray(rng.normal(size=(n_pairs, 3)))
    table = np.asfortranarray(rng.normal(size=(n_fluid, 3)))
    rows = rng.integers(0, n_fluid, n_pairs)
    centre, radius, sd = rng.normal(size=(n_walls, 3)), rng.uniform(0.5, 2.0, n_walls), rng.choice([-1.0, 1.0], n_walls)
    x = np.asfortranarray(point[wall] + offset)
    d0, u0 = sphere_foot_components(x, wall, centre, radius, sd, tangent, np.asfortranarray(table[rows]))
    d1, u1 = sphere_foot_components(point, wall, centre, radius, sd, tangent, table, offset=offset, velocity_rows=rows)
    np.testing.assert_array_equal(d1, d0)
    np.testing.assert_array_equal(u1, u0)


@pytest.mark.parametrize("tables", [False, True])
def test_tangential_coordinates_in_the_same_pass_are_along_tables(tables, monkeypatch):
    """``along``: the offsets' components along the wall points' two tangents, formed in the foot pass,
    are the bits of :func:`along_table` (the same products summed in the same order); d and u unchanged;
    the base Surface's generic path writes the same numbers."""
    monkeypatch.setattr(base, "FOOT_BLOCK", 613)
    rng = np.random.default_rng(7)
    n_walls, n_fluid, n_pairs = 150, 700, 2500
    wall = np.sort(rng.integers(0, n_walls, n_pairs))
    point = rng.normal(size=(n_walls, 3))
    tangents = base.coordinate_frame(base.unit(rng.normal(size=(n_walls, 3))))
    offset = np.asfortranarray(rng.normal(size=(n_pairs, 3)))
    table = np.asfortranarray(rng.normal(size=(n_fluid, 3)))
    rows = rng.integers(0, n_fluid, n_pairs)
    if tables:
        centre, radius, sd = rng.normal(size=(n_walls, 3)), rng.uniform(0.5, 2.0, n_walls), np.ones(n_walls)
    else:
        centre, radius, sd = rng.normal(size=3), 1.1, -1.0
    s = np.full((n_pairs, 2), np.nan)
    d1, u1 = sphere_foot_components(point, wall, centre, radius, sd, tangents[:, 0], table, offset=offset,
                                    velocity_rows=rows, along=(s, tangents[:, 1]))
    d0, u0 = sphere_foot_components(point, wall, centre, radius, sd, tangents[:, 0], table, offset=offset,
                                    velocity_rows=rows)
    np.testing.assert_array_equal(s, base.along_table(tangents, offset, wall))
    np.testing.assert_array_equal(d1, d0)
    np.testing.assert_array_equal(u1, u0)
    # against the plain dot products: a sum of 3 products, round-off of a few ulps of |offset|
    assert np.abs(s - np.einsum("pkd,pd->pk", tangents[wall], offset)).max() <= 4e-16 * 3 * np.abs(offset).max()
    if not tables:  # a declared sphere answers through its surface, the base class through along_table
        from mpsshear.geometry.sphere import Sphere
        sphere = Sphere(centre, radius, sd)
        s2 = np.full((n_pairs, 2), np.nan)
        sphere.sample_components(None, None, wall, point, None, tangents, table, offset=offset,
                                 velocity_rows=rows, along=s2)
        np.testing.assert_array_equal(s2, s)
        s3 = np.full((n_pairs, 2), np.nan)
        base.Surface.sample_components(sphere, None, np.zeros(n_pairs, int), wall, point, np.zeros((n_walls, 3)),
                                       tangents, table, offset=offset, velocity_rows=rows, along=s3)
        np.testing.assert_array_equal(s3, s)
