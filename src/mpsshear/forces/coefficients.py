"""Force and moment coefficients per body from the case's ``coefficients`` entry (OpenFOAM forceCoeffs).

``q = 1/2 rho U^2`` with ``U = velocity`` [m/s] and ``rho = density`` (default the fluid's) [kg m-3];
``A_ref = length`` per unit depth in 2D, ``area`` [m2] in 3D:

    C_D = F . e_D / (q A_ref)      C_L = F . e_L / (q A_ref)      C_m = M_c . e_P / (q A_ref L_ref)

``e_D = drag_direction`` (default x), ``e_L = lift_direction`` (default y; perpendicular to e_D),
pitch axis ``e_P = e_D x e_L`` (z in 2D), ``M_c`` the moment about ``moment_centre`` (default each
body's ``torque_centre``): ``M_c = M + (c_torque - c_moment) x F``; ``L_ref = length`` (in 3D without
``length`` C_m is NaN, said in its ``missing`` attribute). Each coefficient comes whole (from the total
force) and split into its ``_viscous`` and ``_pressure`` parts; the wall pressure coefficient along the
surface is ``C_p = (p - p_inf) / q`` with ``p_inf = pressure`` (default: the body's
``pressure_reference``, the area mean on a closed body).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

PARTS = {"": "total", "_viscous": "viscous", "_pressure": "pressure"}


def reference(case: dict) -> dict | None:
    """The normalised ``coefficients`` entry of ``case`` (see :func:`mpsshear.case.load_case`), or None."""
    return (case or {}).get("coefficients")


def dynamic_pressure(coef: dict, case: dict) -> float:
    """``1/2 rho U^2`` [Pa] (NaN when the density is unknown)."""
    rho = coef.get("density")
    if rho is None:
        rho = ((case or {}).get("fluid") or {}).get("density")
    return 0.5 * float(np.nan if rho is None else rho) * float(coef["velocity"]) ** 2


def _moment_about(out: xr.Dataset, part: str, centre: np.ndarray, dim: int) -> np.ndarray:
    """Moment of ``part`` about ``centre`` (dim,) [m]: (time, body) about z in 2D, (time, body, 3) in 3D."""
    force = out[f"{part}_force"].values  # (time, body, dim)
    torque = out[f"{part}_torque"].values
    shift = out["torque_centre"].values - centre  # (body, dim): c_torque - c_moment
    if dim == 2:
        return torque + shift[None, :, 0] * force[..., 1] - shift[None, :, 1] * force[..., 0]
    return torque + np.cross(np.broadcast_to(shift, force.shape), force)


def add_coefficients(out: xr.Dataset, case: dict) -> xr.Dataset:
    """``out`` (the body totals of :func:`mpsshear.drag`) with ``drag_coefficient``, ``lift_coefficient``,
    ``moment_coefficient`` (time, body) and their ``_viscous``/``_pressure`` parts, where the case has a
    ``coefficients`` entry; unchanged otherwise."""
    coef = reference(case)
    if not coef:
        return out
    dim = int(out.attrs.get("dimension", out.sizes["axis"]))
    q = dynamic_pressure(coef, case)
    area = float(coef["length"] if dim == 2 else coef["area"])
    length = coef.get("length")
    e_d = np.asarray(coef["drag_direction"], dtype=float)
    e_l = np.asarray(coef["lift_direction"], dtype=float)
    pitch = np.cross(np.resize(np.append(e_d, 0.0), 3)[:3], np.resize(np.append(e_l, 0.0), 3)[:3])
    centre = coef.get("moment_centre")
    centres = out["torque_centre"].values if centre is None else np.broadcast_to(np.asarray(centre, float),
                                                                                  out["torque_centre"].shape)
    scale = q * area
    why = "" if np.isfinite(q) else "the density is unknown: set coefficients.density or fluid.density"
    m_why = why or ("" if length is not None else "no reference length: set coefficients.length")
    for suffix, part in PARTS.items():
        force = out[f"{part}_force"].values
        common = {"units": "1", "velocity": float(coef["velocity"]), "reference_area": area,
                  "dynamic_pressure": q, **({"missing": why} if why else {})}
        out[f"drag_coefficient{suffix}"] = (("time", "body"), force @ e_d / scale, {
            **common, "long_name": f"drag coefficient ({part}): F . drag_direction / (1/2 rho U^2 A_ref)"})
        out[f"lift_coefficient{suffix}"] = (("time", "body"), force @ e_l / scale, {
            **common, "long_name": f"lift coefficient ({part}): F . lift_direction / (1/2 rho U^2 A_ref)"})
        moment = np.stack([_moment_about(out.isel(body=[k]), part, centres[k], dim)[:, 0]
                           for k in range(out.sizes["body"])], axis=1) if out.sizes["body"] else \
            np.zeros((out.sizes["time"], 0) + (() if dim == 2 else (3,)))
        m = moment if dim == 2 else moment @ pitch
        m_attrs = {**common, "long_name": f"moment coefficient ({part}) about moment_centre along the pitch axis "
                                          "drag_direction x lift_direction: M / (1/2 rho U^2 A_ref L_ref)",
                   **({"missing": m_why} if m_why else {})}
        out[f"moment_coefficient{suffix}"] = (("time", "body"), m / (scale * (np.nan if length is None else
                                                                              float(length))), m_attrs)
    out["moment_centre"] = (("body", "axis"), np.array(centres, dtype=float),
                            {"units": "m", "long_name": "point the moment coefficient is taken about"})
    out.attrs["coefficients"] = _json(coef, q)
    return out


def _json(coef: dict, q: float) -> str:
    import json

    return json.dumps({**coef, "dynamic_pressure": q})


def pressure_coefficient(p: np.ndarray, p_inf: np.ndarray, coef: dict, case: dict) -> np.ndarray:
    """``C_p = (p - p_inf) / (1/2 rho U^2)`` of wall pressures ``p`` [Pa] (any shape, ``p_inf`` broadcast)."""
    if coef.get("pressure") is not None:
        p_inf = float(coef["pressure"])
    return (np.asarray(p, dtype=float) - p_inf) / dynamic_pressure(coef, case)
