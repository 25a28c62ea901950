"""The ``under_resolved`` soft flag: the wall profile varies on a scale below the fit stencil.

Every method reads the wall slope from a few spacings of fluid. When the flow's boundary layer is
thinner than that (a start-up layer about one spacing thick, or the start-up front just arriving
at a wall at rest, where the velocity is tiny and rises steeply away from the wall), no low-order
fit of those spacings gives the slope at the wall, and the number looks as right as any other.

Criterion, decided from the data at each wall particle (not from the time or the case), the same
for every method: a cubic ``u = a + b x + c x^2 + e x^3`` in ``x = d / r`` fitted over
:data:`RADIUS` spacings (on declared or estimated cylinders in the curvature-aware variables of
:func:`mpsshear.estimators.profile.fit_once`, in which steady Taylor-Couette flow is linear);
the indicator is ``|e| / |b|``, the cubic term over the stencil relative to the slope. It is zero
on every steady exact field (Couette and Taylor-Couette are linear, Poiseuille quadratic in these
variables) whatever the resolution. Threshold: see :data:`THRESHOLD`. Not counted: a cubic term
within :data:`SIGNIFICANCE` standard errors of zero (noise), wall particles whose geometry is in
doubt (``poor_normal``, an uncorrected curved 3D wall: their own flag says so), and the surface
sample points of geometry walls (unmeasured: see :func:`flag`).

Measured (2026-12-16, ``benchmarks/measure_under_resolved.py`` on the full study's cached solver
runs, 53 cases without the Fig. 6 runs, every method's ``ok`` estimates counted as the study counts
them). Reference-solver Poiseuille (resolutions 20 / 40 / 100, a = 0.1-10, both schemes; 40,544
``ok`` estimates): the 784 more than 50 % off (resolution 20 at t = 0.1 s, the layer one spacing
thick; the data agree with the exact start-up field to 1-2 % there) have indicator 0.558 or more,
the estimates less than 10 % off 0.222 at the 95th and 0.453 at the 99th percentile. At 0.5 the
flag takes 0.8 % of those good estimates and the largest unflagged error is 41.5 %; at 0.3 it would
take 2.6 % and leave 26.5 %. Other candidates measured there separate less well (the slope's
disagreement between 3.6 and 4.6 spacings, the slope's standard error over the slope).

What it does not catch: the Taylor-Couette outer wall at t = 0.25-0.35 s (estimates 100-543 % off).
There the solver's flow itself is not the axisymmetric start-up: at resolution 40, omega = 50,
t = 0.25 s its azimuthal velocity 1-2.5 spacings from the outer wall runs from -0.005 to +0.008
m/s around the ring (exact 0.002 m/s), so the wall stress varies from -4.3 to +4.5 Pa around it
(exact 0.97 Pa). The local profile is smooth (fits at 3.1-5.4 spacings agree, small standard
errors) and every method reads it right; no per-particle test of the data can tell it from a real
non-axisymmetric flow.
"""

from __future__ import annotations

import numpy as np

from mpsshear.estimators import status as st
from mpsshear.estimators.gather import gather
from mpsshear.estimators.profile import FitSpec, basis_cubic, cylinder_walls, fit_once, fit_status
from mpsshear.estimators.scene import POOR_NORMAL_QUALITY

#: [spacings] the indicator's fit radius: five normal layers on a lattice, a well-posed cubic
RADIUS = 4.6
#: the indicator above which a trusted estimate is ``under_resolved`` (measured: see the module doc;
#: between the good estimates' 99th percentile, 0.453, and the smallest of the bad, 0.558)
THRESHOLD = 0.5
#: a cubic term smaller than this many of its standard errors (from the residuals) does not count
SIGNIFICANCE = 3.0


SPEC = FitSpec(basis=basis_cubic, slope_column=1, intercept=True)
#: where a fit over the same samples kept the indicator's own fit (:func:`keep`): ``scene.samples_cache[KEPT]``
KEPT = "indicator_fit"


