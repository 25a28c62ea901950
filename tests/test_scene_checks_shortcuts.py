"""Shortcuts of the scene build and the checks before it give the plain ways' answers (issue 18, speed, round 2).

The spacing check's bounded window search and its early verdict, the facing test's reuse of the first
candidate search for refined normals, the 3D surface elements from pairs in hand: each against the
computation it replaces, exactly (the same numbers, or the same verdict and message).
"""

import re

import numpy as np
import pytest

from mpsshear import geometry
from mpsshear.errors import EstimatorError
from mpsshear.geometry import rows
from mpsshear.geometry.base import unit
from mpsshear.geometry.sphere import sphere_points
from mpsshear.neighbors import SPACING_RATIO, check_spacing, make_box, pairs_self
from mpsshear.neighbors import spacing as spacing_mod


def _jittered_cube(n: int, s: float, jitter: float, seed: int) -> np.ndarray:
    g = np.arange(n) * s
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return grid + np.random.default_rng(seed).uniform(-jitter * s, jitter * s, grid.shape)


def test_bounded_windows_give_the_unbounded_median_or_inf():
    pts = _jittered_cube(45, 0.01, 0.15, 1)  # 91k points: the windowed path
    full = spacing_mod._windowed_spacing(pts)
    assert spacing_mod._windowed_spacing(pts, bound=1.5 * 0.01) == full  # the median within the bound: exact
    assert spacing_mod._windowed_spacing(pts, bound=0.5 * full) == np.inf  # beyond it: inf, never a wrong number


def test_early_verdict_is_the_full_verdict_across_the_band_edges():
    """Declared spacings just inside and outside both ends of the band: the early verdict raises exactly
    where the full measurement does, with its message (the measured distance in full); where it passes it
    returns NaN or the full measurement itself."""
    pts = _jittered_cube(45, 0.01, 0.15, 2)
    measured = check_spacing(pts, 0.01)
    lo, hi = SPACING_RATIO
    for spacing in (0.01, measured / hi * (1 - 1e-6), measured / hi * (1 + 1e-6), measured / lo * (1 - 1e-6),
                    measured / lo * (1 + 1e-6)):
        full_error = None
        try:
            check_spacing(pts, spacing)
        except EstimatorError as err:
            full_error = str(err)
        if full_error is None:
            got = check_spacing(pts, spacing, verdict_only=True)
            assert np.isnan(got) or got == measured
        else:
            with pytest.raises(EstimatorError, match=re.escape(full_error)):
                check_spacing(pts, spacing, verdict_only=True)
    assert np.isnan(check_spacing(pts, 0.01, verdict_only=True))  # a clear pass stops before the last window


@pytest.mark.parametrize("periodic", [False, True])
def test_facing_with_refined_normals_reuses_the_first_search(periodic):
    """Normals turned by small angles (most below the slack, some above) after a first facing test: the
    reused candidates give the mask of a fresh test, to the bit; two solid rows behind the wall, a few
    solids placed right at the edge of the shadow region."""
    rng = np.random.default_rng(4)
    s = 0.01
    g = np.arange(30) * s
    wall = np.c_[np.repeat(g, 30), np.tile(g, 30), np.zeros(900)] + rng.uniform(-0.1 * s, 0.1 * s, (900, 3))
    normal = unit(np.c_[rng.normal(0, 0.02, (900, 2)), np.ones(900)])
    edge = wall[::7] + np.c_[0.74 * s * np.ones(129), np.zeros(129), 0.52 * s * np.ones(129)]  # near the region's edge
    solid = np.concatenate([wall, wall - [0, 0, s], wall - [0, 0, 2 * s], edge])
    box = make_box({"x": [-0.5 * s, 29.5 * s]} if periodic else {}, 3)
    searched = {}
    first = geometry.facing_mask(wall, normal, solid, s, box=box, searched=searched)
    again = np.flatnonzero(first)
    turned = unit(normal[again] + rng.normal(0, 0.012, (len(again), 3)))
    moved = np.linalg.norm(1.05 * s * (turned - normal[again]), axis=1)
    assert np.any(moved < rows.FACING_SLACK * s) and np.any(moved >= rows.FACING_SLACK * s)
    got = geometry.facing_mask(wall[again], turned, solid, s, box=box, searched=searched, rows=again)
    want = geometry.facing_mask(wall[again], turned, solid, s, box=box)
    np.testing.assert_array_equal(got, want)
    assert not first.all() and not want.all()  # the edge solids shadow some: the test can fail


@pytest.mark.parametrize("layout", ["sphere", "lattice"])
def test_3d_surface_elements_from_pairs_are_the_k_nearest_ones(layout):
    """The areas from pairs in hand (same-body pairs within 3.5 spacings) are those of the k-nearest query,
    to the bit: a jittered sphere row, and a plain lattice where the fourth nearest ties."""
    s = 0.01
    if layout == "sphere":
        pts = 20 * s * sphere_points(2500)
    else:
        g = np.arange(20) * s
        pts = np.c_[np.repeat(g, 20), np.tile(g, 20), np.zeros(400)]
    pts = np.concatenate([pts, [[1.0, 1.0, 1.0]]])  # an isolated point: spacing^2
    tangents = np.tile(np.eye(3)[:2], (len(pts), 1, 1))
    body = np.zeros(len(pts), int)
    want = geometry.surface_elements(pts, tangents, body, s)
    got = geometry.surface_elements(pts, tangents, body, s, pairs=pairs_self(pts, 3.5 * s))
    np.testing.assert_array_equal(got, want)
    assert got[-1] == s ** 2
