"""Viscous drag force and torque per body from a wall-shear result.

``F_body = sum_i tau_i dS_i`` over the body's wall particles, with ``tau_i`` the wall shear stress
vector (``tau t`` in 2D, the 3D vector as it is) and ``dS_i`` its ``surface_element``; the torque
is ``sum_i (x_i - c) x (tau_i dS_i)`` about the body's declared motion centre, else its cylinder
centre (or axis), else the origin. 2D: force per unit depth [N/m], torque per unit depth [N m/m].
3D: [N] and [N m]; ``torque`` is the component along the cylinder axis (or the declared angular
velocity's direction, else z) and ``torque_vector`` the whole vector.

Only estimates that are trusted (status below ``too_few_neighbors``) enter the sums; how much of
the wall they cover is reported (``coverage``: the fraction of the body's surface elements used),
so a sum over a partly failed wall never passes for a complete one; a body with no trusted
estimate at all gets NaN force and torque, never 0.

A ``region`` (see :mod:`mpsshear.region`) restricts the sums to the wall points inside it;
``region_fraction`` is then the fraction of each body's surface inside the region (1 without one).
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from mpsshear.estimators import status as st
from mpsshear.errors import EstimatorError, InputError
from mpsshear.region import check_region, describe, region_mask, region_of

__all__ = ["drag"]


def _centre_and_axis(case: dict, name: str, dim: int):
    wall = next((w for w in (case or {}).get("walls", []) if w.get("name") == name), None) or {}
    motion = wall.get("motion") or {}
    surface = wall.get("surface") or {}
    cyl = surface.get("cylinder") or {}
    centre = motion.get("center", cyl.get("center"))
    centre = np.zeros(dim) if centre is None else np.resize(np.asarray(centre, dtype=float), dim)
    axis = np.array([0.0, 0.0, 1.0])
    if dim == 3:
        if cyl.get("axis") is not None:
            axis = np.asarray(cyl["axis"], dtype=float)
        elif np.ndim(motion.get("angular_velocity", 0.0)) and np.linalg.norm(motion["angular_velocity"]) > 0:
            axis = np.asarray(motion["angular_velocity"], dtype=float)
        axis = axis / np.linalg.norm(axis)
    return centre, axis


def drag(result: xr.Dataset, case: dict | None = None, region=None) -> xr.Dataset:
    """Force and torque per body, per snapshot, from :func:`mpsshear.wall_shear`'s result.

    ``case`` (dict, default the result's ``attrs['case']``) gives each body's torque centre.
    ``region``: a dict ``{"x": (lo, hi), ...}`` [m] (default the result's ``attrs['region']``) or a
    boolean mask over (time, wall) or (wall,): only the wall points inside enter the sums; a region
    without any wall point is an InputError. Returns a Dataset with ``drag_force(time, body, axis)``,
    ``torque(time, body)`` (about ``torque_centre(body, axis)`` [m]), ``coverage(time, body)`` (the trusted fraction of the body's surface in
    the region), ``region_fraction(time, body)`` and ``n_failed(time, body)`` (plus ``torque_vector``
    in 3D).
    """
    for name in ("wall_shear_stress", "surface_element", "position", "body", "status"):
        if name not in result:
            raise EstimatorError(f"the wall-shear result has no {name!r} variable: pass the Dataset returned by "
                                 "mpsshear.wall_shear")
    if case is None:
        raw = result.attrs.get("case")
        case = json.loads(raw) if isinstance(raw, str) else (raw or {})
    dim = int(result.sizes["axis"])
    tau = result["wall_shear_stress"].values
    if dim == 2:
        tau = tau[..., None] * result["tangent"].values  # (time, wall, 2)
    element = result["surface_element"].values
    position = result["position"].values
    body = result["body"].values
    inside = _inside(result, region)
    good = (result["status"].values < st.FAILED) & np.isfinite(tau).all(axis=-1) & np.isfinite(element)
    names = [b for b in dict.fromkeys(body.ravel().tolist()) if b]
    nt = result.sizes["time"]
    force = np.zeros((nt, len(names), dim))
    torque = np.zeros((nt, len(names)))
    torque_vec = np.zeros((nt, len(names), 3))
    coverage = np.zeros((nt, len(names)))
    fraction = np.zeros((nt, len(names)))
    failed = np.zeros((nt, len(names)), dtype=np.int64)
    centres = np.zeros((len(names), dim))
    for k, name in enumerate(names):  # a loop over bodies, not particles
        centre, axis = _centre_and_axis(case, name, dim)
        centres[k] = centre
        every = body == name
        mine = every & inside
        use = mine & good
        f = np.where(use[..., None], tau * np.where(use, element, 0.0)[..., None], 0.0)
        force[:, k] = f.sum(axis=1)
        arm = np.where(use[..., None], position - centre, 0.0)
        if dim == 2:
            torque[:, k] = (arm[..., 0] * f[..., 1] - arm[..., 1] * f[..., 0]).sum(axis=1)
        else:
            tv = np.cross(arm, f).sum(axis=1)
            torque_vec[:, k] = tv
            torque[:, k] = tv @ axis
        total = np.where(mine, np.nan_to_num(element), 0.0).sum(axis=1)
        coverage[:, k] = np.where(use, element, 0.0).sum(axis=1) / np.where(total > 0, total, np.nan)
        whole = np.where(every, np.nan_to_num(element), 0.0).sum(axis=1)
        fraction[:, k] = total / np.where(whole > 0, whole, np.nan)
        failed[:, k] = (mine & ~good).sum(axis=1)
        none = ~use.any(axis=1)  # nothing trusted to sum: the total is unknown, not zero
        force[none, k], torque[none, k], torque_vec[none, k] = np.nan, np.nan, np.nan
    unit_f = "N m-1" if dim == 2 else "N"
    unit_t = "N" if dim == 2 else "N m"
    out = xr.Dataset(
        {
            "drag_force": (("time", "body", "axis"), force,
                           {"units": unit_f, "long_name": "viscous force of the fluid on the body"
                            + (" per unit depth" if dim == 2 else "")}),
            "torque": (("time", "body"), torque, {"units": unit_t, "long_name": "viscous torque about the body's centre"
                                                  + (" per unit depth" if dim == 2 else " (axis component)")}),
            "coverage": (("time", "body"), coverage, {"units": "1", "long_name": "fraction of the wall's surface "
                                                                               "elements with a trusted estimate"}),
            "region_fraction": (("time", "body"), fraction, {"units": "1", "long_name": "fraction of the wall's "
                                                             "surface elements inside the region"}),
            "n_failed": (("time", "body"), failed, {"units": "1", "long_name": "wall particles left out (failed fits)"}),
            "torque_centre": (("body", "axis"), centres, {"units": "m", "long_name": "point the torque is taken about: "
                              "the wall's rotation centre or cylinder centre, else the origin"}),
        },
        coords={"time": result["time"].values, "body": np.array(names, dtype=str), "axis": result["axis"].values},
    )
    if dim == 3:
        out["torque_vector"] = (("time", "body", "xyz"), torque_vec, {"units": "N m", "long_name": "torque vector"})
    out.attrs.update(method=result.attrs.get("method", ""), dimension=dim)
    if "wall_curvature" in result.attrs:  # how each body's curvature entered its fits (wall_shear's trust)
        out.attrs["wall_curvature"] = result.attrs["wall_curvature"]
    return out


def _inside(result: xr.Dataset, region) -> np.ndarray:
    """The (time, wall) mask of the wall points inside ``region`` (a dict, a mask, or None: the result's own)."""
    position = result["position"].values
    if region is None:
        region = region_of(result.attrs)
    if isinstance(region, dict):
        region = check_region(region, axes=[str(a) for a in result["axis"].values])
        inside = region_mask(position, result["axis"].values, region)
        if not (inside & (result["body"].values != "")).any():
            finite = position[np.isfinite(position).all(axis=-1)]
            spans = ", ".join(f"{a} {lo:.4g}..{hi:.4g}" for a, lo, hi in
                              zip(result["axis"].values, finite.min(axis=0), finite.max(axis=0))) if len(finite) else "none"
            raise InputError(f"region {describe(region)} contains no wall point (the wall points span {spans}); "
                             "widen or move the region")
        return inside
    if region is None:
        return np.ones(position.shape[:-1], dtype=bool)
    return np.broadcast_to(np.asarray(region, dtype=bool), position.shape[:-1])
