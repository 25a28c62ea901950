"""Per-wall-particle status flags of a wall-shear result (CF ``flag_values`` / ``flag_meanings``).

One value per wall particle, the most serious that applies. Values up to ``behind_wall`` keep
their estimate; ``too_few_neighbors`` and above carry NaN (except the ``paper`` method, which keeps
its number as the source paper did, but flagged).
"""

from __future__ import annotations

import numpy as np

from mpsshear.datamodel import flag_attrs

#: name -> value, in order of increasing seriousness
FLAGS = {
    "ok": 0,                    # fit as requested, well conditioned
    "behind_wall": 1,           # some fluid neighbours lie behind the wall surface (d < 0); kept in the fit
    "poor_normal": 2,           # estimated normal of low quality (corner, clutter); estimate kept
    "fallback_radius": 3,       # the first fit failed; a larger radius was used
    "fallback_constrained": 4,  # a no-slip-constrained intercept was used (after the larger radius failed)
    "too_few_neighbors": 5,     # fewer fluid neighbours than fit parameters
    "rank_deficient": 6,        # the fit is singular or ill conditioned (condition above max_condition)
    "no_fluid": 7,              # no fluid particle within the search radius
    "bad_input": 8,             # the wall particle's own data is not finite, or padding
}
OK, BEHIND_WALL, POOR_NORMAL, FALLBACK_RADIUS, FALLBACK_CONSTRAINED, TOO_FEW, RANK_DEFICIENT, NO_FLUID, BAD_INPUT = (
    FLAGS[k] for k in FLAGS)
#: flags from which on the estimate is not trusted
FAILED = TOO_FEW


def status_attrs() -> dict:
    """CF attributes of the ``status`` variable."""
    return flag_attrs(FLAGS, "wall-shear estimate status")


def worst(*flags: np.ndarray) -> np.ndarray:
    """Element-wise most serious flag (flags are ordered by seriousness)."""
    return np.maximum.reduce([np.asarray(f, dtype=np.int8) for f in flags]).astype(np.int8)
