"""Matplotlib figures of one analysed snapshot series (off-screen, no pyplot).

Each function takes data-model Datasets (snapshots, wall-shear results) or the summary table and
returns a ``matplotlib.figure.Figure``; :func:`mpsshear.report.atomic.save_figure` writes it.
The analytic curves come from :mod:`mpsshear.analytic` when the case names a reference flow.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from mpsshear.datamodel import FLUID, WALL
from mpsshear.errors import CaseError

#: at most this many particles are scattered per snapshot in a profile plot
MAX_SCATTER = 6000
#: a particle map whose height/width is below this puts its speed colour bar below the axes too
WIDE_ASPECT = 0.25
OK = 0


def time_label(result: xr.Dataset, t: float) -> str:
    """``t = 2 s``, or ``file number 12`` when the result's times are file numbers."""
    from mpsshear.datamodel import times_are_physical

    return f"t = {t:.3g} s" if times_are_physical(result) else f"file number {t:.0f}"


def _reference(case: dict | None) -> dict | None:
    return (case or {}).get("reference") or None


def _cylinder_center(case: dict | None) -> np.ndarray | None:
    """The centre of polar coordinates: the reference Taylor-Couette centre or a declared cylinder's."""
    ref = _reference(case)
    if ref and ref.get("flow") == "taylor_couette":
        return np.asarray(ref.get("center", [0.0, 0.0]), float)[:2]
    for wall in (case or {}).get("walls") or []:
        cyl = ((wall.get("surface") or {}).get("cylinder")) or None
        if cyl:
            return np.asarray(cyl["center"], float)[:2]
    return None


def profile_coordinates(position: np.ndarray, velocity: np.ndarray, case: dict | None):
    """(coordinate [m], speed along the flow [m s-1], labels) for a velocity profile.

    Polar (r, u_theta) about the cylinder centre for Taylor-Couette-like cases, else (y, u_x).
    ``position``/``velocity`` are (N, d).
    """
    center = _cylinder_center(case)
    if center is not None:
        rel = position[:, :2] - center
        r = np.hypot(rel[:, 0], rel[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            u_theta = (rel[:, 0] * velocity[:, 1] - rel[:, 1] * velocity[:, 0]) / r
        return r, u_theta, ("r [m]", "u_theta [m/s]")
    return position[:, 1], velocity[:, 0], ("y [m]", "u_x [m/s]")


def _analytic_profile(case: dict, coordinate: np.ndarray, t: float) -> np.ndarray | None:
    from mpsshear import analytic

    ref = _reference(case)
    if not ref:
        return None
    if ref["flow"] == "taylor_couette":
        center = _cylinder_center(case)
        position = np.column_stack([center[0] + coordinate, np.full_like(coordinate, center[1])])
        return analytic.velocity(case, position, t)[:, 1]
    position = np.column_stack([np.zeros_like(coordinate), coordinate])
    return analytic.velocity(case, position, t)[:, 0]


def _snapshot_arrays(ds: xr.Dataset):
    snap = ds.isel(time=0) if "time" in ds.dims else ds
    kind = snap["kind"].values
    return float(np.atleast_1d(ds["time"].values)[0]), snap["position"].values, snap["velocity"].values, kind


def velocity_profile_figure(snapshots: list[xr.Dataset], case: dict | None, *, steady: bool = False) -> Figure:
    """Fluid velocity against the wall-normal coordinate at each snapshot's time, with the analytic profile.

    ``snapshots``: one-time Datasets of the data model. Dots: particles (a subsample); circles: means in
    bins one spacing wide; lines: the analytic start-up profile at the same time (``steady``: the
    steady profile, for snapshots whose times are file numbers).
    """
    fig = Figure(figsize=(7.5, 4.8))
    ax = fig.add_subplot()
    colours = _colours(len(snapshots))
    labels = ("coordinate", "velocity")
    for ds, colour in zip(snapshots, colours):
        t, pos, vel, kind = _snapshot_arrays(ds)
        fluid = kind == FLUID
        coord, u, labels = profile_coordinates(pos[fluid], vel[fluid], case)
        keep = np.isfinite(coord) & np.isfinite(u)
        coord, u = coord[keep], u[keep]
        if not len(coord):
            continue
        step = max(1, len(coord) // MAX_SCATTER)
        ax.plot(coord[::step], u[::step], ".", ms=1.5, color=colour, alpha=0.35)
        centres, means = _binned(coord, u, case)
        ax.plot(centres, means, "o", ms=3.5, mfc="none", color=colour,
                label=f"particles, file {t:.0f}" if steady else f"particles, t = {t:.3g} s")
        if _reference(case):
            grid = np.linspace(coord.min(), coord.max(), 200)
            exact = _analytic_profile(case, grid, np.inf if steady else t)
            if exact is not None:
                ax.plot(grid, exact, "-", lw=1.2, color=colour,
                        label="analytic, steady" if steady else f"analytic, t = {t:.3g} s")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title("Velocity profile" + (f" ({_reference(case)['flow']})" if _reference(case) else ""))
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)
    return fig


def _binned(coord: np.ndarray, u: np.ndarray, case: dict | None) -> tuple[np.ndarray, np.ndarray]:
    spacing = (case or {}).get("spacing")
    span = float(coord.max() - coord.min())
    width = float(spacing) if spacing else span / 30 if span > 0 else 1.0
    bins = max(1, min(200, int(math.ceil(span / width)) + 1))
    idx = np.clip(((coord - coord.min()) / max(width, 1e-300)).astype(int), 0, bins - 1)
    count = np.bincount(idx, minlength=bins)
    total = np.bincount(idx, weights=u, minlength=bins)
    ctotal = np.bincount(idx, weights=coord, minlength=bins)
    has = count > 0
    return ctotal[has] / count[has], total[has] / count[has]


def _colours(n: int):
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.85, max(n, 1))]


