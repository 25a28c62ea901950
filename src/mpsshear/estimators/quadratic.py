"""``quadratic`` (default): the paper's quadratic regression, made robust.

Formula: over the fluid within the radius of the wall SURFACE point, ``d_j`` is the exact signed
distance to the wall surface (declared plane or cylinder; otherwise along the estimated normal
from the offset surface) and ``u_j = (v_j - V_wall(x_j)) . t_j`` the velocity relative to the
wall's rigid motion evaluated at the sample, along the tangent at the sample's own foot point. Fit
``u = a + b d + c d^2`` (``intercept="free"``, the default) or ``u = b d + c d^2``
(``intercept="no_slip"``); the wall shear rate is ``b``. 3D: both tangential components at once.

When it fits: everywhere the flow is smooth over a few spacings normal to the wall and its
tangential variation is weak (otherwise ``lsq2d``). The free intercept makes the slope at the
declared surface exact for any steady channel profile even when the solver's effective no-slip
point is shifted (the stress is linear across a channel), while a no-slip intercept is biased by
about shift / (distance of the first fluid layer), not shift / half-width: 14-18 % for a shift of 0.1
spacing at resolutions 20 and 40 (measured, section 3a). On a declared cylinder the fit is made
curvature-aware: ``R u / r`` against ``eta = (R / r)^2 - 1`` (steady flow there has ``r^2 tau``
constant, so this profile is exact for it, as ``u(d)`` is for channels), and the shear rate is
``side / R (Y(0) - 2 dY/deta)``. A singular or ill-conditioned fit falls back to a larger radius, then to
the no-slip fit, and is flagged. Default radius 3.6 spacings, measured (benchmarks/bench_estimators.py,
section 3b): on lattices and rings it sees the same three normal layers as 3.1 spacings, so the
truncation error of unsteady or curved profiles is the same (4.1 spacings adds a fourth layer and
multiplies it by 1.4, pushing the reference solver's start-up channel past 5 % in the analyze
tests), while its wider tangential reach cuts the rms error under 1 % velocity noise 2.5-fold
(24 % -> 10 % at resolution 20). Steady channel and Taylor-Couette profiles are exact at any radius.
For noisy data pass ``radius_spacings=5`` or more and read ``std_error``.
"""

from mpsshear.errors import EstimatorError
from mpsshear.estimators.profile import FitSpec, _constrained, basis_quadratic, run

DEFAULT_RADIUS = 3.6  # spacings (clear of lattice distances: sqrt(13) = 3.606, 3.5; rounding must not decide)
DEFAULT_FALLBACK = ("radius", "constrained")
SPEC = FitSpec(basis=basis_quadratic, slope_column=1, intercept=True)
INTERCEPTS = ("free", "no_slip")


def spec_for(intercept=None, max_condition=None, base=SPEC):
    intercept = intercept or "free"
    if intercept not in INTERCEPTS:
        raise EstimatorError(f"wall_shear intercept={intercept!r} is unknown: use 'free' or 'no_slip'")
    spec = base if intercept == "free" else _constrained(base)
    if max_condition is not None:
        spec = FitSpec(**{**spec.__dict__, "max_condition": float(max_condition)})
    return spec


def estimate(scene, *, radius, fallback, intercept=None, max_condition=None):
    return run(scene, spec_for(intercept, max_condition), radius, fallback)
