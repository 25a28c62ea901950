"""The momentum balance of a periodic channel, checked on the series (issue 22, item 1).

In a channel periodic along the drive, with two plane walls at rest facing each other, the fluid's
momentum changes as ``dP/dt = rho g V - F_walls``: at steady state the walls' total drag along the
drive equals the body force on the fluid, ``rho g_k V`` (V the fluid volume between the walls, per unit
depth in 2D). A body force, density or viscosity that the particles contradict (a sign flipped, a
factor, kinematic for dynamic) breaks that equality whatever the per-point fits say.

The check needs a steady drag, which one snapshot cannot show: from the last three snapshots, the
remaining approach to steady state is bounded by the channel's slowest viscous mode,
``tau = h^2 / (pi^2 nu)`` (h the gap, nu = mu / rho): a drag that still changes by ``dF`` over ``dt``
has at most ``dF e / (1 - e)`` left to go, ``e = exp(-dt / tau)``. Where that tail, over either of the
last two intervals, or the spread of the last three drags exceeds :data:`MAX_TAIL` of the drag (a
flow still starting, or an SPH run's drag oscillating), the series is not steady and nothing is claimed. Otherwise the
extrapolated drag is compared with ``rho g_k V``; beyond :data:`TOLERANCE` it is a warning naming the
terms and both values (the per-snapshot check of :mod:`mpsshear.estimators.balance` flags the points).
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from mpsshear.datamodel import times_are_physical
from mpsshear.errors import CaseError
from mpsshear.estimators.compatible import reference_body_force

#: relative mismatch of the steady drag and the body force beyond which the balance is contradicted
#: (SPH densities fluctuate by about 1 %, the default's channel drag is within 0.5 %)
TOLERANCE = 0.05
#: largest remaining approach to steady state, relative to the drag, at which the series counts as steady
MAX_TAIL = 0.02
#: a wall's mean normal within this angle of a coordinate axis counts as a plane across that axis
NORMAL_COS = float(np.cos(np.radians(2.0)))


def _planes(result: xr.Dataset, periodic: list[int]):
    """``(axis j, gap h [m])`` of two plane walls facing each other across a non-periodic axis, else None."""
    bodies = [str(b) for b in result["body"].values]
    if len(bodies) != 2 or "wall_body" not in result:
        return None
    last = result.isel(time=-1)
    owner = last["wall_body"].values.astype(str)
    normals, levels = [], []
    for name in bodies:
        mine = owner == name
        n = np.nanmean(last["normal"].values[mine], axis=0)
        if not mine.any() or not np.all(np.isfinite(n)):
            return None
        n = n / np.linalg.norm(n)
        j = int(np.argmax(np.abs(n)))
        if abs(n[j]) < NORMAL_COS or j in periodic:
            return None
        normals.append((j, np.sign(n[j])))
        levels.append(float(np.nanmedian(last["position"].values[mine, j])))
    (j0, s0), (j1, s1) = normals
    if j0 != j1 or s0 == s1:
        return None
    return j0, abs(levels[1] - levels[0])


def check(result: xr.Dataset, case: dict | None) -> dict | None:
    """The channel's drag balance: a dict (``status`` "ok", "contradicted" or "not_steady", the drive axis,
    the extrapolated drag ``drag`` and ``body_force_total`` [N m-1 in 2D, N in 3D], their ``ratio``, and
    ``message`` when contradicted), or None where the check does not apply (not a periodic channel of two
    plane walls at rest with a body force along a periodic axis, fewer than three snapshots, times that are
    file numbers, or walls not trusted everywhere)."""
    if not case or "drag_force" not in result or result.sizes.get("time", 0) < 3:
        return None
    try:  # the body force the default builds into its fit: the case's, else its reference flow's drive
        g, source = reference_body_force(case)
    except CaseError:
        return None  # the two disagree: the estimators have refused the case already
    if g is None:
        return None
    if not times_are_physical(result):
        return None
    rho = (case.get("fluid") or {}).get("density")
    mu = result.attrs.get("viscosity")
    axes = [str(a) for a in result["axis"].values]
    box = case.get("periodic") or {}
    periodic = [axes.index(a) for a in box if a in axes]
    if rho is None or mu is None or not periodic:
        return None
    if any((w.get("motion") or {}).get("velocity") is not None and np.any(w["motion"]["velocity"])
           or (w.get("motion") or {}).get("angular_velocity") for w in case.get("walls") or []):
        return None
    drives = [k for k in periodic if k < len(g) and g[k] != 0.0]
    planes = _planes(result, periodic)
    if len(drives) != 1 or planes is None:
        return None
    k, (j, gap) = drives[0], planes
    if "coverage" in result and not bool(np.all(result["coverage"].isel(time=slice(-3, None)).values >= 0.999)):
        return None
    length = float(np.prod([box[axes[p]][1] - box[axes[p]][0] for p in periodic]))
    expected = float(rho) * g[k] * gap * length
    times = result["time"].values.astype(float)
    drag = result["drag_force"].isel(axis=k).sum("body").values.astype(float)
    if not (np.all(np.isfinite(drag[-3:])) and np.all(np.isfinite(times[-3:]))) or expected == 0.0:
        return None
    tau = gap ** 2 / (np.pi ** 2 * float(mu) / float(rho))
    tails = []
    for a, b in ((-2, -1), (-3, -2)):  # both intervals: an oscillating drag may pause in one of them
        dt = times[b] - times[a]
        e = np.exp(-dt / tau) if dt > 0 else 1.0
        tails.append((drag[b] - drag[a]) * e / (1.0 - e) if e < 1.0 else np.inf)
    tail = tails[0]
    spread = float(np.ptp(drag[-3:]))
    out = {"axis": axes[k], "drag": float(drag[-1] + tail) if np.isfinite(tail) else None,
           "body_force_total": expected, "body_force_source": source, "slowest_time_s": float(tau)}
    if not np.all(np.isfinite(tails)) or max(abs(t) for t in tails) > MAX_TAIL * abs(drag[-1]) \
            or spread > MAX_TAIL * abs(drag[-1]):
        return {**out, "status": "not_steady", "ratio": None}
    ratio = out["drag"] / expected
    out["ratio"] = float(ratio)
    if abs(ratio - 1.0) <= TOLERANCE:
        return {**out, "status": "ok"}
    unit = "N/m" if len(axes) == 2 else "N"
    message = (f"the walls' total drag along {axes[k]} at steady state is {out['drag']:.4g} {unit}, {ratio:.3g} times "
               f"the body force on the fluid (density {float(rho):g} x body force {g[k]:g} ({source}) x fluid volume "
               f"{gap * length:.4g} = {expected:.4g} {unit}): the momentum balance of the channel is contradicted; "
               "check the case's body force, density and viscosity")
    return {**out, "status": "contradicted", "message": message}


def attach(result: xr.Dataset, verdict: dict | None) -> xr.Dataset:
    """``result`` with ``attrs["drag_balance"]`` (JSON of the verdict, "null" where it does not apply)."""
    result.attrs["drag_balance"] = json.dumps(verdict)
    return result
