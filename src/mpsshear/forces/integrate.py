"""Surface sums of one body: viscous and pressure force and torque, coverage, closure.

Force of the fluid on the body, n the unit normal from the body into the fluid (PHYSICS.md
section 7): ``F_viscous = sum tau_i dS_i`` (the wall shear stress vector: on a rigid no-slip wall the
viscous traction is tangential), ``F_pressure = -sum (p_i - p_ref) n_i dS_i``; torques
``sum (x_i - c) x f_i``. ``p_ref`` is the area-weighted mean of the summed wall pressures where the
body's surface closes (``|sum n dS| / sum dS`` below :data:`CLOSED_TOL` over all its elements, and
the whole body in the sums, no region cut): on a closed surface a constant pressure has no force or
moment, so removing the mean is exact and an SPH background pressure drops out to round-off
whatever the discrete elements' closure; elsewhere (a channel wall) ``p_ref = 0``: the absolute
pressure, background included, as the data give it.
"""

from __future__ import annotations

import numpy as np

#: |sum n dS| / sum dS below which a body's surface counts as closed (an open plane gives 1, a half
#: cylinder 2/pi, a 350-degree arc 0.03; full rings and spheres of wall particles give round-off to 1e-3)
CLOSED_TOL = 0.01


def closure(normal: np.ndarray, element: np.ndarray, mine: np.ndarray) -> np.ndarray:
    """``|sum n dS| / sum dS`` (time,) over the body's rows ``mine`` (time, wall) with finite geometry."""
    ok = mine & np.isfinite(element) & np.isfinite(normal).all(axis=-1)
    w = np.where(ok, element, 0.0)
    vec = (np.nan_to_num(normal) * w[..., None]).sum(axis=1)
    total = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.linalg.norm(vec, axis=-1) / np.where(total > 0, total, np.nan)


def _moment(arm: np.ndarray, f: np.ndarray, dim: int) -> np.ndarray:
    """Summed moments over the wall dim: (time,) about z in 2D, (time, 3) in 3D."""
    if dim == 2:
        return (arm[..., 0] * f[..., 1] - arm[..., 1] * f[..., 0]).sum(axis=1)
    return np.cross(arm, f).sum(axis=1)


def viscous(tau: np.ndarray, element: np.ndarray, position: np.ndarray, centre: np.ndarray, use: np.ndarray):
    """Viscous force (time, dim) and torque ((time,) 2D, (time, 3) 3D) of the rows ``use`` (time, wall);
    ``tau`` (time, wall, dim) [Pa] the wall shear stress vectors. NaN where no row is used."""
    dim = tau.shape[-1]
    f = np.where(use[..., None], np.nan_to_num(tau) * np.where(use, element, 0.0)[..., None], 0.0)
    arm = np.where(use[..., None], np.nan_to_num(position - centre), 0.0)
    force, torque = f.sum(axis=1), _moment(arm, f, dim)
    none = ~use.any(axis=1)
    force[none], torque[none] = np.nan, np.nan
    return force, torque


def pressure(p: np.ndarray, normal: np.ndarray, element: np.ndarray, position: np.ndarray, centre: np.ndarray,
             use: np.ndarray, closed: np.ndarray):
    """Pressure force (time, dim), torque and the reference pressure removed (time,) [Pa] of the rows
    ``use``; ``closed`` (time,) bool: remove the area mean of the used wall pressures (exact on a
    closed surface), else 0. NaN where no row is used."""
    dim = normal.shape[-1]
    w = np.where(use, element, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (np.where(use, np.nan_to_num(p), 0.0) * w).sum(axis=1) / w.sum(axis=1)
    ref = np.where(closed, mean, 0.0)
    f = -np.where(use, np.nan_to_num(p) - ref[:, None], 0.0)[..., None] * np.nan_to_num(normal) * w[..., None]
    arm = np.where(use[..., None], np.nan_to_num(position - centre), 0.0)
    force, torque = f.sum(axis=1), _moment(arm, f, dim)
    none = ~use.any(axis=1)
    force[none], torque[none], ref[none] = np.nan, np.nan, np.nan
    return force, torque, ref


def area_fraction(element: np.ndarray, part: np.ndarray, whole: np.ndarray) -> np.ndarray:
    """Fraction (time,) of the surface elements of rows ``whole`` that rows ``part`` hold (NaN: no area)."""
    a = np.where(part, np.nan_to_num(element), 0.0).sum(axis=1)
    b = np.where(whole, np.nan_to_num(element), 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return a / np.where(b > 0, b, np.nan)
