"""Per-wall-particle status flags of a wall-shear result (CF ``flag_values`` / ``flag_meanings``).

One value per wall particle, the most serious that applies. Values below ``too_few_neighbors``
(``FAILED``) are soft: they keep their estimate. ``too_few_neighbors`` and above carry NaN, for
every method (a flagged fit's number depends on units and must not be read).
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
    # `compatible`: a term of the wall momentum balance is contradicted by the particles (warned, the default
    # too), or unknown when compatible is asked for by name (the default says it once per wall); quadratic used
    "balance_unknown": 5,
    "no_curvature": 6,          # curved wall estimated without a curvature correction; estimate kept
    # the profile varies on a scale below the fit stencil (a start-up layer thinner than it): the
    # slope of any few-spacing fit is off; kept, as the data say so only approximately (estimators.resolution)
    "under_resolved": 7,
    # the fit's own standard error exceeds a quarter of the estimate: its two-standard-error interval is
    # wider than +-50 %, so the data cannot tell it from a large error; kept (estimators.noise)
    "noise_dominated": 8,
    # the wall's facing row lies 0.1 to 0.75 spacings off its declared surface (a case mistake): every point of
    # the wall is biased the same way, so averaging does not help, unlike noise_dominated; kept (estimators.scene)
    "surface_offset": 9,
    "too_few_neighbors": 10,    # fewer fluid neighbours than fit parameters
    "rank_deficient": 11,       # the fit is singular or ill conditioned (scale-invariant condition test)
    "assumption_violated": 12,  # the data contradict the method's assumption (e.g. no-slip at the surface)
    "no_fluid": 13,             # no fluid particle within reach on the wall's fluid side
    "off_surface": 14,          # wall particle far from every declared surface (named, not projected)
    "bad_input": 15,            # the wall particle's own data is not finite, or padding
    "no_pressure": 16,          # `pressure_status` only: the snapshot has no pressure field (estimators.wall_pressure)
}
(OK, BEHIND_WALL, POOR_NORMAL, FALLBACK_RADIUS, FALLBACK_CONSTRAINED, BALANCE_UNKNOWN, NO_CURVATURE, UNDER_RESOLVED,
 NOISE_DOMINATED, SURFACE_OFFSET, TOO_FEW, RANK_DEFICIENT, ASSUMPTION_VIOLATED, NO_FLUID, OFF_SURFACE, BAD_INPUT,
 NO_PRESSURE) = (FLAGS[k] for k in FLAGS)
#: flags from which on the estimate is not trusted
FAILED = TOO_FEW


def status_attrs() -> dict:
    """CF attributes of the ``status`` variable."""
    return flag_attrs(FLAGS, "wall-shear estimate status")


def worst(*flags: np.ndarray) -> np.ndarray:
    """Element-wise most serious flag (flags are ordered by seriousness)."""
    return np.maximum.reduce([np.asarray(f, dtype=np.int8) for f in flags]).astype(np.int8)
