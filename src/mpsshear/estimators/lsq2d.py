"""``lsq2d``: a quadratic fit in the normal AND tangential coordinates.

Formula: samples as ``quadratic``; fit ``u = a + b d + c d^2 + e s + f s d + g s^2`` (3D: both
tangential coordinates, 10 terms); the wall shear rate is ``b``, the normal slope at the wall point
itself (s = 0). Default radius 4 spacings.

When it fits: flows that vary along the wall (separation, corners, truncated neighbourhoods at
the end of a wall): it relaxes the paper's ``du/dt << du/dn`` assumption, at the price of more
neighbours and a higher variance under noise.
"""

from mpsshear.estimators.profile import FitSpec, basis_tangential, run
from mpsshear.estimators.quadratic import spec_for

DEFAULT_RADIUS = 4.0  # spacings
DEFAULT_FALLBACK = ("radius", "constrained")
SPEC = FitSpec(basis=basis_tangential, slope_column=1, intercept=True, tangential=True)


def estimate(scene, *, radius, fallback, intercept=None, max_condition=None):
    return run(scene, spec_for(intercept, max_condition, SPEC), radius, fallback)
