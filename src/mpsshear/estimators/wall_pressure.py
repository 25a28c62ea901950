"""Pressure at the wall surface, per wall point, for every method: ``wall_pressure`` [Pa] and its status.

The fluid's pressure is fitted once around each wall point (:func:`fit`) and serves twice: the wall pressure
is the fit's value at the surface point, ``c_00``, and ``compatible``'s wall momentum balance takes its
tangential gradient from the same fit's coefficients of s (:func:`mpsshear.estimators.compatible.pressure_gradient`;
before, a second, quadratic fit over the same samples). The samples are gathered centred on the surface point
(:func:`mpsshear.estimators.gather.gather`: ``d`` the true distance to the surface, ``s`` the tangential
coordinates) over :func:`reach_for` (``PRESSURE_REACH`` times the fit radius per dimension, the cubic at least
``CUBIC_MIN_SPACINGS``), and ``p = sum c_ab d^a s^b`` with a + |b| <= 3 (:func:`basis_cubic_surface`). The reach
and form were chosen by measurement (docs/bodies.md, "One pressure fit"). Why cubic: the value is an
extrapolation from the fluid (one spacing and more away) to the surface, and the quadratic's
truncation dominated. Measured on exact Stokes flows (fluid jittered by 0.15 spacings, MPS wall rows,
``quadratic``'s radius 3.6 spacings), median / max error over max |p| and the standard deviation of
the cubic's wall value per unit pressure noise: 2D cylinder in strain a/l0 = 20: quadratic 1.45 / 2.3 %,
cubic 0.32 / 0.53 % (noise 1.6); 3D Stokes sphere (undeclared, fitted in flat frames) a/l0 = 10: 5.5 / 11.5 % against
2.7 / 5.8 % (0.43); a/l0 = 20: 1.1 / 2.6 % against 0.32 / 0.79 % (0.62); declared as a sphere (true
distances) or undeclared on osculating spheres, a/l0 = 10, cubic: 1.2 / 2.5 %, pressure force -2.3 % / +0.1 %
(``benchmarks/measure_forces.py``), all at 1.5 radii. A quadratic over the velocity
fit's radius alone (1.0 times) was 0.59 / 2.6 / 0.47 % median with noise 1.3 / 0.8 / 0.95.

In 3D the cubic's samples are the resolution indicator's (4.6 spacings, the scene's one search), so the same
blocks also fit the velocities on the cubic's columns ``1, d, d^2, d^3`` (``batched_lstsq(..., also=...)``): the
indicator's own fit to round-off, kept for it (:func:`mpsshear.estimators.resolution.keep`) where
:func:`mpsshear.estimators.resolution.shares` says the samples and variables are its own.

The fit reads the inverse normal matrix in the value's and the gradient's columns only (``inverse_columns``:
the standard errors it reports) and its condition only against ``MAX_CONDITION``, so a block of well-posed fits
is solved without the full inverse (:func:`mpsshear.estimators.lsq._settled_solve`).

Only fluid particles enter: the wall and dummy particles' own pressures are a solver's boundary condition (mirrored, extrapolated or solved), not a measurement of the fluid at the wall.

The reach is ``PRESSURE_REACH`` times the radius the shear fit used at that point (its fallback or
``"auto"`` radius), at least ``PRESSURE_REACH`` times ``MIN_RADIUS_SPACINGS`` spacings, so that
methods with a short stencil (``linear``, ``wall_force``: 2.1 spacings) still see three fluid layers
and the cubic in d is determined.

A constant added to the pressure (an SPH background pressure) shifts every ``wall_pressure`` by
that constant (the basis holds a constant column; to round-off); what it does to a force is the
surface's business (:mod:`mpsshear.forces` removes a closed body's mean).

Status (``pressure_status``, the vocabulary of :mod:`mpsshear.estimators.status`):
``no_pressure`` where the snapshot has no pressure field (every point), the scene's hard flag where
the wall point is bad (``off_surface``, ``bad_input``), ``no_fluid`` with no finite pressure within
reach, ``too_few_neighbors`` with fewer samples than the basis has terms plus one,
``rank_deficient`` where the scaled design's condition number exceeds
:data:`mpsshear.estimators.profile.MAX_CONDITION`, else ``ok``. Flagged points carry NaN.
"""

from __future__ import annotations

from itertools import combinations_with_replacement

import numpy as np

from mpsshear.estimators import resolution
from mpsshear.estimators import status as st
from mpsshear.estimators.lsq import BlockBasis, batched_lstsq
from mpsshear.estimators.gather import gather
from mpsshear.estimators.profile import MAX_CONDITION, basis_tangential

