"""The shared regression driver: fit a velocity profile around every wall particle, with fallbacks.

A method describes its fit by a :class:`FitSpec` (basis, weights, intercept, search centre); this
module gathers the samples, builds the design in non-dimensional coordinates (``d / radius``,
``s / radius``), solves all wall particles at once (:func:`mpsshear.estimators.lsq.batched_lstsq`),
flags the failures and re-runs only those along the fallback chain:

- ``"radius"`` (or ``("radius", factor)``, default factor 1.5): the same fit with a larger radius;
- ``"constrained"``: the no-slip-constrained fit (intercept fixed at 0, the wall velocity) at the
  largest radius tried so far.

The shear rate is the coefficient of ``d`` divided by the radius, one per tangent direction.

Rank deficiency: a fit whose design (in distances divided by the radius, so the test does not
change with units) has a 2-norm condition number above :data:`MAX_CONDITION` = 500 is
``rank_deficient`` and gives NaN, for every method. The threshold was measured on the reference
solver's output of the paper's matrix (15 Poiseuille runs: resolutions 20 and 40 at a = 0.5, 5
and 10, resolution 100 at a = 0.5 and (paper scheme) 10, both schemes; snapshots t = 0.25-1 s;
radii 2.1-4.6 spacings in steps of 0.25; ``paper`` and ``quadratic`` without fallback; 18,480
fits): the fits that see three or more fluid layers have condition 33-54, the two-layer fits
3,353 or more, and every estimate more than 50 % off the start-up solution 3,353 or more; 500 is in
that gap (``benchmarks/bench_estimators.py`` section 4 repeats it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from mpsshear.errors import EstimatorError
from mpsshear.estimators import status as st
from mpsshear.estimators.auto_radius import AutoRadius
from mpsshear.estimators.auto_radius import choose as choose_radius
from mpsshear.estimators.lsq import batched_lstsq
# the bases, re-exported: the methods name them from here
from mpsshear.estimators.bases import (BLOCKS, basis_compatible, basis_compatible_along, basis_cubic,
                                       basis_linear, basis_quadratic, basis_tangential, wendland)
from mpsshear.estimators.gather import gather
from mpsshear.estimators.scene import POOR_NORMAL_QUALITY, Scene

#: default factor of a ``"radius"`` fallback step
RADIUS_FACTOR = 1.5
#: Fits whose condition number exceeds this are ``rank_deficient`` (NaN). The condition is the
#: 2-norm condition number of the design in non-dimensional coordinates (distances divided by the
#: radius, so it does not change with units). Measured (2026-12-16) on the reference solver's
#: output of the paper's matrix (Poiseuille, resolutions 20 / 40 / 100, a = 0.5 / 5 / 10, both
#: ``scheme=paper`` and the default scheme, snapshots t = 0.25-1 s, radii 2.1-4.6 spacings in steps
#: of 0.25, ``paper`` and ``quadratic``, no fallback; 18,480 fits): every fit that sees three or more
#: fluid layers has condition 33-54, every fit of the two-layer radii (2.1-2.85) 3,353 or more, and
#: every estimate more than 50 % off the start-up solution has condition 3,353 or more (the issue's
#: 790 % errors at condition ~2e3-4e3 among them). 500 lies in that gap with a margin of 9 above
#: the regular fits and 6.7 below the first bad one.
MAX_CONDITION = 500.0


@dataclass(frozen=True)
class FitSpec:
    """How one method fits.

    ``basis(d_hat (P,), s_hat (P, d-1)) -> (P, p)`` with the constant column first when
    ``intercept`` is True and the column of ``d_hat`` at ``slope_column``; ``weight(q) -> (P,)`` of
    q = distance / radius (None: unweighted); ``centre`` as in :func:`~mpsshear.estimators.scene.gather`.
    With ``intercept`` the basis's column 0 must be all ones (the fit skips its products).
    """

    basis: Callable
    slope_column: int
    intercept: bool = True
    weight: Callable | None = None
    centre: str = "surface"
    max_condition: float = MAX_CONDITION
    rcond: float = 1e-13
    select: Callable | None = None  # select(samples, scene, group, M) -> (P,) bool: samples that enter the fit
    curved: bool = True  # on declared cylinders, fit R u / r against (R / r)^2 - 1 (see fit_once)
    tangential: bool = False  # the basis uses the tangential coordinates s (else it gets None)
    #: (n_walls, d-1) [1/(m s)] a known second normal derivative of the tangential velocity at the wall
    #: (the wall momentum balance, ``mu u_dd = F``: ``F / mu``), subtracted as the d^2 term before the fit;
    #: on cylinders the same balance in the cylinder variables (see :func:`known_term`). None: no known term.
    known_curvature: np.ndarray | None = None
    #: on cylinders, replace the basis's last column by the plane cubic of the velocity in the
    #: cylinder variable, ``(R / r) (d / radius)^3`` (``compatible``; see its docstring)
    cylinder_cubic: bool = False
    arc_length: bool = False  # 2D cylinders: the tangential coordinate is the arc length at the surface
    cubic_column: int | None = None  # the column cylinder_cubic replaces (None: slope_column + 1)
    order: int = 2  # radius="auto" estimates the truncation error from the term d^(order + 1)
    cylinder_order: int | None = None  # the same in the cylinder variables (None: order)


def parse_fallback(fallback) -> list[tuple[str, float]]:
    """The fallback chain as ``[("radius", factor) | ("constrained", 0.0), ...]``."""
    steps = []
    for step in fallback or ():
        if isinstance(step, str):
            name, _, arg = step.partition(":")
            factor = float(arg) if arg else RADIUS_FACTOR
        else:
            name, factor = step[0], float(step[1]) if len(step) > 1 else RADIUS_FACTOR
        if name not in ("radius", "constrained"):
            raise EstimatorError(f"fallback step {step!r} is unknown: use 'radius', ('radius', factor) or 'constrained'")
        if name == "radius" and not factor > 1:
            raise EstimatorError(f"fallback step {step!r}: the radius factor must be above 1")
        steps.append((name, factor if name == "radius" else 0.0))
    return steps


def _constrained(spec: FitSpec) -> FitSpec:
    if not spec.intercept:
        return spec
    basis = spec.basis
    return replace(spec, basis=lambda d, s: basis(d, s)[:, 1:], slope_column=spec.slope_column - 1, intercept=False)


def _axial_plane_fit(spec: FitSpec, g, d_hat, s_hat, u, m, weight, radius, cyl, slope, std, walls=None,
                     radius_c=None, side=None):
    """3D cylinders: the curvature-aware profile (``R u / r`` against ``(R / r)^2 - 1``) is exact for
    the swirl (tangent 1 = axis x n) only; the axial component (tangent 2) is the plane profile in
    the wall distance (exact for Hagen-Poiseuille flow, ``u = A (2 R d - d^2)``). Re-fits that column
    of ``u`` (P, 2) against ``d_hat`` (P,) and returns ``slope``/``std`` (M, 2) with it on cylinders.

    With a known curvature (``compatible``) the axial balance at the wall is ``u_rr + u_r / r = F / mu``,
    i.e. ``u_dd = F / mu - side u_d / R`` (side +1 with the fluid outside the cylinder): the slope enters
    the curvature, so the fit is ``u - F d^2 / (2 mu) = a + b (d - side d^2 / (2 R)) + e d^3``, exact for
    Hagen-Poiseuille flow as the free quadratic is."""
    design = spec.basis(d_hat, s_hat)
    y = u[:, 1:]
    if spec.known_curvature is not None:
        r_pair = np.broadcast_to(np.asarray(radius, dtype=float), (m,))
        y = y - (0.5 * np.take(spec.known_curvature[walls][:, 1] * r_pair ** 2, g) * d_hat * d_hat)[:, None]
        coupling = np.where(cyl, side * r_pair / (2.0 * radius_c), 0.0)  # per wall
        design[:, spec.slope_column] = d_hat - np.take(coupling, g) * d_hat * d_hat
    fit = batched_lstsq(g, design, y, m, weight=weight, rcond=spec.rcond)
    contrast = np.zeros((m, design.shape[1]))
    contrast[:, spec.slope_column] = 1.0 / radius
    axial, axial_std = fit.contrast(contrast)
    slope, std = slope.copy(), std.copy()
    slope[cyl, 1], std[cyl, 1] = axial[cyl, 0], axial_std[cyl, 0]
    return slope, std


def cylinder_walls(scene: Scene, spec: FitSpec, walls: np.ndarray):
    """Which of ``walls`` (M,) ``spec`` fits in the cylinder variables (M,) bool (declared cylinders, estimated
    osculating circles; none unless ``spec.curved`` with a surface centre), their radius [m] and side (M,)."""
    m = len(walls)
    cyl = np.zeros(m, bool)
    radius_c = np.ones(m)
    side = np.ones(m)
    if spec.curved and spec.centre == "surface":
        for b, body in enumerate(scene.bodies):
            circle = None if body.surface is None else body.surface.fit_circle
            if circle is not None:
                mine = scene.body[walls] == b
                cyl[mine] = True
                radius_c[mine], side[mine] = circle
        circ = np.isfinite(scene.circle_radius[walls])  # estimated curved walls (osculating circles)
        cyl[circ] = True
        radius_c[circ] = scene.circle_radius[walls][circ]
        side[circ] = scene.circle_side[walls][circ]
    return cyl, radius_c, side


def fit_status(fit, max_condition: float) -> np.ndarray:
    """(M,) int8 status of a :class:`~mpsshear.estimators.lsq.Fit`: ``rank_deficient`` above ``max_condition``,
    ``too_few_neighbors`` with fewer rows than columns, ``no_fluid`` with none, else ok."""
    n, p = fit.count, fit.coef.shape[1]
    status = np.zeros(len(n), dtype=np.int8)
    status[fit.condition > max_condition] = st.RANK_DEFICIENT
    status[n < p] = st.TOO_FEW
    status[n == 0] = st.NO_FLUID
    return status


def fit_once(scene: Scene, spec: FitSpec, walls: np.ndarray, radius: np.ndarray, *, pair_weights: bool = False,
             known_apart: bool = False, exact_condition: bool = True) -> dict:
    """One fit for the wall particles ``walls`` (M,) with per-wall ``radius`` (M,) [m].

    ``exact_condition=False``: the caller reads ``condition`` only against ``spec.max_condition`` (through
    ``status`` or itself), so at or below it the value may be an upper bound within sqrt(p) of the exact one
    (:class:`mpsshear.estimators.lsq.Fit`); the statuses are the same.

    ``pair_weights``: also return, per sample pair (P,), its fluid particle (``pair_fluid``, index into
    the scene's fluid), its wall (``pair_group``, position in ``walls``) and the weight of that fluid
    velocity in the wall's slope (``pair_weight`` [1/m]: the slope is linear in the data, slope_i =
    sum_p weight_p u_p + a known term), and the noise variance from the residuals (``sigma2`` (M, k));
    ``radius="auto"`` takes the variance of a wall's MEAN slope from them (the 3D axial re-fit is
    left out: its weights are the plane fit's)."""
    m = len(walls)
    local = np.full(scene.n_walls, -1)
    local[walls] = np.arange(m)
    samples = gather(scene, radius, walls, centre=spec.centre, tangential=spec.tangential)
    # group = position in `walls`: the scene's own wall index when `walls` is all of them in order
    g = samples.wall if np.array_equal(walls, np.arange(scene.n_walls)) else np.take(local, samples.wall)
    # one radius for all (the first pass): a scalar, no (P,) gather (the same quotients)
    uniform = m > 0 and bool(np.all(radius == radius[0]))
    r_pair = float(radius[0]) if uniform else np.take(radius, g)
    if spec.select is not None:
        keep = np.flatnonzero(spec.select(samples, scene, g, m))
        g = g[keep]
        r_pair = r_pair if uniform else r_pair[keep]
        d, u, dist = samples.d[keep], np.take(samples.u, keep, axis=0), samples.distance[keep]
        s = None if samples.s is None else np.take(samples.s, keep, axis=0)
        rho_all = samples.rho[keep]
        fluid = samples.fluid[keep] if pair_weights else None
    else:
        d, s, u, dist, rho_all = samples.d, samples.s, samples.u, samples.distance, samples.rho
        fluid = samples.fluid if pair_weights else None
    x = d / r_pair
    d_hat = x
    y = u
    cyl, radius_c, side = cylinder_walls(scene, spec, walls)
    scale = np.abs((radius_c / np.maximum(radius_c + side * radius, 1e-300 * radius_c)) ** 2 - 1.0)
    pc = (np.take(cyl, g) & np.isfinite(rho_all)) if cyl.any() else None
    if pc is not None and pc.any():
        # steady flow next to a cylinder has r^2 tau constant, so u/r is linear in eta = (R/r)^2 - 1:
        # fitting R u / r against eta makes the regression exact there, as u(d) is for channels
        rho = rho_all[pc]
        rc = radius_c[g[pc]]
        x = x.copy()
        y = y.copy()
        x[pc] = ((rc / rho) ** 2 - 1.0) / scale[g[pc]]
        y[pc] = y[pc] * (rc / rho)[:, None]
    known = None
    if spec.known_curvature is not None:
        known = known_coefficient(spec.known_curvature[walls], radius, cyl, radius_c, scale)
        if not known_apart:
            y = y - np.take(known, g, axis=0) * (x * x)[:, None]
    s_hat = None if s is None else s / (r_pair if uniform else r_pair[:, None])
    if spec.arc_length and s_hat is not None and scene.dimension == 2 and pc is not None and pc.any():
        # on a cylinder the along-wall coordinate is the arc length at the surface, R phi (phi the angle about
        # the centre from the wall point): a body's flow is separable in (r, phi), not in the straight s,
        # which mixes r into every along-wall term (measured: max error 2.6 % against 0.75 %, docs/bodies.md)
        s_hat = s_hat.copy()
        rc = radius_c[g[pc]]
        s_hat[pc, 0] = rc * np.arcsin(np.clip(s[pc, 0] / rho_all[pc], -1.0, 1.0)) / (r_pair if uniform else r_pair[pc])
    weight = None if spec.weight is None else spec.weight(dist / r_pair)
    factor = None
    limit = None if exact_condition else spec.max_condition
    blocks = BLOCKS.get(spec.basis)
    if blocks is not None and not pair_weights and not (spec.cylinder_cubic and pc is not None and pc.any()) \
            and not (spec.known_curvature is not None and scene.dimension == 3):
        # a polynomial in x alone, not modified per pair: the fit forms it block by block from x
        del samples, s, d_hat, dist, rho_all
        fit = batched_lstsq(g, [x], y, m, weight=weight, rcond=spec.rcond, basis=blocks,
                            condition_limit=limit)
        del x
    else:
        design = spec.basis(x, s_hat)
        if spec.cylinder_cubic and pc is not None and pc.any():
            column = spec.slope_column + 1 if spec.cubic_column is None else spec.cubic_column
            design[pc, column] = (radius_c[g[pc]] / rho_all[pc]) * d_hat[pc] ** 3
        if spec.known_curvature is not None and scene.dimension == 3:
            _couple_mean_curvature(scene, walls, g, design, spec.slope_column, x, r_pair, pc)
        if pair_weights and pc is not None and pc.any():
            factor = np.ones(len(g))
            factor[pc] = radius_c[g[pc]] / rho_all[pc]  # y = (R / r) u on cylinders
        # release the pair arrays the fit does not read: their memory serves the fit's own (P,) buffers
        del samples, s, x, d_hat, dist, rho_all
        fit = batched_lstsq(g, design, y, m, weight=weight, rcond=spec.rcond,
                            condition_limit=limit)
    p = fit.coef.shape[1]
    contrast = np.zeros((m, p))
    contrast[:, spec.slope_column] = np.where(cyl, -2.0 * side / (radius_c * scale), 1.0 / radius)
    if spec.intercept:
        # d(u)/dd at the wall = side / R * (Y(0) - 2 dY/d eta) with Y = R u / r
        contrast[:, 0] += np.where(cyl, side / radius_c, 0.0)
    slope, std = fit.contrast(contrast)
    if scene.dimension == 3 and pc is not None and pc.any():
        slope, std = _axial_plane_fit(spec, g, d / r_pair, s_hat, u, m, weight, radius, cyl, slope, std, walls=walls,
                                      radius_c=radius_c, side=side)
    del s_hat
    extra = {}
    if pair_weights:
        v = np.einsum("ma,mab->mb", contrast, fit.normal_inv)  # slope = v . R
        lam = np.einsum("pb,pb->p", design, np.take(v, g, axis=0))
        if weight is not None:
            lam *= weight
        if factor is not None:
            lam *= factor
        extra = {"pair_fluid": fluid, "pair_group": g, "pair_weight": lam, "sigma2": fit.sigma2}
    n = fit.count
    status = fit_status(fit, spec.max_condition)
    behind = np.bincount(g[d < -1e-6 * scene.spacing], minlength=m) > 0
    return {"shear_rate": slope, "std_error": std, "condition": fit.condition, "n_neighbors": n,
            "status": status, "behind": behind,
            # (M, p, k) in the fit's variables, and their standard errors from the residuals
            "coefficients": fit.coef,
            "coefficient_std": fit.std_error,
            # (M, k) the known term's coefficient of x^2 (known_apart: not subtracted, the fit's x^2 column holds it)
            "known_coefficient": known,
            **extra}


