"""``report.md`` of an analysis: the facts, the key numbers, links to the figures.

Plain functions of the tables ``analyze`` makes; they return Markdown text (the caller writes it
atomically).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd


def _fmt(value, digits: int = 4) -> str:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return str(value)
    if not math.isfinite(value):
        return "n/a"
    return f"{value:.{digits}g}"


def _pct(value) -> str:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return "n/a"
    return "n/a" if not math.isfinite(value) else f"{100 * value:.2f} %"


def markdown_table(frame: pd.DataFrame, formats: dict | None = None) -> str:
    """A GitHub Markdown table of ``frame``; ``formats`` maps a column to a function value -> str."""
    formats = formats or {}
    head = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    lines = [head, rule]
    for row in frame.itertuples(index=False):
        cells = [formats.get(c, _fmt)(v) if not isinstance(v, str) else v for c, v in zip(frame.columns, row)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def key_errors(errors: pd.DataFrame, quantity: str = "wall_shear_stress") -> pd.DataFrame:
    """Per body: the relative error of ``quantity`` at the last time, and the median and max over times
    where the analytic value is at least 10 % of its largest magnitude (early start-up excluded); the
    analytic and estimated values at the last time, headed with their units (the ``units`` column)."""
    rows = []
    sub = errors[errors["quantity"] == quantity]
    units = sub["units"].dropna().unique() if "units" in sub else []
    unit = f" [{units[0]}]" if len(units) == 1 else ""
    for body, group in sub.groupby("body", sort=False):
        group = group.sort_values("time")
        scale = group["analytic"].abs()
        settled = group[scale >= 0.1 * scale.max()] if scale.max() > 0 else group.iloc[0:0]
        last = group.iloc[-1]
        rows.append({
            "body": body, "time [s]": last["time"], f"analytic{unit}": last["analytic"], f"estimate{unit}": last["estimate"],
            "relative error (last)": last["relative_error"],
            "median rel. error": settled["relative_error"].median() if len(settled) else np.nan,
            "max rel. error": settled["relative_error"].max() if len(settled) else np.nan,
        })
    return pd.DataFrame(rows)


def _torque_centres(result, cols) -> str:
    """The sentence saying which point each body's torque is taken about ('' without torques)."""
    if "torque" not in cols or "torque_centre" not in result:
        return ""
    centre = result["torque_centre"]
    about = [f"{b} about ({', '.join(f'{v:.4g}' for v in centre.sel(body=b).values)}) m"
             for b in centre["body"].values.astype(str)]
    return (" Torque [N in 2D (N m per m of depth), N m in 3D] about each body's own reference point (rotation "
            "centre, cylinder or sphere centre, plane point, else the centroid of its wall points): "
            + "; ".join(about) + ".")


def _forces_section(result, last: pd.DataFrame, dim: int) -> list[str]:
    """'Forces per body' at the last snapshot: viscous, pressure and total force, coverage, coefficients."""
    if "total_force_x" not in last:
        return []
    axes = "xyz"[:dim]
    cols = ["body"] + [f"{part}_force_{a}" for part in ("viscous", "pressure", "total") for a in axes]
    cols += [c for c in ("coverage", "pressure_coverage", "drag_coefficient", "drag_coefficient_viscous",
                         "drag_coefficient_pressure", "lift_coefficient", "moment_coefficient") if c in last]
    missing = sorted({str(m) for m in np.atleast_1d(result["pressure_missing"].values) if str(m)}) \
        if "pressure_missing" in result else []
    unit = "N m-1 (per unit depth)" if dim == 2 else "N"
    text = ["## Forces per body (last snapshot)", "", markdown_table(last[[c for c in cols if c in last]]), "",
            f"Forces of the fluid on each body [{unit}]: viscous = sum of tau_w dS, pressure = -sum (p - p_ref) n dS "
            "with the fitted wall pressure (p_ref the area mean on a closed body, so a background pressure adds "
            "nothing; 0 on open walls), total = viscous + pressure. coverage / pressure_coverage: the fraction of "
            "the surface with a trusted shear / pressure estimate."]
    if "drag_coefficient" in last:
        text[-1] += (" Coefficients (OpenFOAM forceCoeffs convention): C = F / (1/2 rho U^2 A_ref), "
                     "C_m = M / (1/2 rho U^2 A_ref L_ref), reference values from the case's `coefficients`.")
    if missing:
        text[-1] += " The pressure force is unknown (n/a): " + "; ".join(missing) + "."
    return text + [""]


def _label_times(table: pd.DataFrame, physical: bool) -> pd.DataFrame:
    return table if physical else table.rename(columns={"time [s]": "file number"})


