"""The point each body's torque is taken about, and the axis a 3D torque is projected on.

Rules, first that applies (``torque_centre_source`` names it per body):

1. ``rotation centre``: the declared motion's ``center`` when the body rotates;
2. ``cylinder centre`` / ``sphere centre``: the declared surface's centre;
3. ``plane point``: a declared plane's ``point`` (a shear force along a channel wall then has no
   moment: the arm lies along the wall);
4. ``surface centroid``: the area-weighted mean of the body's wall points (first snapshot with
   elements), for undeclared walls and meshes: the body's own reference, never the origin of the
   file's coordinates.
"""

from __future__ import annotations

import numpy as np


def _wall_cfg(case: dict, name: str) -> dict:
    return next((w for w in (case or {}).get("walls", []) if w.get("name") == name), None) or {}


def centre_and_axis(case: dict, name: str, dim: int, position: np.ndarray, element: np.ndarray,
                    mine: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """``(centre (dim,) [m], axis (3,) unit, source)`` of body ``name``.

    ``position`` (time, wall, dim) [m] and ``element`` (time, wall) of the result, ``mine`` (time, wall)
    the body's rows (for the centroid rule). ``axis`` is z in 2D; in 3D the cylinder axis, else the
    declared angular velocity's direction, else z.
    """
    wall = _wall_cfg(case, name)
    motion = wall.get("motion") or {}
    surface = wall.get("surface") or {}
    omega = np.atleast_1d(np.asarray(motion.get("angular_velocity", 0.0), dtype=float))
    rotates = bool(motion) and bool(np.any(omega))
    centre, source = None, ""
    if rotates and motion.get("center") is not None:
        centre, source = motion["center"], "rotation centre"
    else:
        for kind in ("cylinder", "sphere"):
            if (surface.get(kind) or {}).get("center") is not None:
                centre, source = surface[kind]["center"], f"{kind} centre"
                break
        else:
            if (surface.get("plane") or {}).get("point") is not None:
                centre, source = surface["plane"]["point"], "plane point"
    if centre is None:
        centre, source = _centroid(position, element, mine, dim), "surface centroid"
    centre = np.resize(np.asarray(centre, dtype=float), dim)
    axis = np.array([0.0, 0.0, 1.0])
    if dim == 3:
        cyl = surface.get("cylinder") or {}
        if cyl.get("axis") is not None:
            axis = np.asarray(cyl["axis"], dtype=float)
        elif rotates and omega.size == 3:
            axis = omega
        axis = axis / np.linalg.norm(axis)
    return centre, axis, source


def _centroid(position: np.ndarray, element: np.ndarray, mine: np.ndarray, dim: int) -> np.ndarray:
    """Area-weighted mean (dim,) [m] of the body's wall points in the first snapshot that has any."""
    for it in range(position.shape[0]):
        w = np.where(mine[it] & np.isfinite(element[it]) & np.isfinite(position[it]).all(axis=-1), element[it], 0.0)
        if w.sum() > 0:
            return (np.nan_to_num(position[it]) * w[:, None]).sum(axis=0) / w.sum()
    return np.zeros(dim)
