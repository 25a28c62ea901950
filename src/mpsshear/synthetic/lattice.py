"""The generic layout machinery of the synthetic scenes: the layout and wall-style names and their
check, the uniform jitter of lattice particles and the repulsion relaxation of random ones.

Points are (N, d) arrays [m]; offsets and jitters are in spacings ``l0``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from mpsshear.errors import InputError

LAYOUTS = ("lattice", "jittered", "relaxed", "rings")
WALL_STYLES = {"mps": 0.0, "sph": 0.5}  # style -> surface offset beyond the first wall row, in spacings


def _check(layout: str, wall_style: str, jitter: float) -> None:
    if layout not in LAYOUTS:
        raise InputError(f"synthetic layout {layout!r} is unknown: use one of {', '.join(LAYOUTS)}")
    if wall_style not in WALL_STYLES:
        raise InputError(f"synthetic wall_style {wall_style!r} is unknown: use one of {', '.join(WALL_STYLES)}")
    if not 0.0 <= jitter < 0.5:
        raise InputError(f"synthetic jitter {jitter!r} must be in [0, 0.5) spacings")


def _relax(points: np.ndarray, spacing: float, box: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           periodic: np.ndarray, iterations: int = 30, rng=None) -> np.ndarray:
    """Push random points (N, d) apart until they are roughly ``spacing`` apart (vectorised pairs).

    ``box`` (d,) [m] is the period on axes where ``periodic`` is True; ``lo``/``hi`` clamp the
    other axes. Each iteration moves both particles of every pair closer than ``spacing`` apart by
    part of the overlap.
    """
    x = points.copy()
    d = x.shape[1]
    # cKDTree needs a box on every axis: the non-periodic ones get one far larger than the data
    tree_box = np.where(periodic, box, 4.0 * (hi - lo) + 10.0 * spacing)
    for _ in range(iterations):
        shifted = np.where(periodic, np.mod(x - lo, box), x - lo + 0.5 * tree_box)
        shifted = np.where(periodic, shifted, np.clip(shifted, 0.0, tree_box * (1 - 1e-12)))
        tree = cKDTree(shifted, boxsize=tree_box)
        pairs = tree.query_pairs(spacing, output_type="ndarray")
        if len(pairs) == 0:
            break
        i, j = pairs[:, 0], pairs[:, 1]
        disp = x[j] - x[i]
        disp = np.where(periodic, disp - box * np.round(disp / np.where(periodic, box, 1.0)), disp)
        r = np.linalg.norm(disp, axis=1)
        r = np.maximum(r, 1e-9 * spacing)
        push = (0.25 * (spacing - r) / r)[:, None] * disp
        move = np.zeros_like(x)
        for k in range(d):
            move[:, k] = np.bincount(j, push[:, k], len(x)) - np.bincount(i, push[:, k], len(x))
        x = x + move
        x = np.where(periodic, lo + np.mod(x - lo, box), np.clip(x, lo, hi))
    return x


def _jitter(points: np.ndarray, jitter: float, spacing: float, rng) -> np.ndarray:
    if jitter <= 0:
        return points
    return points + rng.uniform(-jitter, jitter, size=points.shape) * spacing