def shares(scene, walls: np.ndarray, reach: float) -> bool:
    """Whether a fit of the surface-centred samples of ``walls`` within ``reach`` [m] sees the indicator's own
    samples in its variables (``d / reach``): the indicator's walls (every good one, in order), its radius, and
    no wall the indicator fits in the cylinder variables. Such a fit can give the indicator's cubic as a
    second fit on its columns ``1, d, d^2, d^3`` (the 3D pressure fit: :func:`keep`)."""
    walls = np.asarray(walls)
    good = np.flatnonzero(~scene.bad)
    return (reach == RADIUS * scene.spacing and len(walls) == len(good) and np.array_equal(walls, good)
            and not cylinder_walls(scene, SPEC, walls)[0].any())


def keep(scene, walls: np.ndarray, u: np.ndarray, fit) -> None:
    """Keep ``fit`` (a :class:`~mpsshear.estimators.lsq.Fit` of the samples' velocities ``u`` against
    ``1, d, d^2, d^3`` over the samples :func:`shares` accepted) as the indicator's fit, for the samples
    whose velocity array is ``u`` itself (the scene's one search: a later gather serving other samples
    serves another array)."""
    scene.samples_cache[KEPT] = (np.asarray(walls), u, fit)


def _cubic_fit(scene, walls: np.ndarray) -> dict:
    """The indicator's cubic at ``walls``: the kept fit where the same samples were fitted (:func:`keep`),
    else :func:`fit_once` (the condition read only through the status: exact where it decides)."""
    radius = np.full(len(walls), RADIUS * scene.spacing)
    kept = scene.samples_cache.get(KEPT)
    if kept is not None and np.array_equal(kept[0], walls):
        if gather(scene, radius, walls, centre="surface", tangential=False).u is kept[1]:
            fit = kept[2]
            return {"coefficients": fit.coef, "coefficient_std": fit.std_error,
                    "status": fit_status(fit, SPEC.max_condition)}
    return fit_once(scene, SPEC, walls, radius, exact_condition=False)


def indicator(scene) -> np.ndarray:
    """(M,) ``|e| / |b|`` of the cubic fit at every wall particle of ``scene``; 0 where it does not fit,
    where ``e`` is within :data:`SIGNIFICANCE` standard errors of zero, and where the geometry is in
    doubt (``poor_normal``, an uncorrected curved 3D wall: those flags say so). The cubic fit is the one the 3D
    pressure fit kept where it read the same samples (:func:`keep`; to round-off the same), else its own."""
    m = scene.n_walls
    out = np.full(m, np.nan)
    walls = np.flatnonzero(~scene.bad)
    if not len(walls):
        return out
    res = _cubic_fit(scene, walls)
    coef = res["coefficients"]  # (M, 4, k)
    b = np.linalg.norm(coef[:, 1, :], axis=-1)
    e = np.linalg.norm(coef[:, 3, :], axis=-1)
    e_std = np.linalg.norm(res["coefficient_std"][:, 3, :], axis=-1)
    # a cubic term within SIGNIFICANCE standard errors of zero is noise, not a thin layer (noisy SPH data)
    good = (res["status"] < st.FAILED) & (e > SIGNIFICANCE * e_std)
    # where the geometry is in doubt (a corner, an uncorrected curved 3D wall) its own flag says so
    if scene.normal_estimated is not None:
        good &= ~(scene.normal_estimated[walls] & (scene.normal_quality[walls] > POOR_NORMAL_QUALITY))
    if scene.curvature_uncorrected is not None:
        good &= ~scene.curvature_uncorrected[walls]
    with np.errstate(divide="ignore", invalid="ignore"):
        out[walls] = np.where(good, e / b, 0.0)
    return out


def flag(scene, out: dict) -> dict:
    """``out`` with ``under_resolved`` on its trusted estimates whose :func:`indicator` exceeds
    :data:`THRESHOLD` (the number kept: a soft flag)."""
    ratio = indicator(scene)
    status = out["status"]
    # wall particles only: the threshold is measured on wall-particle data; at the surface sample points
    # of geometry walls (mpsshear.estimators.geometry_walls, particle -1) real SPH data without wall particles (the
    # SPlisHSPlasH set, wall means 8-28 % off) give indicators about 1 from the kernel's near-wall
    # deficiency, not from a thin layer: unmeasured there, so not flagged
    thin = (ratio > THRESHOLD) & (status < st.FAILED) & (np.asarray(scene.particle) >= 0)
    return {**out, "status": np.where(thin, np.maximum(status, st.UNDER_RESOLVED), status).astype(np.int8)}
