"""``linear``: the first-order baseline from the nearest fluid layer.

Formula: samples as ``quadratic``; keep those in the nearest layer (``d`` within half a spacing of
the smallest positive d around the wall particle); fit the line through the no-slip point,
``u = b d`` (``b = sum u d / sum d^2``); the shear rate is ``b``. Default radius 2.1 spacings.

When it fits: as a cheap baseline. Its error is first order (about ``d1 / (2 h)`` relative on a
channel of half-width h), and it is biased wherever the no-slip point is not the surface: there
the wall particles are flagged ``assumption_violated`` (the free intercept of a quadratic fit at
the same wall particles is many standard errors from zero, :func:`~mpsshear.estimators.scene.no_slip_test`).
"""

import numpy as np

from mpsshear.estimators.profile import FitSpec, basis_linear, run
from mpsshear.estimators.scene_flags import flag_no_slip

DEFAULT_RADIUS = 2.1  # spacings
DEFAULT_FALLBACK = ("radius",)


def _nearest_layer(samples, scene, g, m):
    d = samples.d
    positive = d > 0
    d_min = np.full(m, np.inf)
    np.minimum.at(d_min, g[positive], d[positive])
    return positive & (d <= d_min[g] + 0.5 * scene.spacing)


SPEC = FitSpec(basis=basis_linear, slope_column=0, intercept=False, select=_nearest_layer, order=1)


def estimate(scene, *, radius, fallback, intercept=None, max_condition=None):
    # the line through the no-slip point: flagged where the data contradict it (scene.no_slip_test)
    return flag_no_slip(scene, run(scene, SPEC, radius, fallback), radius)
