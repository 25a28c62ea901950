"""The shortcuts of the speed work (issue 18) give the answers of the long ways: the shared gather of a
scene is the gather made afresh, the per-sample frames of an osculating sphere are
:func:`mpsshear.geometry.continued_frame`'s, and the 3D extent check on a sample refuses and passes
what the whole array does."""

from __future__ import annotations

import numpy as np
import pytest

from mpsshear import geometry
from mpsshear.datamodel import DUMMY, FLUID, WALL
from mpsshear.errors import EstimatorError
from mpsshear.estimators import gather as gather_mod
from mpsshear.estimators.scene import build_scene
from mpsshear.estimators.wall_shear import _check_3d_extent
from mpsshear.neighbors import make_box

L0 = 1e-3
A = 12 * L0


def _sphere_scene():
    """An undeclared sphere a = 12 l0 in a jittered lattice (about 36k particles), Stokes-like shear."""
    rng = np.random.default_rng(3)
    g = np.arange(-17, 18) * L0
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    fluid = lattice[np.linalg.norm(lattice, axis=1) >= A + L0 - 1e-12]
    fluid = fluid + rng.uniform(-0.1, 0.1, fluid.shape) * L0
    rows = []
    for k in range(3):
        n = int(round(4 * np.pi * (A - k * L0) ** 2 / L0**2))
        i = np.arange(n) + 0.5
        z = 1 - 2 * i / n
        phi = np.pi * (1 + 5**0.5) * i
        rows.append((A - k * L0) * np.column_stack([np.sqrt(1 - z**2) * np.cos(phi), np.sqrt(1 - z**2) * np.sin(phi), z]))
    pos = np.concatenate([fluid, *rows])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(rows[0]), WALL),
                           np.full(len(rows[1]) + len(rows[2]), DUMMY)]).astype(np.int8)
    vel = np.zeros_like(pos)
    r = np.linalg.norm(fluid, axis=1)
    vel[: len(fluid), 0] = 1e-3 * (1 - A / r)  # slip-free at the sphere, any smooth field will do
    case = {"dimension": 3, "walls": [{"name": "ball", "surface": None, "motion": None}], "periodic": {}}
    return build_scene(pos, vel, kind, case, spacing=L0, box=make_box(None, 3), search_radius=6 * L0,
                       wall_offset=0.0)


def _same(a, b):
    """The same samples to the bit, pair by pair: each pair (wall, fluid) once, with the same numbers (the
    order of the pairs within one wall is the search's and not compared; both are grouped by wall)."""
    assert np.all(np.diff(a.wall) >= 0) == np.all(np.diff(b.wall) >= 0)
    oa, ob = np.lexsort((a.fluid, a.wall)), np.lexsort((b.fluid, b.wall))
    for name in ("wall", "fluid", "d", "s", "u", "distance", "displacement", "rho"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x[oa], y[ob], err_msg=name)


def test_shared_gather_is_the_fresh_gather_and_keyed_by_radius():
    """One search per scene: later requests within its walls and reach are its subsets, pair for pair the
    samples a fresh search gives; beyond its reach a fresh search, kept only when it covers as many walls."""
    scene = _sphere_scene()
    walls = np.flatnonzero(~scene.bad)
    first = gather_mod.gather(scene, np.full(len(walls), 4.5 * L0), walls, centre="surface", tangential=True)
    again = gather_mod.gather(scene, 4.5 * L0, walls, centre="surface", tangential=True)
    assert again is first  # the same samples handed out again
    _same(first, gather_mod._gather(scene, 4.5 * L0, walls, "surface", True))
    other = gather_mod.gather(scene, 3.6 * L0, walls, centre="surface", tangential=True)
    assert other is not first and len(other.d) < len(first.d)
    _same(other, gather_mod._gather(scene, 3.6 * L0, walls, "surface", True))
    plain = gather_mod.gather(scene, 3.6 * L0, walls, centre="surface", tangential=False)
    assert plain.s is None
    _same(plain, gather_mod._gather(scene, 3.6 * L0, walls, "surface", False))
    # some walls, each its own radius: the subset grouped as asked
    some = walls[::3]
    radii = np.where(np.arange(len(some)) % 2, 2.5 * L0, 4.0 * L0)
    part = gather_mod.gather(scene, radii, some, centre="surface", tangential=True)
    assert set(np.unique(part.wall)) <= set(some) and np.all(np.diff(part.wall) >= 0)
    _same(part, gather_mod._gather(scene, radii, some, "surface", True))
    assert gather_mod.gather(scene, 4.5 * L0, walls[:-1], centre="surface", tangential=True) is not other
    # beyond the kept reach: searched afresh (a fallback's wider radius), the kept search still serving
    wide = gather_mod.gather(scene, 5.0 * L0, walls[:10], centre="surface", tangential=True)
    _same(wide, gather_mod._gather(scene, 5.0 * L0, walls[:10], "surface", True))
    assert gather_mod.gather(scene, 4.5 * L0, walls, centre="surface", tangential=True) is first


