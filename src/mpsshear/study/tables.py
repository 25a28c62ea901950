"""The study's tables from its records: the error table (:func:`study_table`, one row per case
and wall), the observed convergence orders, the reproduction of the paper's numbers, and the
checks over it (the finest resolution's 1 % rule, the per-particle ``ok`` check)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from mpsshear.study.cases import (DT_OUT, FIG6_T_END, LATE_FRACTION, PAPER_OMEGAS, T_END, StudyCase, default_method,
                                  paper_reported_error)


def _late_mean(entry: dict, key: str, t_end: float) -> float:
    """Mean of the series ``entry[key]`` over the snapshots at t >= LATE_FRACTION t_end (NaN if none)."""
    times = np.asarray(entry.get("error_time", []), float)
    values = np.asarray(entry.get(key, []), float)
    late = values[(times >= LATE_FRACTION * t_end - 1e-9) & np.isfinite(values)] if len(values) == len(times) else []
    return float(np.mean(late)) if len(late) else float("nan")


def _last(entry: dict, key: str) -> float:
    values = entry.get(key) or []
    return np.nan if not values or values[-1] is None else float(values[-1])


def _series_at(entry: dict, key: str, t: float) -> float:
    """The record series ``entry[key]`` (on ``entry["error_time"]``) at time ``t`` [s] (NaN if absent)."""
    return _velocity_error_at({"time": entry.get("error_time", []), "error": entry.get(key, [])}, t)


def _velocity_error_at(velocity: dict, t: float, key: str = "error") -> float:
    """The series ``velocity[key]`` (on ``velocity["time"]``) at time ``t`` [s] (NaN if absent)."""
    for time, value in zip(velocity.get("time", []), velocity.get(key, [])):
        if np.isfinite(t) and abs(float(time) - t) < 1e-9:
            return np.nan if value is None else float(value)
    return np.nan


def study_table(records: list[dict], methods) -> pd.DataFrame:
    """The error table: one row per case (flow, resolution, parameter, solver ``scheme``,
    ``t_end``) and wall. Per method: the estimate [Pa] at the last snapshot (the mean of the
    trusted estimates; where a method trusts none, the mean of the numbers it gives anyway), its
    relative error against the analytic wall shear stress (``_error``; ``_error_late``: the mean
    over the snapshots at t >= LATE_FRACTION t_end) and against the lab-frame slope du/dn
    (``_error_dudr``, ``_error_dudr_late``; equal to the former on plane walls, see
    :func:`mpsshear.study.record.lab_frame_slope`), ``_failed`` (the fraction of wall particles without a trusted
    estimate), ``_ok_max_error`` / ``_trusted_max_error`` (the largest per-particle error of an
    ``ok`` / trusted estimate over every snapshot) and ``_ok_over_half`` (how many ``ok`` estimates
    are more than 50 % off); the paper's reported error; solver and estimator wall-clock [s].

    Estimator and solver apart (records with the exact-field analyses, :func:`mpsshear.study.runs.exact_field_analyses`):
    ``_error_exact_field`` (``_late``) is the method's error on the exact field at the solver's
    particles (the estimator's own), ``_solver_share`` (``_late``) ``|estimate - estimate on the exact
    field| / |analytic|`` (the solver's; for the linear fits the signed shares add up to the signed
    total), ``_exact_field_ok_max_error`` / ``_exact_field_ok_over_half`` the per-particle check on the
    exact field, ``_over_half_exact_field_max`` the largest exact-field error at the particles whose
    solver-field ``ok`` estimate is more than 50 % off (``_flagged``: how many of them the method flags
    on the exact field; ``_ok_max``: the largest error among those it does not), ``_ok_max_velocity_error`` the solver's
    near-wall velocity error at the snapshot of the worst ``ok`` estimate (``_ok_max_analytic_Pa``: the
    analytic stress then; ``_ok_max_exact_velocity_rms`` / ``_ok_max_velocity_error_rms``: the exact
    near-wall velocity's rms and the solver's error's rms then [m/s]; ``_ok_max_net_velocity_error``:
    the solver's net fluid velocity error then [m/s]; ``_ok_count``: how many ``ok`` estimates were
    checked); per row
    ``solver_velocity_error`` (``_late``: the mean over the late snapshots) the solver's
    near-wall velocity error (:func:`mpsshear.study.exact.near_wall_velocity_error`, within
    ``velocity_layer_spacings`` of the wall) at the last snapshot. NaN where a record has none."""
    rows = []
    for rec in records:
        case = StudyCase(**rec["case"])
        bound, text = paper_reported_error(case)
        bodies = list(dict.fromkeys(b for m in rec["methods"].values() for b in m.get("bodies", {})))
        for body in bodies:
            velocity = (rec.get("near_wall_velocity_error") or {}).get(body, {})
            drift = (rec.get("near_wall_velocity_error") or {}).get("net_velocity_error", {})
            row = {"case": case.flow, "resolution": case.resolution, "parameter": f"{case.param}={case.value:g}",
                   "param_value": case.value, "scheme": case.scheme, "t_end": case.t_end, "wall": body,
                   "time": np.nan, "analytic_Pa": np.nan, "analytic_dudr_Pa": np.nan}
            for method in methods:
                entry = rec["methods"].get(method, {}).get("bodies", {}).get(body, {})
                def num(key, source=entry):  # a record read back from JSON has null for NaN
                    value = source.get(key)
                    return np.nan if value is None else float(value)

                if "analytic" in entry:
                    row["time"], row["analytic_Pa"], row["analytic_dudr_Pa"] = num("time_last"), num("analytic"), num("analytic_dudr")
                row[f"{method}_Pa"] = num("estimate")
                row[f"{method}_error"] = num("relative_error")
                row[f"{method}_error_late"] = _late_mean(entry, "relative_error_series", case.t_end)
                row[f"{method}_error_dudr"] = num("relative_error_dudr")
                row[f"{method}_error_dudr_late"] = _late_mean(entry, "relative_error_dudr_series", case.t_end)
                row[f"{method}_failed"] = entry.get("n_failed_last", 0) / max(1, entry.get("n_wall_last", 1))
                row[f"{method}_ok_max_error"] = num("ok_max_error")
                row[f"{method}_ok_max_time"] = num("ok_max_time")
                row[f"{method}_ok_max_error_late"] = num("ok_max_error_late")
                row[f"{method}_trusted_max_error"] = num("trusted_max_error")
                row[f"{method}_ok_over_half"] = int(entry.get("ok_over_half", 0))
                row[f"{method}_s_per_snapshot"] = num("seconds_per_snapshot", rec["methods"].get(method, {}))
                row[f"{method}_error_exact_field"] = _last(entry, "exact_field_relative_error_series")
                row[f"{method}_error_exact_field_late"] = _late_mean(entry, "exact_field_relative_error_series", case.t_end)
                row[f"{method}_solver_share"] = _last(entry, "solver_share_series")
                row[f"{method}_solver_share_late"] = _late_mean(entry, "solver_share_series", case.t_end)
                row[f"{method}_exact_field_ok_max_error"] = num("exact_field_ok_max_error")
                row[f"{method}_exact_field_ok_over_half"] = (int(entry["exact_field_ok_over_half"])
                                                             if "exact_field_ok_over_half" in entry else np.nan)
                row[f"{method}_over_half_exact_field_max"] = num("over_half_exact_field_max")
                row[f"{method}_over_half_exact_field_ok_max"] = num("over_half_exact_field_ok_max")
                row[f"{method}_over_half_exact_field_flagged"] = (int(entry["over_half_exact_field_flagged"])
                                                                  if "over_half_exact_field_flagged" in entry else np.nan)
                row[f"{method}_ok_max_velocity_error"] = _velocity_error_at(velocity, num("ok_max_time"))
                row[f"{method}_ok_max_exact_velocity_rms"] = _velocity_error_at(velocity, num("ok_max_time"), "exact_rms")
                row[f"{method}_ok_max_velocity_error_rms"] = _velocity_error_at(velocity, num("ok_max_time"), "error_rms")
                row[f"{method}_ok_max_net_velocity_error"] = _velocity_error_at(drift, num("ok_max_time"))
                row[f"{method}_ok_max_analytic_Pa"] = _series_at(entry, "analytic_series", num("ok_max_time"))
                row[f"{method}_ok_count"] = int(entry.get("ok_count", 0))
            v_times = np.asarray(velocity.get("time", []), float)
            v_errors = np.array([np.nan if v is None else v for v in velocity.get("error", [])], float)
            row["solver_velocity_error"] = float(v_errors[-1]) if len(v_errors) else np.nan
            row["solver_velocity_error_late"] = _late_mean({"error_time": v_times, "e": v_errors}, "e", case.t_end)
            row["velocity_layer_spacings"] = float(velocity.get("layer_spacings", np.nan) or np.nan)
            row["paper_reported_error"] = text
            row["paper_error_bound"] = bound if bound is not None else np.nan
            row["solver_s"] = rec["solver_seconds"]
            row["solver_note"] = rec.get("solver_error") or ""
            rows.append(row)
    return pd.DataFrame(rows)


def main_matrix(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of the paper's matrix as the study runs it by default: the default solver scheme
    and each flow's default simulated time (not the Fig. 6 runs, not ``scheme=paper``)."""
    if not len(table):
        return table
    default_t = table["case"].map(T_END)
    return table[(table["scheme"] == "default") & np.isclose(table["t_end"], default_t)]


def observed_orders(table: pd.DataFrame, methods) -> pd.DataFrame:
    """Observed order p of each (flow, parameter, wall, method): the least-squares slope of
    log(error) against log(resolution), error ~ resolution^-p (needs two resolutions or more)."""
    rows = []
    keys = ["case", "scheme", "t_end", "parameter", "wall"]
    for (flow, scheme, t_end, param, wall), group in table.groupby(keys, sort=False):
        for method in methods:
            col = f"{method}_error"
            if col not in group:
                continue
            g = group[np.isfinite(group[col]) & (group[col] > 0)].sort_values("resolution")
            if g["resolution"].nunique() < 2:
                order = np.nan
            else:
                order = -float(np.polyfit(np.log(g["resolution"]), np.log(g[col]), 1)[0])
            rows.append({"case": flow, "scheme": scheme, "t_end": t_end, "parameter": param, "wall": wall, "method": method,
                         "resolutions": " ".join(f"{r:g}" for r in g["resolution"]), "observed_order": order})
    return pd.DataFrame(rows)


def _pct(v) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{100 * v:.2f} %"


def _mean_of_walls(rows: pd.DataFrame, col: str) -> float:
    values = rows[col].to_numpy(float) if col in rows else np.array([])
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else float("nan")


def _verdict(error: float, bound: float | None) -> str:
    if not np.isfinite(error):
        return "no trusted number (flagged)"
    if bound is None or not np.isfinite(bound):
        return ""
    return "within the paper's figure" if error <= bound else "above the paper's figure"


def reproduction_table(table: pd.DataFrame, default: str) -> pd.DataFrame:
    """The paper's reported numbers beside our ``paper`` method and our default (``default``).

    Poiseuille, the finest resolution run (the paper's numbers are for 100), every a: the mean of both walls' relative errors at t = 1 s with
    the default solver scheme and with ``scheme=paper``, and the late mean (t >= LATE_FRACTION
    t_end of the Fig. 6 runs, at the finest resolution run) where there is one. Taylor-Couette,
    the finest resolution, per omega and wall: the ``paper`` method against du/dr (what the paper
    most likely compared with) and against the rate of strain (the physical wall stress), ours
    against the rate of strain. ``note``: how the ``paper`` column compares with the paper's figure.
    """
    rows = []
    pois = table[table["case"] == "poiseuille"]
    t_main = T_END["poiseuille"]
    finest = pois["resolution"].max() if len(pois) else None
    for a in sorted(set(pois["param_value"])):
        at = pois[pois["param_value"] == a]
        main = at[(at["resolution"] == finest) & (at["scheme"] == "default") & np.isclose(at["t_end"], t_main)]
        if not len(main):
            continue
        paper_scheme = at[(at["resolution"] == finest) & (at["scheme"] == "paper") & np.isclose(at["t_end"], t_main)]
        late = at[(at["scheme"] == "default") & np.isclose(at["t_end"], FIG6_T_END)]
        late = late[late["resolution"] == late["resolution"].max()] if len(late) else late
        reported = paper_reported_error(StudyCase("poiseuille", 100.0, "accel", float(a), t_main, DT_OUT["poiseuille"]))
        bound = reported[0] if finest == 100 else None
        paper = _mean_of_walls(main, "paper_error")
        rows.append({
            "flow": "poiseuille", "case": f"Poiseuille res {finest:g}, a = {a:g}",
            "paper reported": reported[1] + ("" if finest == 100 else " (res 100)"),
            "paper, t = 1 s": paper, "paper, scheme=paper, t = 1 s": _mean_of_walls(paper_scheme, "paper_error"),
            f"{default}, t = 1 s": _mean_of_walls(main, f"{default}_error"),
            f"{default}, scheme=paper, t = 1 s": _mean_of_walls(paper_scheme, f"{default}_error"),
            "late runs": (f"res {late['resolution'].iloc[0]:g}, t {LATE_FRACTION * FIG6_T_END:g}-{FIG6_T_END:g} s"
                          if len(late) else ""),
            "paper, late": _mean_of_walls(late, "paper_error_late"),
            f"{default}, late": _mean_of_walls(late, f"{default}_error_late"),
            "note": _verdict(paper, bound)})
    tc = main_matrix(table[table["case"] == "taylor_couette"])
    if len(tc):
        finest = tc[tc["resolution"] == tc["resolution"].max()]
        tc_end = float(finest["t_end"].max())
        for row in finest.sort_values(["param_value", "wall"]).itertuples(index=False):
            r = row._asdict()
            to_slope, to_strain = r.get("paper_error_dudr", np.nan), r.get("paper_error", np.nan)
            note = ""
            if np.isfinite(to_slope) and np.isfinite(to_strain) and r["wall"] == "inner":
                note = "closer to du/dr than to the wall stress" if to_slope < to_strain else "closer to the wall stress than to du/dr"
            rows.append({
                "flow": "taylor_couette", "case": f"Taylor-Couette res {r['resolution']:g}, {r['parameter']}, {r['wall']}",
                "paper reported": _tc_reported(r["param_value"]),
                f"paper vs du/dr, t = {tc_end:g} s": to_slope, f"paper vs wall stress, t = {tc_end:g} s": to_strain,
                f"{default} vs wall stress, t = {tc_end:g} s": r.get(f"{default}_error", np.nan), "note": note})
    return pd.DataFrame(rows)


def _tc_reported(omega: float) -> str:
    """What the paper says about Taylor-Couette (no numbers): good at the lowest, worse at the highest omega."""
    if omega <= min(PAPER_OMEGAS):
        return "good agreement (low omega)"
    if omega >= max(PAPER_OMEGAS):
        return "larger error (high omega), mostly inner"
    return "not stated"


#: issue 10's bar: below this error where the solver's near-wall velocity error is below it too
ONE_PERCENT = 0.01


def finest_resolution_check(table: pd.DataFrame, method: str, bar: float = ONE_PERCENT) -> pd.DataFrame:
    """Every wall of every case at its flow's finest resolution (both schemes, every t_end): the
    solver's near-wall velocity error at the last snapshot, ``method``'s total error, its error on
    the exact field (the estimator's own) and the solver's share, and whether the rule "error below
    ``bar`` where the solver's near-wall velocity error is below ``bar``" holds, fails, or does not
    apply (the solver's velocity error at or above ``bar``)."""
    if not len(table) or f"{method}_error" not in table:
        return pd.DataFrame()
    finest = table[table["resolution"] == table.groupby("case")["resolution"].transform("max")]
    rows = []
    for _, r in finest.iterrows():
        velocity, error = r.get("solver_velocity_error", np.nan), r[f"{method}_error"]
        if not np.isfinite(velocity):
            verdict = "no velocity error recorded"
        elif velocity >= bar:
            verdict = "not required: the solver's velocity error is above the bar"
        else:
            verdict = "holds" if np.isfinite(error) and error < bar else "FAILS"
        rows.append({"case": r["case"], "resolution": r["resolution"], "parameter": r["parameter"], "scheme": r["scheme"],
                     "t_end": r["t_end"], "wall": r["wall"], "solver near-wall velocity error": velocity,
                     f"{method} error": error, f"{method} on the exact field": r.get(f"{method}_error_exact_field", np.nan),
                     f"{method} solver's share": r.get(f"{method}_solver_share", np.nan), "rule": verdict})
    return pd.DataFrame(rows)


def ok_check(table: pd.DataFrame, methods) -> pd.DataFrame:
    """Per method: the largest per-particle relative error of an ``ok`` estimate over the paper's
    matrix (both schemes) at every snapshot and at the late ones (t >= LATE_FRACTION t_end), with
    the time of the worst, how many ``ok`` estimates are more than 50 % off, the largest trusted
    error, and the largest ``ok`` error of the Fig. 6 runs to late times."""
    rows = []
    matrix_rows = table[np.isclose(table["t_end"], table["case"].map(T_END))] if len(table) else table
    late_runs = table[~table.index.isin(matrix_rows.index)]
    for m in methods:
        if f"{m}_ok_max_error" not in table:
            continue
        ok = matrix_rows[f"{m}_ok_max_error"].to_numpy(float)
        worst = int(np.nanargmax(ok)) if np.isfinite(ok).any() else None
        where = "" if worst is None else (f"{matrix_rows['case'].iloc[worst]} res {matrix_rows['resolution'].iloc[worst]:g} "
                                          f"{matrix_rows['parameter'].iloc[worst]} {matrix_rows['scheme'].iloc[worst]} scheme "
                                          f"{matrix_rows['wall'].iloc[worst]}, t = {matrix_rows[f'{m}_ok_max_time'].iloc[worst]:g} s")

        def top(frame, col):
            v = frame[col].to_numpy(float) if col in frame else np.array([])
            return float(np.nanmax(v)) if np.isfinite(v).any() else np.nan

        rows.append({"method": m, "largest ok error": top(matrix_rows, f"{m}_ok_max_error"), "where": where,
                     "ok estimates > 50 % off": int(matrix_rows[f"{m}_ok_over_half"].sum()),
                     "largest ok error, t >= t_end/2": top(matrix_rows, f"{m}_ok_max_error_late"),
                     "largest trusted error": top(matrix_rows, f"{m}_trusted_max_error"),
                     "largest ok error, Fig. 6 runs": top(late_runs, f"{m}_ok_max_error"),
                     "largest ok error, exact field": top(matrix_rows, f"{m}_exact_field_ok_max_error"),
                     "ok > 50 % off, exact field": (int(np.nansum(matrix_rows[f"{m}_exact_field_ok_over_half"]))
                                                    if f"{m}_exact_field_ok_over_half" in matrix_rows else np.nan),
                     "largest ok error, exact field, Fig. 6 runs": top(late_runs, f"{m}_exact_field_ok_max_error")})
    return pd.DataFrame(rows)


def over_half_rows(table: pd.DataFrame, methods) -> pd.DataFrame:
    """The walls of the paper's matrix where some method's ``ok`` estimate is more than 50 % off, with
    what tells estimator and solver apart there: per method the largest ``ok`` error, how many of
    its ``ok`` estimates (of how many) are more than 50 % off, the largest error on the exact field at
    those same particles and snapshots, and the largest ``ok`` error on the exact field anywhere on
    the wall; per wall the snapshot of the default's worst, the analytic stress then, the solver's
    near-wall velocity error then (relative; its rms against the exact rms) and the solver's net fluid
    velocity error then (the fluid's mean velocity against the exact field's)."""
    matrix_rows = table[np.isclose(table["t_end"], table["case"].map(T_END))] if len(table) else table
    cols = [f"{m}_ok_max_error" for m in methods if f"{m}_ok_max_error" in matrix_rows]
    if not cols:
        return pd.DataFrame()
    bad = matrix_rows[(matrix_rows[cols] > 0.5).any(axis=1)]
    lead = next((m for m in [default_method(), *methods] if f"{m}_ok_max_time" in bad), None)
    rows = []
    for _, r in bad.iterrows():
        worst = max((m for m in methods if f"{m}_ok_max_error" in r), key=lambda m: np.nan_to_num(r[f"{m}_ok_max_error"]))
        at = lead if r.get(f"{lead}_ok_max_error", 0) > 0.5 else worst
        row = {"case": f"{r['case']} res {r['resolution']:g} {r['parameter']} {r['scheme']} scheme", "wall": r["wall"],
               "t [s]": r[f"{at}_ok_max_time"], "analytic [Pa]": r[f"{at}_ok_max_analytic_Pa"],
               "solver near-wall velocity error": r[f"{at}_ok_max_velocity_error"],
               "its rms / exact rms [m/s]": f"{r[f'{at}_ok_max_velocity_error_rms']:.2g} / {r[f'{at}_ok_max_exact_velocity_rms']:.2g}",
               "net fluid velocity error [m/s]": f"{r[f'{at}_ok_max_net_velocity_error']:.2g}"}
        for m in methods:
            if f"{m}_ok_max_error" not in r:
                continue
            row[f"{m}: ok error"] = r[f"{m}_ok_max_error"]
            row[f"{m}: > 50 % / ok"] = f"{int(r[f'{m}_ok_over_half'])} / {int(r.get(f'{m}_ok_count', 0))}"
            row[f"{m}: exact field there"] = r.get(f"{m}_over_half_exact_field_max", np.nan)
            row[f"{m}: flagged there / ok there"] = (
                f"{int(np.nan_to_num(r.get(f'{m}_over_half_exact_field_flagged', 0)))} / "
                + _pct(r.get(f"{m}_over_half_exact_field_ok_max", np.nan)))
            row[f"{m}: exact field, wall"] = r.get(f"{m}_exact_field_ok_max_error", np.nan)
        rows.append(row)
    return pd.DataFrame(rows)
