"""Figures of the forces on bodies (matplotlib, off-screen): the wall shear stress and the pressure
coefficient along each closed body's surface, and each body's force history.

They read the merged result of an analysis (the wall-shear result with the totals of
:func:`mpsshear.drag`: ``viscous_force``, ``pressure_force``, ``total_force``, ``torque_centre``,
``pressure_reference``, ``surface_closure``, and the coefficients where the case gives them).
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

OK = 0
FAILED = 10  # status values from here on carry no estimate (estimators.status.FAILED)


def _body_rows(result: xr.Dataset, body: str) -> np.ndarray:
    name = "wall_body" if "wall_body" in result else "body"
    return result[name].values.astype(str) == body


def surface_angle(position: np.ndarray, centre: np.ndarray, direction: np.ndarray | None = None) -> np.ndarray:
    """The unwrapped coordinate [deg] of wall points ``position`` (M, d) about ``centre`` (d,): 2D the polar
    angle in (-180, 180]; 3D the angle from ``direction`` (default x), 0 at the front stagnation point
    of a stream along it... 180 at the rear."""
    rel = position - centre
    if position.shape[1] == 2:
        return np.degrees(np.arctan2(rel[:, 1], rel[:, 0]))
    e = np.array([1.0, 0.0, 0.0]) if direction is None else np.asarray(direction, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = rel @ e / np.linalg.norm(rel, axis=1)
    return np.degrees(np.arccos(np.clip(-c, -1.0, 1.0)))


def closed_bodies(result: xr.Dataset, tol: float = 0.01) -> list[str]:
    """Bodies whose surface closes (``surface_closure`` below ``tol`` at the last snapshot)."""
    if "surface_closure" not in result:
        return []
    last = result["surface_closure"].isel(time=-1)
    return [str(b) for b, c in zip(last["body"].values, last.values) if np.isfinite(c) and c < tol]


def surface_figure(result: xr.Dataset, body: str) -> Figure:
    """Wall shear stress [Pa] (2D signed along the tangent, 3D magnitude) and the pressure coefficient
    ``C_p = (p - p_inf) / (1/2 rho U^2)`` (the wall pressure relative to ``pressure_reference`` [Pa]
    without coefficients) along the surface of ``body`` at the last snapshot, against the angle."""
    last = result.isel(time=-1)
    rows = _body_rows(last, body)
    pos = last["position"].values[rows]
    centre = last["torque_centre"].sel(body=body).values
    coef = json.loads(result.attrs["coefficients"]) if "coefficients" in result.attrs else None
    if coef is None and "case" in result.attrs:
        coef = (json.loads(result.attrs["case"]) or {}).get("coefficients")
    direction = None if coef is None else coef.get("drag_direction")
    angle = surface_angle(pos, centre, direction)
    order = np.argsort(angle)
    tau = last["wall_shear_stress"].values[rows]
    tau = np.linalg.norm(tau, axis=1) if tau.ndim == 2 else tau
    status = last["status"].values[rows]
    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    good = status < FAILED
    ax1.plot(angle[order][good[order]], tau[order][good[order]], ".-", ms=3, lw=0.8, label="trusted")
    soft = good & (status != OK)
    if soft.any():
        ax1.plot(angle[soft], tau[soft], "x", color="tab:orange", ms=4, label="flagged (kept)")
    ax1.set_ylabel("wall shear stress [Pa]" + (" (magnitude)" if pos.shape[1] == 3 else "\nalong t = (n_y, -n_x)"))
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    if "wall_pressure" in last:
        p = last["wall_pressure"].values[rows]
        pgood = last["pressure_status"].values[rows] < FAILED
        p_ref = float(last["pressure_reference"].sel(body=body).values) if "pressure_reference" in last else 0.0
        if coef and coef.get("velocity"):
            from mpsshear.forces.coefficients import pressure_coefficient

            case = json.loads(result.attrs.get("case", "{}")) or {}
            y, label = pressure_coefficient(p, p_ref, coef, case), "C_p = (p - p_inf) / (1/2 rho U^2)"
        else:
            y, label = p - p_ref, f"p - {p_ref:.4g} Pa [Pa]"
        ax2.plot(angle[order][pgood[order]], y[order][pgood[order]], ".-", ms=3, lw=0.8, color="tab:green")
        ax2.set_ylabel(label)
    else:
        ax2.text(0.5, 0.5, "no wall pressure", transform=ax2.transAxes, ha="center")
    ax2.grid(alpha=0.3)
    ax2.set_xlabel("angle about the body centre [deg]" if pos.shape[1] == 2 else
                   "angle from the front (drag direction) [deg]")
    fig.suptitle(f"{body}: along the surface, t = {float(last['time'].values):.4g} s")
    return fig


def force_history_figure(result: xr.Dataset) -> Figure:
    """Per body, the viscous, pressure and total force along the drag direction (the case's
    coefficients, else x) against time; the drag coefficient instead where it is known."""
    bodies = [str(b) for b in result["body"].values]
    fig = Figure(figsize=(7.5, 2.4 + 1.8 * len(bodies)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(bodies), 1, sharex=True, squeeze=False)[:, 0])
    coef = json.loads(result.attrs["case"]).get("coefficients") if "case" in result.attrs else None
    e = np.asarray(coef["drag_direction"], float) if coef else np.eye(result.sizes["axis"])[0]
    t = result["time"].values
    for ax, body in zip(axes, bodies):
        sel = result.sel(body=body)
        for part, style in (("viscous", "--"), ("pressure", ":"), ("total", "-")):
            if "drag_coefficient" in result:
                y = sel["drag_coefficient" + ("" if part == "total" else f"_{part}")].values
            else:
                y = sel[f"{part}_force"].values @ e
            ax.plot(t, y, style, marker="o", ms=3, label=part)
        unit = sel["viscous_force"].attrs.get("units", "")
        ax.set_ylabel("C_D" if "drag_coefficient" in result else f"force along drag dir. [{unit}]")
        ax.set_title(body, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return fig
