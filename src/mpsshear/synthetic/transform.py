"""Whole-scene transforms of a synthetic (or any) scene and its case, for invariance checks."""

from __future__ import annotations

import copy

import numpy as np
import xarray as xr


def transform_scene(ds: xr.Dataset, *, rotation=None, translation=None, length_scale: float = 1.0,
                    velocity_scale: float = 1.0, mass_scale: float = 1.0) -> xr.Dataset:
    """The same scene rotated (d, d), translated (d,) [m] and rescaled, with its case transformed.

    Positions become ``length_scale * R x + translation``, velocities ``velocity_scale * R v``;
    density scales by ``mass_scale / length_scale^3`` and viscosity by
    ``mass_scale / (length_scale * time_scale)`` with ``time_scale = length_scale / velocity_scale``.
    Periodic axes survive only when the rotation maps them onto themselves; the reference flow is
    dropped (it is defined in the untransformed frame) unless the transform is a pure rescaling.
    """
    case = json_case(ds)
    dim = ds.sizes["axis"]
    rot = np.eye(dim) if rotation is None else np.asarray(rotation, dtype=float)
    shift = np.zeros(dim) if translation is None else np.asarray(translation, dtype=float)
    time_scale = length_scale / velocity_scale
    out = ds.copy()
    pos = np.einsum("ij,tpj->tpi", rot, ds["position"].values) * length_scale + shift
    vel = np.einsum("ij,tpj->tpi", rot, ds["velocity"].values) * velocity_scale
    out["position"] = (ds["position"].dims, pos, ds["position"].attrs)
    out["velocity"] = (ds["velocity"].dims, vel, ds["velocity"].attrs)
    out = out.assign_coords(time=ds["time"].values * time_scale)
    out["time"].attrs.update(ds["time"].attrs)
    if case is not None:
        case = copy.deepcopy(case)
        case["spacing"] = case["spacing"] * length_scale if case.get("spacing") else case.get("spacing")
        fl = case["fluid"]
        if fl.get("density") is not None:
            fl["density"] = fl["density"] * mass_scale / length_scale**3
        if fl.get("viscosity") is not None:
            fl["viscosity"] = fl["viscosity"] * mass_scale / (length_scale * time_scale)
        axes = "xyz"[:dim]
        periodic = {}
        for name, (lo, hi) in (case.get("periodic") or {}).items():
            k = axes.index(name)
            e = np.zeros(dim)
            e[k] = 1.0
            if np.allclose(np.abs(rot @ e), e):
                periodic[name] = sorted([lo * length_scale + shift[k], hi * length_scale + shift[k]])
        case["periodic"] = periodic

        def point(p):
            return list(rot @ np.asarray(p, float) * length_scale + shift)

        for wall in case["walls"]:
            surface = wall.get("surface") or {}
            if "plane" in surface:
                surface["plane"] = {"point": point(surface["plane"]["point"]),
                                    "normal": list(rot @ np.asarray(surface["plane"]["normal"], float))}
            if "cylinder" in surface:
                cyl = surface["cylinder"]
                cyl["center"] = point(cyl["center"])
                cyl["radius"] = cyl["radius"] * length_scale
                if "axis" in cyl:
                    cyl["axis"] = list(rot @ np.asarray(cyl["axis"], float))
            motion = wall.get("motion")
            if motion:
                motion["velocity"] = list(rot @ np.asarray(motion.get("velocity", np.zeros(dim)), float)
                                          * velocity_scale)
                spin = np.asarray(motion.get("angular_velocity", 0.0), float)
                if spin.ndim:
                    spin = rot @ spin * np.linalg.det(rot)
                else:
                    spin = spin * np.linalg.det(rot)
                motion["angular_velocity"] = (spin / time_scale).tolist()
                motion["center"] = point(motion.get("center", np.zeros(dim)))
        pure_scale = rotation is None and translation is None
        if not pure_scale:
            case["reference"] = None
        elif case.get("reference"):
            ref = case["reference"]
            for key in ("height", "y0", "inner_radius", "outer_radius"):
                if key in ref:
                    ref[key] = ref[key] * length_scale
            if "center" in ref:
                ref["center"] = [c * length_scale for c in ref["center"]]
            for key in ("speed",):
                if key in ref:
                    ref[key] = ref[key] * velocity_scale
            if "accel" in ref:
                ref["accel"] = ref["accel"] * length_scale / time_scale**2
            if "omega" in ref:
                ref["omega"] = ref["omega"] / time_scale
            ref["start"] = ref.get("start", 0.0) * time_scale
        import json

        out.attrs["case"] = json.dumps(case)
    return out


def json_case(ds: xr.Dataset) -> dict | None:
    """The case dict attached to a Dataset (a thin alias of :func:`mpsshear.datamodel.case_of`)."""
    from mpsshear.datamodel import case_of

    return case_of(ds)
