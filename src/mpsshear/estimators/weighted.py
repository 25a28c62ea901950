"""``weighted``: kernel-weighted quadratic least squares.

Formula: as ``quadratic`` (same samples, d and relative velocity), each sample weighted by the
Wendland C2 kernel ``w = (1 - q)^4 (1 + 4 q)``, q = distance / radius; fit
``u = a + b d + c d^2``, shear rate ``b``. Default radius 4 spacings.

When it fits: disordered or noisy layouts where a wider neighbourhood is needed for conditioning
but near samples should dominate (the truncation error of the profile falls with the weight of the
far samples).
"""

from mpsshear.estimators.profile import FitSpec, basis_quadratic, run, wendland
from mpsshear.estimators.quadratic import spec_for

DEFAULT_RADIUS = 4.0  # spacings
DEFAULT_FALLBACK = ("radius", "constrained")
SPEC = FitSpec(basis=basis_quadratic, slope_column=1, intercept=True, weight=wendland)


def estimate(scene, *, radius, fallback, intercept=None, max_condition=None):
    return run(scene, spec_for(intercept, max_condition, SPEC), radius, fallback)