def analysis_report(*, facts: dict, result, summary: pd.DataFrame, errors: pd.DataFrame | None,
                    figures: list[tuple[str, str]], notes: list[str], case: dict | None) -> str:
    """The Markdown of ``report.md`` for one ``analyze`` run."""
    ref = (case or {}).get("reference")
    error_notes = list(errors.attrs.get("notes", [])) if errors is not None else []
    steady = errors is not None and "analytic_time" in errors and bool(np.isinf(errors["analytic_time"]).any())
    from mpsshear.datamodel import times_are_physical
    from mpsshear.region import describe, region_of

    fluid = (case or {}).get("fluid") or {}
    physical = times_are_physical(result)
    when = (lambda t: f"t = {_fmt(t)} s") if physical else (lambda t: f"file number {_fmt(t)}")
    span = (f"times {_fmt(result['time'].values.min())} s to {_fmt(result['time'].values.max())} s" if physical else
            f"file numbers {_fmt(result['time'].values.min())} to {_fmt(result['time'].values.max())} "
            "(the files give no times)")
    region = region_of(result.attrs)
    dim = int(result.attrs.get("dimension", 2))
    lines = [
        "# mpsshear analysis report",
        "",
        f"- input: `{facts.get('path')}`",
        f"- snapshots analysed: {facts.get('snapshots')}, {span}",
        f"- method: `{facts.get('method')}`, search radius {_fmt(facts.get('radius'))} m",
        f"- fluid: viscosity {_fmt(fluid.get('viscosity'))} Pa s, density {_fmt(fluid.get('density'))} kg m-3",
        f"- reference flow: {json.dumps(ref) if ref else 'none (no error table)'}",
        f"- region: {describe(region) + ' (summaries, errors and drag over the wall points inside it)' if region else 'every wall point'}",
        f"- wall-clock: {_fmt(facts.get('seconds'), 3)} s, finished {facts.get('finished')}",
        "",
        "Files: `shear.nc` (all results, NetCDF), `shear.pvd` (the wall points for ParaView, one `.vtp` per "
        "snapshot), `summary.csv` (per time and body)"
        + ((", `errors.csv` (estimate against the analytic "
            + ("steady-state" if steady else "start-up") + " solution).") if errors is not None else "."),
        "",
    ]
    skipped = facts.get("skipped") or []
    if skipped:
        lines += ["## Skipped snapshots", ""] + [f"- {s}" for s in skipped] + [""]
    last_t = summary["time"].max()
    last = summary[summary["time"] == last_t]
    cols = [c for c in ("body", "n_wall", "n_flagged", "n_failed", "wall_shear_stress_mean", "wall_shear_stress_min",
                        "wall_shear_stress_max", "drag_force_x", "drag_force_y", "drag_force_z", "torque") if c in last]
    lines += [f"## Last snapshot ({when(last_t)})", "", markdown_table(last[cols]), "",
              "Stress columns: the mean, min and max over the trusted estimates, in Pa; "
              + ("signed along the wall tangent t = (n_y, -n_x)." if dim == 2 else
                 "in 3D the magnitude of the stress vector, negative where it points against the in-plane "
                 "tangent (n_y, -n_x, 0) (the 2D convention, for flows in the x-y plane), positive otherwise.")
              + " drag_force [N m-1 in 2D, N in 3D] is the VISCOUS force (the sum of the trusted shear "
                "estimates times their surface elements; n/a where none is trusted); torque the viscous torque."
              + _torque_centres(result, cols), ""]
    lines += _forces_section(result, last, dim)
    if errors is not None and error_notes:
        lines += ["## Comparison with the reference flow", ""] + [f"- {n}" for n in error_notes] + [""]
    if errors is not None and len(errors):
        lines += ["## Error against the analytic solution", "",
                  "Relative error of the mean wall shear stress over the trusted estimates (status ok or a "
                  "fallback used); median and max over the "
                  "snapshots where the analytic stress is at least 10 % of its largest value.", "",
                  markdown_table(_label_times(key_errors(errors), physical), {c: _pct for c in
                                                      ("relative error (last)", "median rel. error", "max rel. error")}),
                  ""]
        for quantity in ("torque", "drag_force_x"):
            if (errors["quantity"] == quantity).any():
                lines += [f"{quantity}:", "", markdown_table(_label_times(key_errors(errors, quantity), physical), {c: _pct for c in (
                    "relative error (last)", "median rel. error", "max rel. error")}), ""]
    flagged, failed = int(summary["n_flagged"].sum()), int(summary["n_failed"].sum())
    if flagged:
        lines += [f"Flagged wall particles over all snapshots: {flagged}, of which {failed} without a trusted "
                  "estimate (see `status` in shear.nc and its flag_meanings).", ""]
    if figures:
        lines += ["## Figures", ""]
        for name, caption in figures:
            lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    from mpsshear.estimators.balance import describe_sources

    walls = describe_sources(result.attrs.get("balance_sources"))
    if walls:  # which fit the default used per wall, said once (not as a flag on every point)
        lines += ["## Wall momentum balance", ""] + [f"- {w}" for w in walls] + [""]
    said = json.loads(result.attrs.get("warnings", "[]"))
    if said:
        lines += ["## Warnings of the snapshots", ""] + [f"- {n}" for n in said] + [""]
    if notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    return "\n".join(lines)