def test_first_gather_searches_to_the_scene_reach():
    """With ``gather_reach`` set, the first request searches that far once; the request's own samples are
    those of a fresh search at its radius, and a wider request within the reach is a subset too."""
    scene = _sphere_scene()
    scene.gather_reach = 5.0 * L0
    walls = np.flatnonzero(~scene.bad)
    small = gather_mod.gather(scene, 3.0 * L0, walls, tangential=False)
    _same(small, gather_mod._gather(scene, 3.0 * L0, walls, "surface", False))
    kept_walls, reach, kept, _ = scene.samples_cache["surface"]
    assert reach == 5.0 * L0 and np.array_equal(kept_walls, walls) and kept.distance.max() < 5.0 * L0
    assert gather_mod.gather(scene, 5.0 * L0, walls) is kept
    _same(gather_mod.gather(scene, 4.2 * L0, walls), gather_mod._gather(scene, 4.2 * L0, walls, "surface", True))


def test_osculating_sphere_frames_are_the_continued_frame():
    scene = _sphere_scene()
    assert scene.sphere_radius is not None and np.isfinite(scene.sphere_radius).sum() > 0.9 * scene.n_walls
    sam = gather_mod.gather(scene, 3.6 * L0, tangential=False)
    ball = np.isfinite(scene.sphere_radius[sam.wall])
    x = scene.point[sam.wall] + sam.displacement
    rel = x - scene.sphere_center[sam.wall]
    r = np.linalg.norm(rel, axis=1)
    n = scene.sphere_side[sam.wall][:, None] * rel / r[:, None]
    t = geometry.continued_frame(scene.tangents[sam.wall], n)
    v = scene.fluid_velocity[sam.fluid]
    u_ref = np.einsum("pkd,pd->pk", t, v)
    d_ref = scene.sphere_side[sam.wall] * (r - scene.sphere_radius[sam.wall])
    # the same formulas term by term: equal to round-off of the dot products (|u| <= |v| <= 1e-3 m/s)
    np.testing.assert_allclose(sam.u[ball], u_ref[ball], rtol=0, atol=8 * np.finfo(float).eps * 1e-3)
    np.testing.assert_array_equal(sam.d[ball], d_ref[ball])


def test_extent_check_on_a_sample_answers_as_the_whole_array():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 1, (1, 50_000, 3))
    pos[0, :, 2] = 0.25
    with pytest.raises(EstimatorError) as err:
        _check_3d_extent(pos)
    assert str(err.value) == ("dimension 3 but every particle has z = 0.25: the data are 2D; set dimension 2 "
                              "(--dimension 2 or 'dimension': 2 in the case file)")
    pos[0, 7, 2] = 0.75  # one particle off the sample's stride lifts the slice: not 2D data
    _check_3d_extent(pos)
    pos[0, 7, 2] = np.nan  # a NaN row is ignored, as by the whole-array check
    with pytest.raises(EstimatorError):
        _check_3d_extent(pos)
    _check_3d_extent(rng.uniform(0, 1, (1, 50_000, 3)))