def analytic_stress_curve(case: dict, body: str, times: np.ndarray, *, near=None) -> np.ndarray:
    """The analytic wall shear stress [Pa] of ``body`` at ``times`` [s] (NaN where it is undefined,
    or where ``body`` cannot be matched to a wall of the reference flow). ``near``: a point (dim,)
    [m] by the wall, for bodies the case does not declare (see :func:`mpsshear.analytic.reference_wall`)."""
    from mpsshear import analytic

    out = np.full(len(times), np.nan)
    for i, t in enumerate(times):  # a handful of times, not particles
        try:
            out[i] = analytic.wall_shear_stress(case, body, float(t), near=near)
        except CaseError:
            break
        except (ValueError, ZeroDivisionError, FloatingPointError):
            pass
    return out


def shear_history_figure(summary, case: dict | None, *, steady: bool = False, near: dict | None = None) -> Figure:
    """Mean wall shear stress of each body against time (band: min to max over ok particles), with the
    analytic start-up curve (``steady``: the steady value, for times that are file numbers).
    ``summary``: the summary table (pandas, columns ``time``, ``body``,
    ``wall_shear_stress_mean``/``_min``/``_max``); ``near``: ``{body: point (dim,) [m]}`` for bodies
    the case does not declare."""
    fig = Figure(figsize=(7.5, 4.5))
    ax = fig.add_subplot()
    bodies = list(dict.fromkeys(summary["body"]))
    colours = _colours(len(bodies))
    has_ref = bool(_reference(case))
    t_max = float(summary["time"].max()) if len(summary) else 1.0
    for body, colour in zip(bodies, colours):
        rows = summary[summary["body"] == body].sort_values("time")
        t = rows["time"].to_numpy()
        ax.fill_between(t, rows["wall_shear_stress_min"], rows["wall_shear_stress_max"], color=colour, alpha=0.15, lw=0)
        ax.plot(t, rows["wall_shear_stress_mean"], "o", ms=3.5, color=colour, label=f"{body}: estimate (mean, min-max)")
        if has_ref:
            point = (near or {}).get(body)
            if steady:
                grid = np.array([t.min(), t.max()]) if len(t) else np.zeros(2)
                curve = np.repeat(analytic_stress_curve(case, body, np.array([np.inf]), near=point), 2)
            else:
                grid = np.linspace(0.0, max(t_max, 1e-9), 300)[1:]
                curve = analytic_stress_curve(case, body, grid, near=point)
            if np.isfinite(curve).any():
                ax.plot(grid, curve, "-", lw=1.2, color=colour,
                        label=f"{body}: analytic {'steady' if steady else 'start-up'}")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("file number (the files give no times)" if steady else "t [s]")
    ax.set_ylabel("wall shear stress [Pa]")
    ax.set_title("Wall shear stress against time")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    return fig