#: the pressure fit reaches this many times the shear fit's radius, per dimension, and at least
#: :data:`CUBIC_MIN_SPACINGS` (see :func:`reach_for`). Measured (docs/bodies.md, "One pressure fit", seeds 0-4): 2D
#: at 1.0 the cubic's tangential gradient blew up at some points (cylinder in strain a/l0 = 20: shear max error
#: 22-41 %), at 1.5 it is the best of those tried; 3D at 4.6 spacings (1.28 radii) the wall pressure is more
#: accurate than at 1.5 radii (sphere a/l0 = 10: median 0.54 % against 0.85 %) from a third of the samples
PRESSURE_REACH = {2: 1.5, 3: 1.0}
#: [spacings] the cubic in d needs four distinct wall-normal layers: fluid from one spacing out, so it reaches
#: at least 4.6 spacings (at 3.6 every fit on an unjittered 3D pipe was rank deficient); the resolution
#: indicator's radius too, so that in 3D the scene's one search (:func:`mpsshear.estimators.gather.gather`)
#: reaches no further for it
CUBIC_MIN_SPACINGS = 4.6
#: the fit's form: "cubic" (every monomial of degree <= 3 in d and s, :func:`basis_cubic_surface`) or
#: "quadratic" (<= 2, :func:`mpsshear.estimators.profile.basis_tangential`)
PRESSURE_BASIS = "cubic"
#: the smallest shear-fit radius the reach is taken from [spacings] (quadratic's default)
MIN_RADIUS_SPACINGS = 3.6
#: the result variables this module adds
VARIABLES = ("wall_pressure", "wall_pressure_std", "pressure_status")


def _cubic_combos(q: int) -> list[tuple]:
    """The monomials of degree <= 3 in q variables, as tuples of variable indices, the constant first."""
    return [()] + [c for order in (1, 2, 3) for c in combinations_with_replacement(range(q), order)]


def fill_cubic_surface(variables: list, ones: np.ndarray, out: np.ndarray) -> None:
    """Write every monomial of degree <= 3 in ``variables`` (q arrays of one shape S: d and the tangential
    coordinates) into ``out`` (p, *S), the constant ``ones`` (S,) first: the fill of :data:`CUBIC_BLOCKS`."""
    out[0] = ones
    column = {(): 0}
    for c, combo in enumerate(_cubic_combos(len(variables))[1:], start=1):  # a loop over the 10 or 20 columns
        if len(combo) == 1:
            out[c] = variables[combo[0]]
        else:  # the column of the combo's first factors times its last (the same products, formed in place)
            np.multiply(out[column[combo[:-1]]], variables[combo[-1]], out=out[c])
        column[combo] = c


#: the cubic formed block by block inside the fit (:class:`mpsshear.estimators.lsq.BlockBasis`), per dimension:
#: the (P, 20) design of a 3D fit is never formed as a whole
CUBIC_BLOCKS = {dim: BlockBasis(len(_cubic_combos(dim)), fill_cubic_surface) for dim in (2, 3)}
#: the cubic's columns ``1, d, d^2, d^3`` per dimension: the resolution indicator's basis, in its order
D_COLUMNS = {dim: [_cubic_combos(dim).index(c) for c in ((), (0,), (0, 0), (0, 0, 0))] for dim in (2, 3)}


