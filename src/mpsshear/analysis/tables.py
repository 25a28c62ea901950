"""The tables of an analysis: ``summary.csv`` (per time and body) and ``errors.csv`` (against the
reference flow), as pandas DataFrames built from the merged result Dataset."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import xarray as xr

from mpsshear.analysis.combine import WALL_BODY
from mpsshear.datamodel import UNPHYSICAL_TIME_SOURCES, times_are_physical  # noqa: F401 (named here before)
from mpsshear.errors import CaseError
from mpsshear.estimators import status as st
from mpsshear.region import region_mask, region_of


#: in 3D a stress is signed by the 2D convention only where it lies this close to the in-plane tangent
#: (|cos| of the angle between them, here 60 degrees); elsewhere its magnitude is positive
IN_PLANE_COS = 0.5
#: an analytic value below this fraction of the flow's scale counts as zero (no relative error)
ZERO_FRACTION = 1e-6


def signed_magnitude(vectors: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """3D vectors (..., 3) as signed scalars (...): the magnitude, negative where the vector points
    against the in-plane tangent ``t = (n_y, -n_x, 0)/|.|`` of ``normal`` (the 2D sign convention, for
    flows in the (x, y) plane such as the reference flows) within 60 degrees; positive otherwise
    (z-normal walls, a pipe's axial shear). NaN where the vector is."""
    t2 = np.stack([normal[..., 1], -normal[..., 0], np.zeros(normal.shape[:-1])], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t2 /= np.linalg.norm(t2, axis=-1, keepdims=True)
        size = np.linalg.norm(vectors, axis=-1)
        along = np.einsum("...i,...i->...", vectors, np.nan_to_num(t2))
        return np.where(along < -IN_PLANE_COS * size, -size, size)


def _flat(result: xr.Dataset) -> pd.DataFrame:
    """One row per (time, wall point) that exists and lies in the result's region (``attrs["region"]``,
    default everywhere): time, body, status, shear_rate, stress.

    2D: the signed values along the tangent. 3D (vectors): :func:`signed_magnitude`, and the
    magnitude as ``wall_shear_stress_magnitude``.
    """
    body = result[WALL_BODY].values.astype(str)
    times = np.broadcast_to(result["time"].values[:, None], body.shape)
    rate = result["shear_rate"].values
    tau = result["wall_shear_stress"].values
    columns = {}
    if tau.ndim == 3:
        columns["wall_shear_stress_magnitude"] = np.linalg.norm(tau, axis=-1).ravel()
        normal = result["normal"].values
        rate, tau = signed_magnitude(rate, normal), signed_magnitude(tau, normal)
    inside = region_mask(result["position"].values, result["axis"].values, region_of(result.attrs))
    frame = pd.DataFrame({
        "time": times.ravel(), "body": body.ravel(), "status": result["status"].values.ravel(),
        "shear_rate": rate.ravel(), "wall_shear_stress": tau.ravel(), **columns,
    })
    return frame[(frame["body"] != "") & (frame["body"] != "nan") & inside.ravel()]


def failed_code(result: xr.Dataset) -> int:
    """The first status value whose estimate is not trusted (``too_few_neighbors``): values below it
    (ok, and the flags that keep their estimate, such as a fallback used) are trusted."""
    status = result["status"]
    values = np.atleast_1d(status.attrs.get("flag_values", []))
    meanings = str(status.attrs.get("flag_meanings", "")).split()
    return int(dict(zip(meanings, values.tolist())).get("too_few_neighbors", st.FAILED))


def summary_table(result: xr.Dataset) -> pd.DataFrame:
    """Per time and body: counts, mean/min/max of shear rate [s-1] and stress [Pa], and the body totals
    (:func:`body_totals`: viscous ``drag_force`` and ``torque``, the viscous / pressure / total split,
    coefficients; 2D per unit depth).

    Counts: ``n_wall`` wall particles, ``n_ok`` with status ok, ``n_flagged`` with any other status
    (a fallback used, or failed), ``n_failed`` whose estimate is not trusted, ``n_trusted_in_drag`` =
    ``n_wall - n_failed``: the estimates kept (ok or a soft flag) that :func:`mpsshear.drag` sums. The statistics are over
    the trusted estimates (status below ``too_few_neighbors``: ok or a fallback used), the estimates
    :func:`mpsshear.drag` sums; ``wall_shear_stress_mean_all`` is the mean over every finite estimate,
    trusted or not (what a method that never flags would report).
    """
    frame = _flat(result)
    frame["ok"] = frame["status"] == 0
    frame["failed"] = frame["status"] >= failed_code(result)
    keys = ["time", "body"]
    counts = frame.groupby(keys, sort=True).agg(n_wall=("status", "size"), n_ok=("ok", "sum"),
                                                n_failed=("failed", "sum")).reset_index()
    counts["n_flagged"] = counts["n_wall"] - counts["n_ok"]
    counts["n_trusted_in_drag"] = counts["n_wall"] - counts["n_failed"]
    trusted = frame[~frame["failed"]]
    stats = trusted.groupby(keys, sort=True).agg(
        shear_rate_mean=("shear_rate", "mean"), shear_rate_min=("shear_rate", "min"), shear_rate_max=("shear_rate", "max"),
        wall_shear_stress_mean=("wall_shear_stress", "mean"), wall_shear_stress_min=("wall_shear_stress", "min"),
        wall_shear_stress_max=("wall_shear_stress", "max"),
    ).reset_index()
    every = frame.groupby(keys, sort=True).agg(wall_shear_stress_mean_all=("wall_shear_stress", "mean")).reset_index()
    if "wall_shear_stress_magnitude" in frame:
        magnitude = trusted.groupby(keys, sort=True).agg(
            wall_shear_stress_magnitude_mean=("wall_shear_stress_magnitude", "mean")).reset_index()
        every = every.merge(magnitude, on=keys, how="left")
    table = counts.merge(stats, on=keys, how="left").merge(every, on=keys, how="left")
    totals = body_totals(result)
    if totals is not None:
        table = table.merge(totals, on=keys, how="left")
    return table[[c for c in _summary_columns(table) if c in table]]


def _summary_columns(table: pd.DataFrame) -> list[str]:
    lead = ["time", "body", "n_wall", "n_ok", "n_trusted_in_drag", "n_flagged", "n_failed"]
    stats = [f"{q}_{s}" for q in ("shear_rate", "wall_shear_stress") for s in ("mean", "min", "max")]
    stats.append("wall_shear_stress_mean_all")
    rest = [c for c in table.columns if c not in lead + stats]
    return lead + stats + rest


#: per-body totals of :func:`mpsshear.drag` copied into summary.csv, in this order (vectors: one column per
#: component, ``_x``/``_y``/``_z``); ``drag_force_*`` and ``torque`` are the VISCOUS part (kept by name)
BODY_COLUMNS = ("drag_force", "torque", "coverage", "region_fraction", "viscous_force", "pressure_force", "total_force",
                "viscous_torque", "pressure_torque", "total_torque", "pressure_coverage", "pressure_reference",
                "drag_coefficient", "drag_coefficient_viscous", "drag_coefficient_pressure",
                "lift_coefficient", "lift_coefficient_viscous", "lift_coefficient_pressure",
                "moment_coefficient", "moment_coefficient_viscous", "moment_coefficient_pressure")


def body_totals(result: xr.Dataset) -> pd.DataFrame | None:
    """Per time and body, the totals of :func:`mpsshear.drag` (:data:`BODY_COLUMNS`) as a table:
    ``drag_force_<axis>`` [N m-1 in 2D, N in 3D] and ``torque`` [N in 2D, N m in 3D] are the viscous
    force and torque; ``viscous_/pressure_/total_force_<axis>`` and ``_torque`` (2D about z, 3D per
    component) the split; ``coverage`` / ``pressure_coverage`` the trusted fractions of the surface;
    the coefficients where the case gives reference values."""
    if "drag_force" not in result:
        return None
    force = result["drag_force"].transpose("time", "body", "axis")
    times, bodies = force["time"].values, force["body"].values.astype(str)
    if not len(bodies):  # no wall point estimated anywhere: nothing to total (a reshape of nothing failed)
        return None
    rows = len(times) * len(bodies)
    table = pd.DataFrame({"time": np.repeat(times, len(bodies)), "body": np.tile(bodies, len(times))})
    for name in BODY_COLUMNS:
        if name not in result or result[name].dims[:2] != ("time", "body"):
            continue
        var = result[name]
        if var.ndim == 2:
            table[name] = var.values.reshape(rows)
        else:
            comp = var.dims[2]
            values = var.values.reshape(rows, -1)
            labels = var[comp].values.astype(str) if comp in var.coords else ["x", "y", "z"][:values.shape[1]]
            for j, a in enumerate(labels):
                table[f"{name}_{a}"] = values[:, j]
    return table


STEADY_NOTE = ("times come from file numbers: compared with the steady state; give a .pvd or the times "
               "(--times FILE) for start-up comparisons")


def wall_centres(result: xr.Dataset) -> dict:
    """``{(time, body): mean position (dim,) [m]}`` of each body's wall particles at each time."""
    body = result[WALL_BODY].values.astype(str)
    pos = result["position"].transpose("time", "wall", "axis").values
    times = result["time"].values
    centres = {}
    for name in np.unique(body):  # loop over bodies (a handful), not particles
        if name in ("", "nan"):
            continue
        mask = (body == name)[..., None]
        with np.errstate(invalid="ignore"):
            mean = np.where(mask, pos, 0.0).sum(axis=1) / mask.sum(axis=1)
        centres.update({(float(t), name): mean[i] for i, t in enumerate(times)})
    return centres


def error_table(result: xr.Dataset, case: dict, *, steady: bool | None = None,
                summary: pd.DataFrame | None = None) -> pd.DataFrame:
    """Estimate against the analytic start-up solution at each snapshot's time, per time and body.

    Rows: quantity ``wall_shear_stress`` [Pa] (mean over the trusted estimates), and ``torque`` [N]
    for cylinder walls or ``drag_force_x`` [N m-1] for plane walls, per unit depth (3D totals are
    divided by the periodic z length; without one they are left out). ``relative_error`` =
    |estimate - analytic| / |analytic|, NaN where the analytic value is ~0 (at most ``ZERO_FRACTION``
    of the flow's scale: the largest analytic magnitude of that quantity in the table or at steady
    state; e.g. at t = start). With a region, the analytic totals are those of the part of the wall
    inside it (times the body's ``region_fraction``).

    ``summary``: the result's :func:`summary_table`, when the caller has made it already.
    ``steady``: compare with the steady state (``t = inf``) instead; default: when the snapshot
    times are not physical (see :func:`times_are_physical`). The ``time`` column keeps the
    snapshot times; ``analytic_time`` [s] is the time the analytic value is taken at (``inf``).
    Bodies the case does not declare (walls found from the particles) are matched to the
    reference flow's nearest wall by the mean position of their particles. ``table.attrs["notes"]``
    lists the steady-state comparison and the bodies that could not be matched (left out).
    """
    from mpsshear import analytic

    if steady is None:
        steady = not times_are_physical(result)
    if summary is None:
        summary = summary_table(result)
    depth = 1.0
    if int(result.attrs.get("dimension", result.sizes.get("axis", 2))) == 3:
        z = (case.get("periodic") or {}).get("z")
        depth = float(z[1] - z[0]) if z else None
    surfaces = {w["name"]: w.get("surface") or {} for w in case.get("walls") or []}
    centres = wall_centres(result)
    rows, unmatched = [], {}
    for (t, body), group in summary.groupby(["time", "body"], sort=True):  # per (time, body), not per particle
        row = group.iloc[0]
        at = math.inf if steady else float(t)
        near = None if body in surfaces else centres.get((float(t), body))
        try:
            exact_tau = analytic.wall_shear_stress(case, body, at, near=near)
        except CaseError as error:
            unmatched.setdefault(body, str(error))
            continue
        steady_tau = analytic.wall_shear_stress(case, body, math.inf, near=near)
        rows.append(("wall_shear_stress", "Pa", t, body, exact_tau, row.get("wall_shear_stress_mean", np.nan), at,
                     steady_tau))
        if depth is None:
            continue
        kind = analytic.reference_wall(case, body, near=near).kind
        part = row.get("region_fraction", 1.0)
        if kind == "cylinder" and "torque" in row:
            exact = [part * analytic.torque_per_length(case, body, when, near=near) for when in (at, math.inf)]
            rows.append(("torque", "N", t, body, exact[0], row["torque"] / depth, at, exact[1]))
        elif kind == "plane" and "drag_force_x" in row and (case.get("periodic") or {}).get("x"):
            exact = [part * float(analytic.drag_per_length(case, body, when, near=near)[0]) for when in (at, math.inf)]
            rows.append(("drag_force_x", "N m-1", t, body, exact[0], row["drag_force_x"] / depth, at, exact[1]))
    table = pd.DataFrame(rows, columns=["quantity", "units", "time", "body", "analytic", "estimate", "analytic_time",
                                       "steady"])
    table["error"] = table["estimate"] - table["analytic"]
    size = table["analytic"].abs()
    scale = pd.concat([size, table["steady"].abs()], axis=1).max(axis=1).groupby(table["quantity"]).transform("max")
    zero = size <= ZERO_FRACTION * scale
    table["relative_error"] = np.where(zero, np.nan, table["error"].abs() / size.where(~zero, 1.0))
    table = table[["time", "body", "quantity", "units", "analytic", "estimate", "error", "relative_error",
                   "analytic_time"]].copy()
    notes = [STEADY_NOTE] if steady else []
    notes += [f"body {body!r} not compared with the reference flow: {reason}" for body, reason in unmatched.items()]
    table.attrs["notes"] = notes
    return table