def wall_coordinate(position: np.ndarray, case: dict | None, body: str) -> tuple[np.ndarray, str]:
    """A coordinate along the wall for the particles of ``body``: the angle [deg] about a declared
    cylinder's centre, or the distance [m] along the wall's main direction. ``position`` (M, d)."""
    wall = next((w for w in (case or {}).get("walls") or [] if w.get("name") == body), None)
    cyl = ((wall or {}).get("surface") or {}).get("cylinder")
    if cyl:
        rel = position[:, :2] - np.asarray(cyl["center"], float)[:2]
        return np.degrees(np.arctan2(rel[:, 1], rel[:, 0])), "angle about the cylinder centre [deg]"
    if len(position) < 2:
        return np.zeros(len(position)), "position along the wall [m]"
    centred = position - position.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    direction = vt[0] * (1.0 if vt[0][np.argmax(np.abs(vt[0]))] > 0 else -1.0)
    return position @ direction, "position along the wall [m]"


def shear_along_wall_figure(result: xr.Dataset, case: dict | None, status_meanings: dict[int, str] | None = None) -> Figure:
    """Wall shear stress of every wall particle along its wall at one time (one panel per body);
    flagged particles (status not ok) are marked with their flag (those without a value at the ok
    estimates' mean, or 0, as their legend entry says), the analytic value is a line. A panel without
    an ok estimate says so in its legend's title. The stress axis spans the robust range of the
    panel's values (:func:`mpsshear.report.colour_range.stress_range`) where a few outliers lie far
    beyond it (SPlisHSPlasH's slab ends: about 7e4 Pa against 4905 Pa); the title says how many are
    off the axis.

    ``result``: the wall-shear result at one time (dims ``wall``, ``axis``), 2D stresses.
    """
    from mpsshear.report.colour_range import stress_range

    result = result.isel(time=0) if "time" in result.dims else result
    t = float(result["time"].values) if "time" in result.coords else float("nan")
    body = _wall_body(result).values.astype(str)
    status = result["status"].values
    real = (body != "") & (body != "nan")
    bodies = list(dict.fromkeys(body[real]))
    meanings = status_meanings or _flag_meanings(result["status"])
    fig = Figure(figsize=(7.5, 2.6 * max(1, len(bodies)) + 0.6))
    axes = fig.subplots(max(1, len(bodies)), 1, squeeze=False)[:, 0]
    stress = _scalar_stress(result)
    markers = ["x", "^", "s", "v", "D", "*"]
    for ax, name in zip(axes, bodies):
        sel = body == name
        coord, label = wall_coordinate(result["position"].values[sel], case, name)
        tau = stress[sel]
        st = status[sel]
        ok = st == OK
        if ok.any():
            ax.plot(coord[ok], tau[ok], ".", ms=4, color="tab:blue", label=f"estimate (ok: {int(ok.sum())})")
        for j, code in enumerate(sorted(set(st[~ok].tolist()))):
            these = st == code
            placeholder = float(np.nanmean(tau[ok])) if ok.any() else 0.0
            finite = np.isfinite(tau[these])
            shown = np.where(finite, tau[these], placeholder)
            note = "" if finite.all() else f"; no value, drawn at {placeholder:.3g} Pa"
            ax.plot(coord[these], shown, markers[j % len(markers)], ms=6, color="tab:red", mfc="none",
                    label=f"flagged: {meanings.get(int(code), code)} ({int(these.sum())}{note})")
        if _reference(case) and math.isfinite(t):
            value = analytic_stress_curve(case, name, np.array([t]))[0]
            if math.isfinite(value):
                ax.axhline(value, color="k", lw=1.0, label=f"analytic {value:.4g} Pa")
        ax.set_xlabel(label)
        ax.set_ylabel("stress [Pa]")
        title = f"{name}, {time_label(result, t)}"
        robust = stress_range(tau, st)
        if robust.clipped:
            inside = tau[np.isfinite(tau) & (np.abs(tau) <= robust.limit)]
            lo, hi = float(inside.min(initial=-robust.limit)), float(inside.max(initial=robust.limit))
            pad = 0.05 * max(hi - lo, robust.limit)
            ax.set_ylim(lo - pad, hi + pad)
            title += f" ({robust.clipped} outlier(s) up to {robust.largest:.3g} Pa off the axis)"
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, title=None if ok.any() else f"no estimate ok: all {int(sel.sum())} flagged",
                  title_fontsize=7)
    fig.tight_layout()
    return fig


def _wall_body(result: xr.Dataset) -> xr.DataArray:
    """The body name of each wall particle (``wall_body`` in analyze's merged results, else ``body``)."""
    return result["wall_body"] if "wall_body" in result else result["body"]


def _flag_meanings(status: xr.DataArray) -> dict[int, str]:
    values = np.atleast_1d(status.attrs.get("flag_values", []))
    meanings = str(status.attrs.get("flag_meanings", "")).split()
    return {int(v): m for v, m in zip(values, meanings)}


