"""Rigid-body wall motion: parsed from the case, evaluated at points, fitted to wall particles.

A motion is a dict ``{"velocity": (d,) [m/s], "angular_velocity": float (2D) | (3,) (3D) [rad/s],
"center": (d,) [m]}``: the velocity field ``V + omega x (x - c)``."""

from __future__ import annotations

import numpy as np

from mpsshear.geometry.base import unit as _unit
from mpsshear.neighbors import Box, finite_rows, minimum_image

__all__ = ["parse_motion", "rigid_velocity", "rigid_gradient", "fit_rigid_motion"]


def parse_motion(motion: dict | None, dimension: int) -> dict | None:
    """A case's ``walls[*].motion`` as arrays: velocity (d,), angular_velocity (scalar 2D, (3,) 3D), center (d,)."""
    if motion is None:
        return None
    vel = np.zeros(dimension)
    given = np.asarray(motion.get("velocity", np.zeros(dimension)), dtype=float)[:dimension]
    vel[: len(given)] = given
    spin = np.asarray(motion.get("angular_velocity", 0.0), dtype=float)
    if dimension == 2:
        spin = float(spin.ravel()[-1]) if spin.size else 0.0
    else:
        spin = np.array([0.0, 0.0, float(spin)]) if spin.ndim == 0 else spin.reshape(3)
    center = np.zeros(dimension)
    given = np.asarray(motion.get("center", np.zeros(dimension)), dtype=float)[:dimension]
    center[: len(given)] = given
    return {"velocity": vel, "angular_velocity": spin, "center": center}


def rigid_velocity(motion: dict, x: np.ndarray, box: Box | None = None) -> np.ndarray:
    """Velocity (N, d) [m/s] of the rigid motion ``V + omega x (x - c)`` at points (N, d)."""
    spin = motion["angular_velocity"]
    if not np.any(spin):
        return np.broadcast_to(motion["velocity"], np.shape(x))  # a translation (often at rest)
    rel = minimum_image(np.asarray(x, dtype=float) - motion["center"], box)
    if rel.shape[1] == 2:
        return motion["velocity"] + float(spin) * np.column_stack([-rel[:, 1], rel[:, 0]])
    return motion["velocity"] + np.cross(spin, rel)


def rigid_gradient(motion: dict, dimension: int) -> np.ndarray:
    """Gradient (d, d) [1/s] of the rigid velocity field (the spin tensor)."""
    spin = motion["angular_velocity"]
    if dimension == 2:
        w = float(spin)
        return np.array([[0.0, -w], [w, 0.0]])
    wx, wy, wz = spin
    return np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])


def fit_rigid_motion(position: np.ndarray, velocity: np.ndarray, *, rotation: bool = True,
                     axis: np.ndarray | None = None) -> dict:
    """Least-squares rigid motion (translation + rotation about the centroid) of wall particles.

    ``position``/``velocity`` (N, d); non-finite rows are ignored. ``rotation=False`` fits a
    translation only (a wall spanning a periodic box cannot rotate, and a rotation fitted to
    non-rigid wall velocities, such as mirrored ghost values, would bias every slope). Returns the
    motion dict of :func:`parse_motion` plus ``residual`` [m/s], the RMS misfit. A fitted rotation
    is dropped (translation only) unless it leaves a residual below 10 % of the velocity spread.
    ``axis`` (3,) (3D): the rotation is about that direction only (a cylinder spanning a periodic
    box along its axis: the coordinate along the axis, meaningless across the period, does not enter).
    """
    good = finite_rows(position) & finite_rows(velocity)
    dim = position.shape[1]
    if not good.any():
        return {"velocity": np.zeros(dim), "angular_velocity": 0.0 if dim == 2 else np.zeros(3),
                "center": np.zeros(dim), "residual": float("nan")}
    if not rotation:
        # a translation: column by column, no (N, d) temporaries
        keep = np.flatnonzero(good)
        c = np.array([np.take(position[:, k], keep).mean() for k in range(dim)])
        vel = np.empty(dim)
        sq = np.zeros(len(keep))
        for k in range(dim):
            v_k = np.take(velocity[:, k], keep)
            vel[k] = v_k.mean()
            sq += (v_k - vel[k]) ** 2
        return {"velocity": vel, "angular_velocity": 0.0 if dim == 2 else np.zeros(3), "center": c,
                "residual": float(np.sqrt(np.mean(sq)))}
    x, v = position[good], velocity[good]
    c = x.mean(axis=0)
    vel = v.mean(axis=0)
    r, dv = x - c, v - vel
    if not rotation:
        spin = 0.0 if dim == 2 else np.zeros(3)
    elif axis is not None and dim == 3:
        a = _unit(np.asarray(axis, dtype=float))
        arm = np.cross(a, r)  # d(velocity)/d(omega) for a spin omega about a
        denom = float(np.sum(arm * arm))
        spin = a * (float(np.sum(arm * dv)) / denom if denom > 0 else 0.0)
    elif dim == 2:
        denom = float(np.sum(r * r))
        spin = float(np.sum(r[:, 0] * dv[:, 1] - r[:, 1] * dv[:, 0]) / denom) if denom > 0 else 0.0
    else:
        inertia = np.sum(r * r) * np.eye(3) - r.T @ r
        spin = np.linalg.lstsq(inertia, np.cross(r, dv).sum(axis=0), rcond=1e-10)[0]
    motion = {"velocity": vel, "angular_velocity": spin, "center": c}
    resid = v - rigid_velocity(motion, x)
    motion["residual"] = float(np.sqrt(np.mean(np.sum(resid**2, axis=1))))
    if rotation and np.any(spin):
        # keep the rotation only if it explains the velocities (rigid to 10 % of the spread); a
        # rotation fitted to non-rigid wall velocities (mirrored ghost values) would bias the slopes
        spread = float(np.sqrt(np.mean(np.sum(dv**2, axis=1))))
        if not motion["residual"] <= 0.1 * spread:
            return fit_rigid_motion(position, velocity, rotation=False)
    return motion
