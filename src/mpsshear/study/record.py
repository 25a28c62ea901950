"""What a study record keeps of one analysis (:func:`method_record`): per wall the time series of
the mean estimate against the analytic start-up solution and the lab-frame slope du/dn
(:func:`lab_frame_slope`), the largest per-particle errors, and with the exact-field analyses the
estimator's and the solver's shares of the error."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from mpsshear.study.cases import LATE_FRACTION


#: per-particle errors count at snapshots whose reference is at least this fraction of its largest magnitude
REFERENCE_FLOOR = 0.1


def lab_frame_slope(case: dict, body: str, t: float) -> float:
    """``mu t.G.n`` [Pa] at the reference flow's wall ``body`` at time ``t`` [s]: the normal slope
    of the tangential velocity in the lab frame (the wall's own rotation not removed), which is
    what the paper's literal method fits (velocity relative to the wall particle along its fixed
    tangent). On a plane wall it is the wall shear stress; on a rotating cylinder it is
    ``mu du/dr`` (steady: ``mu (A - B/R1^2)``, the paper's Eq. 21 most likely), not the physical
    wall stress ``mu r d(u/r)/dr = mu (du/dr - u/r)``; the two differ by ``mu omega`` on the
    inner wall and agree on the fixed outer wall. Same sign convention as
    :func:`mpsshear.analytic.wall_shear_stress`."""
    from mpsshear import analytic

    wall = analytic.reference_wall(case, body)
    grad = analytic.velocity_gradient(case, wall.point[None, :], t)[0, :2, :2]
    tangent = np.array([wall.normal[1], -wall.normal[0]])
    return float(case["fluid"]["viscosity"]) * float(tangent @ grad @ wall.normal)


def _particle_relative(result, body: str, times: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-particle relative errors (time, wall) of ``body``'s estimates in ``result`` against
    ``reference`` (T,) [Pa] at ``times`` [s], NaN outside the counted snapshots (see
    :func:`_particle_errors`) and other bodies; and the status (time, wall)."""
    tau = result["wall_shear_stress"].values
    mine = result["wall_body"].values == body
    ref = np.full(len(result["time"]), np.nan)
    index = {float(t): k for k, t in enumerate(result["time"].values)}
    for t, value in zip(times, reference):
        if float(t) in index:
            ref[index[float(t)]] = value
    scale = np.nanmax(np.where(result["time"].values > 0, np.abs(ref), np.nan), initial=0.0)
    after_start = result["time"].values > 0  # at t = 0 the fluid is at rest and the start-up series undefined
    usable = np.isfinite(ref) & (np.abs(ref) >= REFERENCE_FLOOR * scale) & (scale > 0) & after_start
    rel = np.abs(tau - ref[:, None]) / np.where(usable, np.abs(ref), 1.0)[:, None]
    return np.where(usable[:, None] & mine & np.isfinite(tau), rel, np.nan), result["status"].values


def _particle_errors(result, body: str, times: np.ndarray, reference: np.ndarray, late_from: float = 0.0) -> dict:
    """Largest relative error of the per-particle estimates of ``body`` against ``reference``
    (T,) [Pa] at ``times`` [s]: among status ``ok`` and among trusted (soft-flagged) estimates,
    and how many ``ok`` ones are more than 50 % off; ``late_max``: the largest ``ok`` error at
    t >= ``late_from`` [s]. Counted are the snapshots whose reference is
    at least REFERENCE_FLOOR of its largest magnitude in the run (a relative error against a
    wall the start-up has not reached yet, e.g. the outer cylinder at t = 0.05 s, measures nothing)."""
    from mpsshear.estimators.status import FAILED, OK

    rel, status = _particle_relative(result, body, times, reference)
    ok = np.where(status == OK, rel, np.nan)
    trusted = np.where(status < FAILED, rel, np.nan)

    def largest(a):
        return float(np.nanmax(a)) if np.isfinite(a).any() else float("nan")

    worst_time = (float(result["time"].values[np.nanargmax(np.nanmax(np.where(np.isfinite(ok), ok, -1.0), axis=1))])
                  if np.isfinite(ok).any() else float("nan"))
    late = result["time"].values >= late_from - 1e-9
    return {"max": largest(ok), "trusted_max": largest(trusted), "over_half": int(np.sum(ok > 0.5)),
            "ok_count": int(np.isfinite(ok).sum()), "max_time": worst_time, "late_max": largest(ok[late])}


def _body_means(result, body: str, times) -> np.ndarray:
    """Per time of ``times`` [s]: the mean of ``body``'s trusted estimates [Pa] in ``result``
    (where none is trusted, of every finite one; NaN where there is none, or the time is absent)."""
    from mpsshear.estimators.status import FAILED

    tau = result["wall_shear_stress"].values
    mine = (result["wall_body"].values == body) & np.isfinite(tau)
    trusted = mine & (result["status"].values < FAILED)
    index = {float(t): k for k, t in enumerate(result["time"].values)}
    out = np.full(len(times), np.nan)
    for i, t in enumerate(times):
        k = index.get(float(t))
        if k is not None:
            use = trusted[k] if trusted[k].any() else mine[k]
            out[i] = float(tau[k][use].mean()) if use.any() else np.nan
    return out


def _exact_field_entry(result, exact_result, body: str, times: np.ndarray, exact: np.ndarray,
                       estimate: np.ndarray, late_from: float) -> dict:
    """The estimator's and the solver's shares of one body's error: the estimate on the exact field
    (:func:`mpsshear.study.runs.exact_field_analyses`) per snapshot, its relative error against ``exact`` (T,) [Pa]
    (the estimator's own), ``|estimate - that| / |exact|`` (the solver's share; ``estimate`` (T,) is
    the one on the solver's field), the per-particle ``ok`` check on the exact field, and, at the
    solver-field ``ok`` estimates more than 50 % off, the largest exact-field error at the same
    particles and snapshots (NaN when the two results' wall particles do not line up)."""
    from mpsshear.estimators.status import OK

    on_exact = _body_means(exact_result, body, times)
    scale = np.where(exact != 0, np.abs(exact), np.nan)
    ok = _particle_errors(exact_result, body, times, exact, late_from)
    rel_solver, status_solver = _particle_relative(result, body, times, exact)
    rel_exact, status_exact = _particle_relative(exact_result, body, times, exact)
    lined_up = (rel_solver.shape == rel_exact.shape
                and np.array_equal(result["particle"].values, exact_result["particle"].values))
    bad = (status_solver == OK) & (rel_solver > 0.5) if lined_up else np.zeros(rel_solver.shape, bool)
    at_bad = rel_exact[bad & np.isfinite(rel_exact)] if lined_up else np.array([])
    # the same particles on the exact field: flagged there (e.g. under_resolved, a start-up layer thinner
    # than the stencil) or ok, and then how far off
    flagged_there = int(np.sum(bad & (status_exact != OK))) if lined_up else 0
    ok_there = rel_exact[bad & (status_exact == OK) & np.isfinite(rel_exact)] if lined_up else np.array([])
    return {"exact_field_estimate_series": on_exact.tolist(),
            "exact_field_relative_error_series": (np.abs(on_exact - exact) / scale).tolist(),
            "solver_share_series": (np.abs(estimate - on_exact) / scale).tolist(),
            "exact_field_ok_max_error": ok["max"], "exact_field_ok_max_time": ok["max_time"],
            "exact_field_ok_over_half": ok["over_half"], "exact_field_trusted_max_error": ok["trusted_max"],
            "over_half_lined_up": bool(lined_up), "over_half_exact_field_max": float(at_bad.max()) if len(at_bad) else None,
            "over_half_exact_field_flagged": flagged_there,
            "over_half_exact_field_ok_max": float(ok_there.max()) if len(ok_there) else None}


def method_record(result, analysis_dir: Path, exact_result=None) -> dict:
    """What the study keeps of one analysis, per body: the time series of the mean shear rate and
    stress, of the estimate (mean of the trusted estimates; where a method trusts none, the mean
    of the numbers it gives anyway, marked untrusted) and of two references, the analytic wall
    shear stress (rate of strain) and :func:`lab_frame_slope` (du/dr); at the last time the
    estimate and its errors against both; the largest per-particle errors of ``ok`` and trusted
    estimates over every snapshot (:func:`_particle_errors`); the cost. With ``exact_result`` (the
    method on the exact field at the same particles, :func:`mpsshear.study.runs.exact_field_analyses`), the estimator's
    and the solver's shares (:func:`_exact_field_entry`)."""
    summary = pd.read_csv(analysis_dir / "summary.csv")
    errors = pd.read_csv(analysis_dir / "errors.csv") if (analysis_dir / "errors.csv").is_file() else None
    n_snap = max(1, int(result.sizes["time"]))
    case = json.loads(result.attrs["case"])
    viscosity = float(result.attrs.get("viscosity") or case["fluid"]["viscosity"])
    out = {"seconds_per_snapshot": float(result.attrs.get("analysis_seconds", np.nan)) / n_snap,
           "snapshots": n_snap, "viscosity": viscosity, "bodies": {}}
    for body, rows in summary.groupby("body", sort=False):
        rows = rows.sort_values("time")
        last_row = rows.iloc[-1]
        entry = {"time": rows["time"].tolist(), "shear_rate_mean": rows["shear_rate_mean"].tolist(),
                 "wall_shear_stress_mean": rows["wall_shear_stress_mean"].tolist(),
                 "n_flagged_last": int(last_row["n_flagged"]), "n_failed_last": int(last_row["n_failed"]),
                 "n_wall_last": int(last_row["n_wall"])}
        if errors is not None:
            e = errors[(errors["body"] == body) & (errors["quantity"] == "wall_shear_stress")].sort_values("time")
            if len(e):
                every = rows.set_index("time")["wall_shear_stress_mean_all"]
                trusted = np.isfinite(e["estimate"].to_numpy(float))
                # no trusted estimate: the number the method gives, marked untrusted
                estimate = np.where(trusted, e["estimate"], every.reindex(e["time"]).to_numpy(float))
                exact = e["analytic"].to_numpy(float)
                slope = np.array([lab_frame_slope(case, body, float(t)) for t in e["time"]])  # per snapshot, not particle
                rel = np.abs(estimate - exact) / np.where(exact != 0, np.abs(exact), np.nan)
                rel_slope = np.abs(estimate - slope) / np.where(slope != 0, np.abs(slope), np.nan)
                late_from = LATE_FRACTION * float(e["time"].max())
                ok = _particle_errors(result, body, e["time"].to_numpy(float), exact, late_from)
                ok_slope = _particle_errors(result, body, e["time"].to_numpy(float), slope)
                entry.update(time_last=float(e["time"].iloc[-1]), analytic=float(exact[-1]), estimate=float(estimate[-1]),
                             trusted=bool(trusted[-1]), relative_error=float(rel[-1]),
                             analytic_dudr=float(slope[-1]), relative_error_dudr=float(rel_slope[-1]),
                             error_time=e["time"].tolist(), estimate_series=estimate.tolist(),
                             trusted_series=trusted.tolist(), relative_error_series=rel.tolist(),
                             relative_error_dudr_series=rel_slope.tolist(),
                             analytic_series=exact.tolist(), analytic_rate_series=(exact / viscosity).tolist(),
                             analytic_dudr_rate_series=(slope / viscosity).tolist(),
                             ok_max_error=ok["max"], ok_max_time=ok["max_time"], ok_max_error_late=ok["late_max"],
                             trusted_max_error=ok["trusted_max"],
                             ok_over_half=ok["over_half"], ok_count=ok["ok_count"],
                             ok_max_error_dudr=ok_slope["max"])
                if exact_result is not None:
                    entry.update(_exact_field_entry(result, exact_result, body, e["time"].to_numpy(float), exact,
                                                    np.asarray(estimate, float), late_from))
        out["bodies"][body] = entry
    return out