def _scalar_stress(result: xr.Dataset) -> np.ndarray:
    """The signed stress (2D) or the stress magnitude (3D vector) of each wall particle [Pa]."""
    tau = result["wall_shear_stress"].values
    if tau.ndim == _wall_body(result).ndim + 1:
        return np.linalg.norm(tau, axis=-1)
    return tau


def particle_map_figure(snapshot: xr.Dataset, result: xr.Dataset | None) -> Figure:
    """Particles at one time: fluid coloured by speed [m/s], wall particles by wall shear stress [Pa]
    (when ``result``, the wall-shear result at the same time, is given), others grey. 2D (x, y).

    The stress colour range is robust (:func:`mpsshear.report.colour_range.stress_range`): outliers
    beyond it are drawn at the bar's ends (arrows) and counted in the bar's label. Constrained layout
    keeps both colour bars clear of the axis labels.
    """
    from mpsshear.report.colour_range import stress_range

    t, pos, vel, kind = _snapshot_arrays(snapshot)
    span = np.ptp(pos[:, :2], axis=0) if len(pos) else np.ones(2)
    aspect = float(span[1] / span[0]) if span[0] > 0 else 1.0
    wide = aspect < WIDE_ASPECT  # a long channel: its axes are too low for an upright speed bar
    bars_below = int(wide) + int(result is not None)
    # the axes box [in]: 7.2 wide, or 7.5 high for a tall domain (the figure then narrower)
    box_h = float(np.clip(7.2 * aspect, 0.5, 7.5))
    box_w = min(7.2, box_h / aspect) if aspect > 0 else 7.2
    fig = Figure(figsize=(float(np.clip(box_w + 2.5, 5.0, 9.0)), box_h + 1.0 + 0.9 * bars_below), layout="constrained")
    ax = fig.add_subplot()
    size = _marker_size(pos, max(box_w, box_h), span)
    fluid = kind == FLUID
    speed = np.linalg.norm(vel[fluid], axis=1)
    rest = ~fluid
    if result is not None:
        res = result.isel(time=0) if "time" in result.dims else result
        wall_idx = res["particle"].values
        valid = wall_idx >= 0
        rest[wall_idx[valid].astype(int)] = False
    ax.scatter(pos[rest, 0], pos[rest, 1], s=size, c="0.75", lw=0)
    sc = ax.scatter(pos[fluid, 0], pos[fluid, 1], s=size, c=speed, cmap="viridis", lw=0)
    if wide:
        fig.colorbar(sc, ax=ax, label="speed [m/s]", location="bottom", fraction=0.05, pad=0.02, shrink=0.6, aspect=40)
    else:
        fig.colorbar(sc, ax=ax, label="speed [m/s]", location="right", fraction=0.04, pad=0.01)
    if result is not None:
        shown = np.isfinite(res["position"].values).all(axis=1)  # wall particles and surface sample points
        tau = _scalar_stress(res)[shown]
        wpos = res["position"].values[shown]
        bounds = stress_range(tau, res["status"].values[shown])
        sw = ax.scatter(wpos[:, 0], wpos[:, 1], s=size * 1.6, c=tau, cmap="coolwarm", vmin=-bounds.limit,
                        vmax=bounds.limit, lw=0.2, edgecolors="k", plotnonfinite=True)
        fig.colorbar(sw, ax=ax, label=bounds.label(), location="bottom", fraction=0.05, pad=0.02,
                     shrink=0.6 if wide else 0.8, aspect=40 if wide else 20,
                     extend="both" if bounds.clipped else "neither")
    else:
        ax.scatter(pos[kind == WALL, 0], pos[kind == WALL, 1], s=size, c="k", lw=0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Particles at {time_label(snapshot, t)}: fluid by speed, wall by shear stress", fontsize=10)
    return fig


def _marker_size(pos: np.ndarray, long_side: float, span: np.ndarray) -> float:
    """A marker area [pt^2] that makes neighbouring particles about touch, on axes whose longer
    side, ``long_side`` [in], shows the larger extent ``span.max()`` [m] of ``pos`` (N, d) [m]."""
    if len(pos) < 2:
        return 10.0
    from scipy.spatial import cKDTree

    sample = pos[:: max(1, len(pos) // 2000), :2]
    distance, _ = cKDTree(pos[:, :2]).query(sample, k=2)
    spacing = float(np.median(distance[:, 1]))
    diameter = spacing / max(float(span.max()), 1e-300) * long_side * 72
    return float(np.clip(diameter**2, 0.5, 60.0))