def basis_cubic_surface(d: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(P, p) Fortran-ordered design of every monomial of degree <= 3 in ``d`` (P,) and the tangential
    coordinates ``s`` (P, k): 10 columns in 2D, 20 in 3D; column 0 is the constant."""
    variables = [np.ascontiguousarray(d)] + [np.ascontiguousarray(s[:, i]) for i in range(s.shape[1])]
    out = np.empty((len(_cubic_combos(len(variables))), len(d)))
    fill_cubic_surface(variables, np.ones(len(d)), out)
    return out.T


def reach_for(scene, radius) -> np.ndarray:
    """The pressure fit's reach [m] per wall point (M,): ``PRESSURE_REACH`` times the shear fit's radius
    ``radius`` [m] (scalar or (M,); non-finite entries take the largest finite one), at least
    ``PRESSURE_REACH * MIN_RADIUS_SPACINGS`` and (the cubic) ``CUBIC_MIN_SPACINGS`` spacings."""
    r = np.broadcast_to(np.asarray(radius, dtype=float), (scene.n_walls,))
    r = np.where(np.isfinite(r), r, np.nanmax(r) if np.isfinite(r).any() else 0.0)
    return _reach(scene.dimension, r, scene.spacing)


def largest_reach(dimension: int, radius: float, spacing: float) -> float:
    """The reach [m] :func:`reach_for` gives a shear-fit radius ``radius`` [m] in ``dimension`` (2 or 3) at
    ``spacing`` [m]: how far a scene's one search must reach for the pressure fit."""
    return float(_reach(dimension, float(radius), spacing))


def _reach(dimension: int, radius, spacing: float):
    """:func:`reach_for`'s rule for finite shear-fit radii ``radius`` [m] (scalar or array)."""
    reach = PRESSURE_REACH[dimension] * np.maximum(radius, MIN_RADIUS_SPACINGS * spacing)
    return np.maximum(reach, CUBIC_MIN_SPACINGS * spacing) if PRESSURE_BASIS == "cubic" else reach


def _design(d: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pressure fit's design (P, p) in ``d``, ``s`` (divided by the reach) and the columns (k,) of the
    tangential coordinates' linear terms in it (the gradient at the surface point)."""
    k = s.shape[1]
    if PRESSURE_BASIS == "quadratic":
        return basis_tangential(d, s), 3 + np.arange(k)  # [1, d, d^2, s_1 .. s_k, ...]
    return basis_cubic_surface(d, s), 2 + np.arange(k)  # [1, d, s_1 .. s_k, ...]


def fit(scene, pressure: np.ndarray, reach: np.ndarray, walls: np.ndarray) -> dict:
    """The one fit of the fluid pressure around the wall points ``walls`` (good ones: not ``scene.bad``)
    over ``reach`` [m] (len(walls),): the wall pressure (its value at the surface point) and the
    tangential pressure gradient there (the wall momentum balance's, :mod:`mpsshear.estimators.compatible`).

    Returns arrays over all M wall points (NaN / ``bad_input`` outside ``walls``): ``value`` (M,) [Pa],
    ``std`` (M,) [Pa], ``status`` (M,) int8, ``gradient`` (M, d-1) [Pa/m] along the wall's tangents,
    ``gradient_std`` (M, d-1), ``reach`` (M,) [m] (NaN outside ``walls``). Kept on the scene
    (``scene.samples_cache["pressure_fit"]``) so that the other user of the same fit reads it again
    (:func:`cached`)."""
    m, k = scene.n_walls, scene.dimension - 1
    out = {"value": np.full(m, np.nan), "std": np.full(m, np.nan), "status": np.full(m, st.BAD_INPUT, np.int8),
           "gradient": np.full((m, k), np.nan), "gradient_std": np.full((m, k), np.nan), "reach": np.full(m, np.nan)}
    walls = np.asarray(walls)
    if not len(walls):
        return out
    reach = np.asarray(reach, dtype=float)
    uniform = bool(np.all(reach == reach[0]))
    samples = gather(scene, float(reach[0]) if uniform else reach, walls, centre="surface", tangential=True)
    local = np.full(m, -1)
    local[walls] = np.arange(len(walls))
    g = np.take(local, samples.wall)
    p = np.take(np.asarray(pressure, dtype=float), samples.fluid)
    good = np.isfinite(p)
    if not good.all():
        g, p = g[good], p[good]
        d, s = samples.d[good], samples.s[good]
    else:
        d, s = samples.d, samples.s
    scale = reach[0] if uniform else reach[g]
    if PRESSURE_BASIS == "cubic":  # the coordinates only: the fit forms the design block by block
        variables = [d / scale] + [s[:, i] / scale for i in range(k)]
        cols, p_columns = 2 + np.arange(k), CUBIC_BLOCKS[scene.dimension].columns  # [1, d, s_1 .. s_k, ...]
        # the indicator's cubic in d over the same samples, from the same blocks (its columns of this design)
        u = samples.u if good.all() and uniform and resolution.shares(scene, walls, float(reach[0])) else None
        also = None if u is None else (D_COLUMNS[scene.dimension], u, resolution.SPEC.max_condition)
        del samples, d, s
        fit_ = batched_lstsq(g, variables, p[:, None], len(walls), basis=CUBIC_BLOCKS[scene.dimension],
                             condition_limit=MAX_CONDITION, also=also, inverse_columns=np.r_[0, cols])
        if u is not None:
            fit_, cubic = fit_
            resolution.keep(scene, walls, u, cubic)
    else:
        design, cols = _design(d / scale, s / (scale if uniform else scale[:, None]))
        p_columns = design.shape[1]
        del samples, d, s
        fit_ = batched_lstsq(g, design, p[:, None], len(walls), condition_limit=MAX_CONDITION,
                             inverse_columns=np.r_[0, cols])  # the standard errors read: the value's and the gradient's
    count = np.bincount(g, minlength=len(walls))
    need = p_columns + 1
    ok = (count >= need) & (fit_.condition <= MAX_CONDITION)
    out["value"][walls] = np.where(ok, fit_.coef[:, 0, 0], np.nan)
    out["std"][walls] = np.where(ok, fit_.std_error[:, 0, 0], np.nan)
    out["status"][walls] = np.select([count == 0, count < need, ~(fit_.condition <= MAX_CONDITION)],
                                     [st.NO_FLUID, st.TOO_FEW, st.RANK_DEFICIENT], st.OK)
    out["gradient"][walls] = np.where(ok[:, None], fit_.coef[:, cols, 0] / reach[:, None], np.nan)
    out["gradient_std"][walls] = np.where(ok[:, None], fit_.std_error[:, cols, 0] / reach[:, None], np.nan)
    out["reach"][walls] = reach
    scene.samples_cache["pressure_fit"] = (np.asarray(pressure), out)
    return out


def cached(scene, pressure: np.ndarray, reach: np.ndarray) -> tuple[dict | None, np.ndarray]:
    """The scene's last :func:`fit` if it was of the same ``pressure`` (n_fluid,), and (M,) bool: the wall
    points it fitted at the same ``reach`` (M,) [m] (their numbers can be read from it)."""
    kept = scene.samples_cache.get("pressure_fit")
    if kept is None or kept[0].shape != np.shape(pressure) or not np.array_equal(kept[0], pressure, equal_nan=True):
        return None, np.zeros(scene.n_walls, bool)
    return kept[1], kept[1]["reach"] == reach


def estimate(scene, pressure: np.ndarray | None, radius) -> dict:
    """Wall pressure at the scene's wall points.

    ``pressure`` (n_fluid,) [Pa] in the scene's fluid order, or None (the snapshot has none);
    ``radius`` [m], scalar or (M,): the shear fit's radius per wall point. Returns
    ``{"wall_pressure": (M,) [Pa], "wall_pressure_std": (M,) [Pa], "pressure_status": (M,) int8}``;
    the points the balance's fit (:func:`fit`, called by ``compatible``) already fitted at the same reach
    are read from it, the others fitted.
    """
    m = scene.n_walls
    value = np.full(m, np.nan)
    std = np.full(m, np.nan)
    flag = scene.flag if scene.flag is not None else np.full(m, st.BAD_INPUT, dtype=np.int8)
    status = np.where(scene.bad, flag, st.OK).astype(np.int8)
    if pressure is None:
        status[~scene.bad] = st.NO_PRESSURE
        return {"wall_pressure": value, "wall_pressure_std": std, "pressure_status": status}
    good = ~scene.bad
    if not good.any():
        return {"wall_pressure": value, "wall_pressure_std": std, "pressure_status": status}
    reach = reach_for(scene, radius)
    kept, have = cached(scene, pressure, reach)
    have &= good
    todo = np.flatnonzero(good & ~have)
    for res, idx in ((kept, np.flatnonzero(have)), (fit(scene, pressure, reach[todo], todo) if len(todo) else None, todo)):
        if res is not None and len(idx):
            value[idx], std[idx], status[idx] = res["value"][idx], res["std"][idx], res["status"][idx]
    return {"wall_pressure": value, "wall_pressure_std": std, "pressure_status": status}


def attach(scene, out: dict, pressure: np.ndarray | None, radius) -> dict:
    """``out`` (a method's per-wall estimate) with :func:`estimate`'s arrays added, at the radius the
    method used per point (``out["radius"]``, else ``radius``)."""
    used = np.asarray(out.get("radius", radius), dtype=float)
    base = float(np.nanmax(np.atleast_1d(radius))) if np.ndim(radius) else float(radius)
    used = np.where(np.isfinite(used), used, base)
    return {**out, **estimate(scene, pressure, used)}


def result_variables(per_time, nt: int, nw: int) -> dict:
    """The (time, wall) Dataset variables of the wall pressure, padded as ``wall_shear``'s result
    (NaN, status ``bad_input``), from the per-snapshot ``(scene, out)`` pairs."""
    value = np.full((nt, nw), np.nan)
    std = np.full((nt, nw), np.nan)
    status = np.full((nt, nw), st.BAD_INPUT, dtype=np.int8)
    for it, (scene, out) in enumerate(per_time):
        if "wall_pressure" not in out:
            continue
        m = scene.n_walls
        value[it, :m], std[it, :m] = out["wall_pressure"], out["wall_pressure_std"]
        # the scene's hard flags (set after the estimate) win, as for the shear
        flag = out["pressure_status"]
        if scene.flag is not None:
            flag = np.where(scene.bad, scene.flag, flag)
        status[it, :m] = flag
    attrs = st.status_attrs()
    attrs["long_name"] = "wall pressure estimate status"
    return {
        "wall_pressure": (("time", "wall"), value, {
            "units": "Pa", "long_name": "fluid pressure at the wall surface point, from a fit of the fluid's "
                                        "pressure (cubic in wall distance and tangential coordinates)"}),
        "wall_pressure_std": (("time", "wall"), std, {"units": "Pa", "long_name": "standard error of wall_pressure"}),
        "pressure_status": (("time", "wall"), status, attrs),
    }
