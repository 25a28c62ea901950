"""The colour range of wall-shear-stress maps, robust to a few outliers.

A handful of fits at a slab's end or a corner can be ten times the wall's stress (measured on the
committed SPlisHSPlasH files: about +-7e4 Pa against 4905 Pa); a colour range from the extremes
then paints the whole wall one colour. The range here is Tukey's far-out fence of the magnitudes
of the trusted estimates (status below ``too_few_neighbors``): ``Q3 + 3 IQR``, with the IQR taken
no smaller than a tenth of the median (so that a near-uniform wall, IQR about 0, is not clipped
by round-off), and never above the largest magnitude. Values beyond it are drawn at the ends of
the colour bar and counted, so a caption can say so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpsshear.estimators.status import FAILED

#: the fence's width, in interquartile ranges above the third quartile (3: Tukey's "far out")
FENCE_IQR = 3.0
#: the interquartile range is taken at least this fraction of the median magnitude
MIN_IQR_FRACTION = 0.1


@dataclass(frozen=True)
class StressRange:
    """``limit`` [Pa]: the colour range is ``[-limit, limit]``; ``clipped``: how many finite values
    lie beyond it (drawn at the bar's ends); ``largest`` [Pa]: the largest finite magnitude."""

    limit: float
    clipped: int
    largest: float

    def label(self, base: str = "wall shear stress [Pa]") -> str:
        """``base``, and when values are clipped, how many and where."""
        if not self.clipped:
            return base
        return f"{base}; {self.clipped} outlier(s) up to {self.largest:.3g} clipped to ±{self.limit:.3g}"


def stress_range(stress: np.ndarray, status: np.ndarray | None = None) -> StressRange:
    """The robust colour range of wall stresses ``stress`` (M,) [Pa] with their ``status`` (M,)
    flags (None: all trusted). Where no estimate is trusted, every finite value counts; where
    none is finite, the range is 1 Pa."""
    stress = np.asarray(stress, float)
    finite = np.isfinite(stress)
    if not finite.any():
        return StressRange(1.0, 0, float("nan"))
    magnitude = np.abs(stress[finite])
    trusted = finite if status is None else finite & (np.asarray(status) < FAILED)
    sample = np.abs(stress[trusted]) if trusted.any() else magnitude
    q1, median, q3 = np.percentile(sample, [25, 50, 75])
    fence = q3 + FENCE_IQR * max(q3 - q1, MIN_IQR_FRACTION * median)
    largest = float(magnitude.max())
    limit = min(largest, float(fence))
    if not limit > 0:
        return StressRange(1.0, 0, largest)
    return StressRange(limit, int(np.sum(magnitude > limit)), largest)