def mean_weights(scene, spec, walls: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mean slope over ``walls`` as a linear function of the fluid velocities: its weight per fluid
    particle (F,) [1/m] (the slope of each wall particle is linear in the data, ``b_i = sum_j w_ij u_j``,
    so the mean's weights are ``sum_i w_ij / n``), and the fits' mean residual variance (k,) [m^2/s^2]."""
    fo = fit_once(scene, spec, walls, radius, pair_weights=True)
    n_fluid = len(scene.fluid_velocity)
    per_fluid = np.bincount(fo["pair_fluid"], fo["pair_weight"], minlength=n_fluid)[:n_fluid] / max(len(walls), 1)
    return per_fluid, np.nanmean(fo["sigma2"], axis=0) if len(walls) else np.full(scene.dimension - 1, np.nan)


def _couple_mean_curvature(scene: Scene, walls, g, design, column: int, x, r_pair, pc) -> None:
    """3D walls curved both ways (a declared sphere, an osculating sphere): the tangential balance at a curved no-slip wall is
    ``u_dd + H u_d = F / mu``, H the sum of the principal curvatures (positive convex toward the fluid;
    2 / a outside a sphere: ``u_rr + (2 / r) u_r``), so the known d^2 term carries the slope:
    ``u - F d^2 / (2 mu) = a + b (d - H d^2 / 2) + e d^3``. Modifies the slope ``column`` of ``design``
    in place (x = d / radius) at the pairs of such walls outside the cylinder variables ``pc``.
    Cylinders are left to the cylinder variables and the axial re-fit."""
    h = np.zeros(len(walls))
    any_h = False
    for b, body in enumerate(scene.bodies):
        surface = body.surface
        if surface is None or getattr(surface, "kind", None) != "sphere":
            continue
        mine = scene.body[walls] == b
        if mine.any():
            h[mine] = np.sum(surface.curvatures(scene.point[walls[mine]]), axis=1)
            any_h = True
    if scene.sphere_radius is not None:  # undeclared walls with an osculating sphere (geometry.osculating_surfaces)
        osc = np.isfinite(scene.sphere_radius[walls])
        if osc.any():
            h[osc] = 2.0 * scene.sphere_side[walls][osc] / scene.sphere_radius[walls][osc]
            any_h = True
    if not any_h:
        return
    coupling = np.take(h, g) * (0.5 * np.asarray(r_pair, dtype=float)) * x * x
    if pc is not None:
        coupling[pc] = 0.0
    design[:, column] -= coupling


def known_term(y: np.ndarray, x: np.ndarray, g: np.ndarray, curvature: np.ndarray, radius: np.ndarray,
               cyl: np.ndarray, radius_c: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``y`` (P, k) minus the known quadratic term of the fitted variable in the fit's coordinate ``x`` (P,).

    ``curvature`` (M, k) [1/(m s)] is ``F / mu`` at the wall of the M walls (group ``g`` (P,)). Flat
    walls: ``u_dd = F / mu``, so the term is ``F / (2 mu) d^2 = F r^2 / (2 mu) x^2`` (x = d / r).
    Cylinders, with ``w`` the velocity relative to the rigid motion, ``Y = R w / r`` and
    ``eta = (R / r)^2 - 1``: the azimuthal operator is ``w_rr + w_r / r - w / r^2 = 4 R^3 Y_eta,eta / r^5``,
    so at the wall ``Y_eta,eta = R^2 F / (4 mu)`` and the term is ``R^2 F / (8 mu) eta^2`` with
    ``eta = scale * x``. Constant angular velocity and no azimuthal forcing make it zero: the known
    curvature of a cylinder profile in these variables is no quadratic term at all."""
    coef = known_coefficient(curvature, radius, cyl, radius_c, scale)  # (M, k)
    return y - np.take(coef, g, axis=0) * (x * x)[:, None]


def known_coefficient(curvature: np.ndarray, radius, cyl: np.ndarray, radius_c: np.ndarray,
                      scale: np.ndarray) -> np.ndarray:
    """(M, k) the coefficient of ``x^2`` that :func:`known_term` subtracts (see there)."""
    r = np.broadcast_to(np.asarray(radius, dtype=float), (len(curvature),))
    return np.where(cyl, radius_c ** 2 * scale ** 2 / 8.0, r ** 2 / 2.0)[:, None] * curvature


def run(scene: Scene, spec: FitSpec, radius, fallback, walls: np.ndarray | None = None) -> dict:
    """Fit every wall particle of ``scene`` (or only ``walls``), re-running failures along ``fallback``.

    ``radius`` [m], or an :class:`~mpsshear.estimators.auto_radius.AutoRadius` (chosen per body).

    Returns arrays over the scene's wall particles: ``shear_rate`` (M, d-1) [1/s] along the tangents,
    ``std_error`` (M, d-1) [1/s], ``condition`` (M,), ``n_neighbors`` (M,), ``status`` (M,) int8,
    ``radius`` (M,) [m] actually used.
    """
    if isinstance(radius, AutoRadius):
        return choose_radius(scene, spec, radius, fallback, walls, run, mean_weights)
    m = scene.n_walls
    walls = np.flatnonzero(~scene.bad) if walls is None else np.asarray(walls)[~scene.bad[walls]]
    radii = np.full(m, float(radius))
    out = {"shear_rate": np.full((m, scene.dimension - 1), np.nan), "std_error": np.full((m, scene.dimension - 1), np.nan),
           "condition": np.full(m, np.nan), "n_neighbors": np.zeros(m, np.int64), "status": np.full(m, st.BAD_INPUT, np.int8),
           "radius": radii}
    behind = np.zeros(m, bool)

    def store(idx, res, code=None):
        for key in ("shear_rate", "std_error", "condition", "n_neighbors"):
            out[key][idx] = res[key]
        failed = res["status"] >= st.FAILED
        s = res["status"].copy()
        if code is not None:
            s[~failed] = code
        out["status"][idx] = s
        behind[idx] = res["behind"]
        return idx[failed]

    pending = store(walls, fit_once(scene, spec, walls, radii[walls]))
    current = spec
    for name, factor in parse_fallback(fallback):
        if not len(pending):
            break
        if name == "radius":
            radii[pending] *= factor
            res = fit_once(scene, current, pending, radii[pending])
            code = st.FALLBACK_RADIUS if current is spec else st.FALLBACK_CONSTRAINED
        else:
            current = _constrained(spec)
            res = fit_once(scene, current, pending, radii[pending])
            code = st.FALLBACK_CONSTRAINED
        better = res["status"] < st.FAILED
        sub = pending[better]
        store(sub, {k: v[better] for k, v in res.items() if v is not None}, code)
        # keep the original failure's code for those still failing, but the latest numbers' counts
        pending = pending[~better]

    failed = out["status"] >= st.FAILED  # hard flags carry NaN, for every method
    out["shear_rate"][failed] = np.nan
    out["std_error"][failed] = np.nan
    soft = np.where(behind, st.BEHIND_WALL, st.OK).astype(np.int8)
    soft = np.maximum(soft, np.where(scene.normal_estimated & (scene.normal_quality > POOR_NORMAL_QUALITY),
                                     st.POOR_NORMAL, st.OK).astype(np.int8))
    out["status"] = st.worst(out["status"], np.where(out["status"] < st.FAILED, soft, 0))
    return out
