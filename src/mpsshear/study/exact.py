"""The study's exact field at the solver's particles: estimator and solver errors told apart.

For a solver snapshot of a reference flow, :func:`exact_snapshot` gives the same particles (positions,
kinds, pressure, every other array) with the velocities replaced by the analytic start-up solution
(fluid particles) and by their wall's rigid velocity (wall and dummy particles). An estimator applied
to it, at the same radius and flags, makes only its own error (discretisation on the solver's layout);
what the estimate on the solver's snapshot differs from it by is the solver's share. For the linear
regression methods (every method here, the statuses being equal) the two shares add up exactly:
``estimate - exact = (estimate - estimate_on_exact_field) + (estimate_on_exact_field - exact)``.

:func:`near_wall_velocity_error` is the solver's own error where the fit reads it: the relative L2
error of the tangential velocity relative to the wall, over the fluid particles within a distance
of each wall's surface (the default method's radius in the study).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from mpsshear import analytic, geometry
from mpsshear.datamodel import FLUID


def _surfaces_and_motions(case: dict, dimension: int) -> tuple[list[str], list[dict], list[dict | None]]:
    """Names, parsed surfaces and parsed motions of the case's walls that declare a surface."""
    walls = [w for w in case.get("walls") or [] if w.get("surface")]
    names = [w["name"] for w in walls]
    surfaces = [geometry.parse_surface(w["surface"], dimension, w["name"]) for w in walls]
    motions = [geometry.parse_motion(w.get("motion"), dimension) for w in walls]
    return names, surfaces, motions


def _time(ds: xr.Dataset) -> float:
    return float(np.atleast_1d(ds["time"].values)[0])


def exact_velocity(case: dict, position: np.ndarray, kind: np.ndarray, t: float, velocity: np.ndarray) -> np.ndarray:
    """Velocities (N, d) [m/s] of the exact field at one snapshot's particles: the analytic start-up
    solution at time ``t`` [s] for fluid particles (at rest at or before the start), the rigid velocity
    of the nearest declared wall for the others; a wall without a declared motion keeps ``velocity``."""
    out = np.array(velocity, dtype=float, copy=True)
    dimension = position.shape[1]
    fluid = kind == FLUID
    start = float((case.get("reference") or {}).get("start", 0.0) or 0.0)
    out[fluid] = analytic.velocity(case, position[fluid], t) if t > start else 0.0
    names, surfaces, motions = _surfaces_and_motions(case, dimension)
    solid = ~fluid
    if surfaces and solid.any():
        nearest = geometry.assign_bodies(position[solid], surfaces)
        index = np.flatnonzero(solid)
        for k, motion in enumerate(motions):
            if motion is not None:
                mine = index[nearest == k]
                out[mine] = geometry.rigid_velocity(motion, position[mine])
    return out


def exact_snapshot(ds: xr.Dataset, case: dict) -> xr.Dataset:
    """The one-snapshot Dataset ``ds`` with its velocities those of the exact field
    (:func:`exact_velocity`); positions, kinds, pressure, attrs unchanged."""
    velocity = ds["velocity"].values
    exact = np.stack([exact_velocity(case, ds["position"].values[k], ds["kind"].values[k], float(t), velocity[k])
                      for k, t in enumerate(np.atleast_1d(ds["time"].values))])
    out = ds.copy()
    out["velocity"] = (ds["velocity"].dims, exact, ds["velocity"].attrs)
    return out


def near_wall_velocity(ds: xr.Dataset, case: dict, distance: float) -> dict[str, dict[str, float]]:
    """Per declared wall, the solver's tangential velocity relative to the wall against the exact
    field's, over the fluid particles whose nearest wall it is and that lie within ``distance`` [m]
    of its surface, at the one snapshot of ``ds``: ``exact_rms`` (the exact field's rms [m/s], the
    scale), ``error_rms`` (the rms of the difference [m/s]) and ``error`` (their ratio, NaN where no
    fluid particle is that near or the exact velocity there is zero, e.g. at the start)."""
    position = ds["position"].values[0]
    kind = ds["kind"].values[0]
    t = _time(ds)
    fluid = kind == FLUID
    x, u = position[fluid], ds["velocity"].values[0][fluid]
    names, surfaces, motions = _surfaces_and_motions(case, position.shape[1])
    if not surfaces:
        return {}
    start = float((case.get("reference") or {}).get("start", 0.0) or 0.0)
    exact = analytic.velocity(case, x, t) if t > start else np.zeros_like(x)
    gaps = np.stack([np.abs(geometry.signed_distance(s, x)[0]) for s in surfaces], axis=1)
    nearest = np.argmin(gaps, axis=1)
    out = {}
    for k, (name, surface, motion) in enumerate(zip(names, surfaces, motions)):
        near = (nearest == k) & (gaps[:, k] <= distance)
        if not near.any():
            out[name] = {"error": float("nan"), "exact_rms": float("nan"), "error_rms": float("nan")}
            continue
        _, normal = geometry.signed_distance(surface, x[near])
        tangent = geometry.tangent_basis(normal, surface)  # (n, d-1, d)
        wall = geometry.rigid_velocity(motion, x[near]) if motion is not None else 0.0
        solver = np.einsum("nkd,nd->nk", tangent, u[near] - wall)
        reference = np.einsum("nkd,nd->nk", tangent, exact[near] - wall)
        scale = float(np.sqrt(np.mean(np.sum(reference**2, axis=1))))
        error = float(np.sqrt(np.mean(np.sum((solver - reference) ** 2, axis=1))))
        out[name] = {"error": error / scale if scale > 0 else float("nan"), "exact_rms": scale, "error_rms": error}
    return out


def near_wall_velocity_error(ds: xr.Dataset, case: dict, distance: float) -> dict[str, float]:
    """Per declared wall: the relative L2 error ``|u_s - u_e| / |u_e|`` [1] of the tangential
    velocity relative to the wall (u_s the snapshot's, u_e the exact field's) in the layer of
    :func:`near_wall_velocity`."""
    return {name: values["error"] for name, values in near_wall_velocity(ds, case, distance).items()}


def net_velocity_error(ds: xr.Dataset, case: dict) -> float:
    """``|mean(u_s) - mean(u_e)|`` [m/s] over the fluid particles of the one snapshot of ``ds``: the
    solver's spurious net motion of the fluid as a whole (a drift or sloshing of its centre of mass;
    in a closed annulus the exact mean is zero)."""
    kind = ds["kind"].values[0]
    fluid = kind == FLUID
    x, u = ds["position"].values[0][fluid], ds["velocity"].values[0][fluid]
    t = _time(ds)
    start = float((case.get("reference") or {}).get("start", 0.0) or 0.0)
    exact = analytic.velocity(case, x, t) if t > start else np.zeros_like(x)
    return float(np.linalg.norm(u.mean(axis=0) - exact.mean(axis=0)))
