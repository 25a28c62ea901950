"""The PNG figures of an analysis (matplotlib, through :mod:`mpsshear.report.figures`) and the pyvista render."""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr

from mpsshear.analysis.tables import summary_table, wall_centres
from mpsshear.datamodel import times_are_physical
from mpsshear.errors import MpsshearError

#: how many snapshots the velocity-profile figure shows
PROFILE_TIMES = 4


def _times_for_profiles(times: np.ndarray, count: int = PROFILE_TIMES, chosen=None) -> list[int]:
    """Indices of the snapshots nearest the ``chosen`` times [s], else of up to ``count`` snapshots
    spread over the run, always including the last."""
    n = len(times)
    if chosen:
        return sorted({int(np.argmin(np.abs(times - float(t)))) for t in chosen})
    if n <= count:
        return list(range(n))
    picks = np.unique(np.round(np.linspace(0, n - 1, count + 1)[1:]).astype(int))
    return picks.tolist()


def _body_figures(run, result: xr.Dataset) -> list:
    """Per closed body, tau_w and C_p along its surface; every body's force history (with totals)."""
    from mpsshear.report import atomic, body_figures

    if "viscous_force" not in result:
        return []
    made = []
    for body in body_figures.closed_bodies(result):
        name = "surface_" + "".join(c if c.isalnum() or c in "-_" else "_" for c in body) + ".png"
        atomic.save_figure(run.path(name), body_figures.surface_figure(result, body))
        made.append((name, f"{body}: wall shear stress and pressure coefficient along the surface (last snapshot)"))
    atomic.save_figure(run.path("force_vs_time.png"), body_figures.force_history_figure(result))
    made.append(("force_vs_time.png", "Viscous, pressure and total force (or drag coefficient) of each body against time"))
    return made


def make_figures(run, result: xr.Dataset, refs: list, case: dict | None, times=None, summary=None) -> dict:
    """Write the PNG figures into the run folder (``refs``: the ``SnapshotRef`` of each of the result's
    times, re-read for the profiles; ``summary``: its :func:`summary_table` when already made);
    ``{"figures": [(file, caption)], "notes": [...]}``."""
    from mpsshear import io
    from mpsshear.report import atomic, figures, render
    from mpsshear.report.colour_range import stress_range

    made, notes = [], []
    if summary is None:
        summary = summary_table(result)
    steady = not times_are_physical(result)
    declared = {w.get("name") for w in (case or {}).get("walls") or []}
    last_t = float(result["time"].values[-1])
    near = {b: p for (t, b), p in wall_centres(result).items() if t == last_t and b not in declared}
    atomic.save_figure(run.path("shear_vs_time.png"), figures.shear_history_figure(summary, case, steady=steady, near=near))
    has_ref = bool(figures._reference(case))  # no analytic flow (a cylinder array, real data): none drawn, none said
    made.append(("shear_vs_time.png", "Wall shear stress against time"
                 + ((", with the analytic " + ("steady value (times are file numbers)" if steady else "start-up curve"))
                    if has_ref else "")))

    picks = _times_for_profiles(result["time"].values, chosen=times)
    snapshots = {}
    for i in picks:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                snapshots[i] = io.read_snapshot(refs[i])
            except MpsshearError as error:  # pragma: no cover - it was read once already
                notes.append(f"profile snapshot {i} could not be re-read: {error}")
    if snapshots:
        atomic.save_figure(run.path("velocity_profile.png"),
                           figures.velocity_profile_figure(list(snapshots.values()), case, steady=steady))
        made.append(("velocity_profile.png", "Velocity profile " + ("against the analytic one " if has_ref else "")
                     + "at chosen times"))
    last = picks[-1]
    last_result = result.isel(time=[last])
    dim = int(result.attrs.get("dimension", 2))
    if dim == 2:
        atomic.save_figure(run.path("shear_along_wall.png"), figures.shear_along_wall_figure(last_result, case))
        made.append(("shear_along_wall.png", "Wall shear stress along each wall, per particle, flagged particles marked"))
    made += _body_figures(run, result)
    if last in snapshots:
        snap = snapshots[last]
        if dim == 2:
            atomic.save_figure(run.path("particle_map.png"), figures.particle_map_figure(snap, last_result))
            made.append(("particle_map.png", "Particles coloured by speed, wall particles by wall shear stress"))
        ok, reason = render.probe()
        if ok:
            res = last_result.isel(time=0)
            valid = np.isfinite(res["position"].values).all(axis=1)  # wall particles and surface sample points
            kind = snap["kind"].values[0]
            pos = snap["position"].values[0]
            speed = np.linalg.norm(snap["velocity"].values[0], axis=1)
            tau = figures._scalar_stress(res)[valid]
            bounds = stress_range(tau, res["status"].values[valid])
            title = figures.time_label(res, float(res["time"].values))
            if bounds.clipped:
                title += (f" (wall stress colours clipped to ±{bounds.limit:.3g} Pa: "
                          f"{bounds.clipped} outlier(s) up to {bounds.largest:.3g})")
            path, reason = render.render_particles_safe(
                run.path("render.png"), pos[kind == 0], speed[kind == 0], res["position"].values[valid], tau,
                title=title, stress_limit=bounds.limit if bounds.clipped else None)
            if path is not None:
                made.append(("render.png", "pyvista render: fluid by speed, wall by shear stress"))
        if not ok or reason != "ok":
            notes.append(f"pyvista render skipped: {reason}")
    return {"figures": made, "notes": notes}
