"""Forces and torques of the fluid on each body from a wall-shear result: viscous, pressure, total.

Per body and snapshot (PHYSICS.md section 7; n the unit normal from the body into the fluid, dS the
``surface_element`` of each wall point):

- ``viscous_force = sum tau_i dS_i`` with ``tau_i`` the wall shear stress vector (``tau t`` in 2D);
- ``pressure_force = -sum (p_i - p_ref) n_i dS_i`` with ``p_i`` the result's ``wall_pressure``
  (:mod:`mpsshear.estimators.wall_pressure`) and ``p_ref`` the area mean where the body's surface
  closes, else 0 (:mod:`mpsshear.forces.integrate`): an SPH background pressure gives no force on a
  closed body;
- ``total_force = viscous_force + pressure_force``;
- the matching torques ``sum (x_i - c) x f_i`` about the body's own reference point ``c``
  (``torque_centre``, :mod:`mpsshear.forces.centres`): a scalar about z in 2D, a vector in 3D.

2D: forces per unit depth [N m-1], torques per unit depth [N]; 3D: [N] and [N m].
``drag_force`` and ``torque`` are kept with their old meaning: the VISCOUS force and the viscous
torque (in 3D its component along the body's axis, ``torque_vector`` the whole vector); they are not
the total drag.

Only trusted estimates (status below ``too_few_neighbors``) enter the sums: ``coverage`` is the
fraction of the body's surface whose shear estimate is trusted, ``pressure_coverage`` the same for
the wall pressure. A body with nothing trusted gets NaN, never 0. A result without wall pressure (no
pressure field in the snapshots) gives the viscous force and NaN pressure and total force, with the
reason in the variables' ``missing`` attribute and in ``pressure_missing(body)``.

A ``region`` (see :mod:`mpsshear.region`) restricts the sums to the wall points inside it;
``region_fraction`` is then the fraction of each body's surface inside it (1 without one). The case's
``coefficients`` entry adds force and moment coefficients (:mod:`mpsshear.forces.coefficients`).
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from mpsshear.errors import EstimatorError, InputError
from mpsshear.estimators import status as st
from mpsshear.forces import integrate
from mpsshear.forces.centres import centre_and_axis
from mpsshear.region import check_region, describe, region_mask, region_of

__all__ = ["drag"]


def _pressure_missing(result: xr.Dataset) -> str:
    """Why the result has no usable wall pressure ('' when it has)."""
    if "wall_pressure" not in result:
        return "the wall-shear result has no wall_pressure variable (made by an older mpsshear)"
    status = result["pressure_status"].values if "pressure_status" in result else None
    if status is not None and np.any(status == st.NO_PRESSURE) and not np.any(status < st.FAILED):
        return "the snapshots have no pressure field"
    return ""


def drag(result: xr.Dataset, case: dict | None = None, region=None) -> xr.Dataset:
    """Viscous, pressure and total force and torque per body, per snapshot, from :func:`mpsshear.wall_shear`.

    ``case`` (dict, default the result's ``attrs['case']``) gives each body's torque centre and the
    ``coefficients`` reference values. ``region``: a dict ``{"x": (lo, hi), ...}`` [m] (default the
    result's ``attrs['region']``) or a boolean mask over (time, wall) or (wall,): only the wall points
    inside enter the sums; a region without any wall point is an InputError.

    Returns a Dataset (dims time, body, axis): ``viscous_force``, ``pressure_force``, ``total_force``
    (time, body, axis); ``viscous_torque``, ``pressure_torque``, ``total_torque`` (time, body) in 2D,
    (time, body, xyz) in 3D, about ``torque_centre(body, axis)`` [m]; ``coverage`` and
    ``pressure_coverage`` (time, body) the trusted fractions of the surface; ``pressure_reference``
    (time, body) [Pa] the pressure removed (closed bodies) or 0; ``surface_closure`` (time, body)
    ``|sum n dS| / sum dS``; ``region_fraction``, ``n_failed``; ``drag_force`` (= ``viscous_force``)
    and ``torque`` (the viscous torque, in 3D along the body axis; ``torque_vector`` the vector), and
    the coefficients where the case asks for them.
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
    normal = result["normal"].values
    body = result["body"].values
    inside = _inside(result, region)
    good = (result["status"].values < st.FAILED) & np.isfinite(tau).all(axis=-1) & np.isfinite(element)
    missing = _pressure_missing(result)
    if missing:
        p = np.full(element.shape, np.nan)
        good_p = np.zeros(element.shape, bool)
    else:
        p = result["wall_pressure"].values
        good_p = ((result["pressure_status"].values < st.FAILED) & np.isfinite(p) & np.isfinite(element)
                  & np.isfinite(normal).all(axis=-1))
    names = [b for b in dict.fromkeys(body.ravel().tolist()) if b]
    nt, nb = result.sizes["time"], len(names)
    tshape = (nt, nb) if dim == 2 else (nt, nb, 3)
    f_v, f_p = np.full((nt, nb, dim), np.nan), np.full((nt, nb, dim), np.nan)
    m_v, m_p = np.full(tshape, np.nan), np.full(tshape, np.nan)
    torque_axis = np.full((nt, nb), np.nan)
    coverage, p_coverage, fraction, closure, p_ref = (np.full((nt, nb), np.nan) for _ in range(5))
    failed = np.zeros((nt, nb), dtype=np.int64)
    centres, sources = np.zeros((nb, dim)), []
    for k, name in enumerate(names):  # a loop over bodies, not particles
        every = body == name
        centre, axis, source = centre_and_axis(case, name, dim, position, element, every)
        centres[k] = centre
        sources.append(source)
        mine = every & inside
        use = mine & good
        f_v[:, k], m_v[:, k] = integrate.viscous(tau, element, position, centre, use)
        torque_axis[:, k] = m_v[:, k] if dim == 2 else m_v[:, k] @ axis
        closure[:, k] = integrate.closure(normal, element, every)
        fraction[:, k] = integrate.area_fraction(element, mine, every)
        # the mean is removed only where it is exact: the whole body summed and its surface closing
        closed = (closure[:, k] < integrate.CLOSED_TOL) & (fraction[:, k] == 1.0)
        use_p = mine & good_p
        if not missing:
            f_p[:, k], m_p[:, k], p_ref[:, k] = integrate.pressure(p, normal, element, position, centre, use_p, closed)
        coverage[:, k] = integrate.area_fraction(element, use, mine)
        p_coverage[:, k] = integrate.area_fraction(element, use_p, mine)
        failed[:, k] = (mine & ~good).sum(axis=1)
    out = _dataset(result, names, dim, f_v, f_p, m_v, m_p, torque_axis, coverage, p_coverage, fraction, closure,
                   p_ref, failed, centres, sources, missing)
    from mpsshear.forces.coefficients import add_coefficients

    return add_coefficients(out, case)


def _dataset(result, names, dim, f_v, f_p, m_v, m_p, torque_axis, coverage, p_coverage, fraction, closure, p_ref,
             failed, centres, sources, missing) -> xr.Dataset:
    unit_f = "N m-1" if dim == 2 else "N"
    unit_t = "N" if dim == 2 else "N m"
    depth = " per unit depth" if dim == 2 else ""
    t_dims = ("time", "body") if dim == 2 else ("time", "body", "xyz")
    t_what = " (about z)" if dim == 2 else " (vector)"
    note = {"missing": f"pressure force unknown: {missing}"} if missing else {}

    def var(dims, values, units, long_name, **extra):
        return (dims, values, {"units": units, "long_name": long_name, **extra})

    f_t, m_t = f_v + f_p, m_v + m_p
    fdims = ("time", "body", "axis")
    out = xr.Dataset(
        {
            "viscous_force": var(fdims, f_v, unit_f, "viscous force of the fluid on the body (sum tau dS)" + depth),
            "pressure_force": var(fdims, f_p, unit_f, "pressure force of the fluid on the body "
                                                      "(-sum (p - pressure_reference) n dS)" + depth, **note),
            "total_force": var(fdims, f_t, unit_f, "total force of the fluid on the body (viscous + pressure)" + depth,
                               **note),
            "viscous_torque": var(t_dims, m_v, unit_t, "viscous torque about torque_centre" + t_what + depth),
            "pressure_torque": var(t_dims, m_p, unit_t, "pressure torque about torque_centre" + t_what + depth, **note),
            "total_torque": var(t_dims, m_t, unit_t, "total torque about torque_centre" + t_what + depth, **note),
            "drag_force": var(fdims, f_v.copy(), unit_f, "VISCOUS force of the fluid on the body (= viscous_force; "
                                                         "the total is total_force)" + depth),
            "torque": var(("time", "body"), torque_axis, unit_t, "VISCOUS torque about torque_centre"
                          + (depth if dim == 2 else " (axis component)")),
            "coverage": var(("time", "body"), coverage, "1", "fraction of the wall's surface elements with a trusted "
                                                             "shear estimate"),
            "pressure_coverage": var(("time", "body"), p_coverage, "1", "fraction of the wall's surface elements "
                                                                        "with a trusted wall pressure"),
            "pressure_reference": var(("time", "body"), p_ref, "Pa", "pressure removed before the pressure sum: the "
                                      "area mean on a closed surface (exact), else 0 (absolute pressure)"),
            "surface_closure": var(("time", "body"), closure, "1", "|sum n dS| / sum dS over the body's elements "
                                   f"(closed below {integrate.CLOSED_TOL:g})"),
            "region_fraction": var(("time", "body"), fraction, "1", "fraction of the wall's surface elements inside "
                                                                    "the region"),
            "n_failed": var(("time", "body"), failed, "1", "wall particles left out (failed shear fits)"),
            "torque_centre": var(("body", "axis"), centres, "m", "point the torques are taken about "
                                 "(torque_centre_source)"),
            "torque_centre_source": (("body",), np.array(sources, dtype=str),
                                     {"long_name": "rule that chose torque_centre: rotation centre, cylinder/sphere "
                                                   "centre, plane point or surface centroid"}),
            "pressure_missing": (("body",), np.array([missing] * len(names), dtype=str),
                                 {"long_name": "why the pressure force is unknown ('' when known)"}),
        },
        coords={"time": result["time"].values, "body": np.array(names, dtype=str), "axis": result["axis"].values},
    )
    if dim == 3:
        out["torque_vector"] = (("time", "body", "xyz"), m_v.copy(), {"units": "N m", "long_name": "VISCOUS torque "
                                                                      "vector (= viscous_torque)"})
        out = out.assign_coords(xyz=["x", "y", "z"])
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
