"""``study.md`` and the error table as Markdown: the headline numbers, the reproduction table and
why it differs, Taylor-Couette against both references, the two solver schemes, the late times,
the estimator's and the solver's shares, the ``ok`` check."""

from __future__ import annotations

import numpy as np
import pandas as pd

from mpsshear.study.cases import FIG6_T_END, LATE_FRACTION, MAIN_METHODS, SCHEMES, T_END, StudyCase, default_method
from mpsshear.study.record import REFERENCE_FLOOR
from mpsshear.study.tables import (_mean_of_walls, _pct, finest_resolution_check, main_matrix, ok_check,
                                   over_half_rows)


def table_markdown(table: pd.DataFrame, methods) -> str:
    """The error table as Markdown (errors in %, estimates in Pa): the last snapshot's error of
    every method, the late mean of the first two."""
    from mpsshear.report.markdown import markdown_table

    cols = ["case", "resolution", "parameter", "scheme", "t_end", "wall", "time", "analytic_Pa"]
    for m in methods:
        cols += [f"{m}_Pa", f"{m}_error"]
    cols += [f"{m}_error_late" for m in methods[:2]]
    cols += [c for m in methods[:3] for c in (f"{m}_error_exact_field", f"{m}_solver_share")]
    cols += ["solver_velocity_error"]
    cols += [f"{m}_failed" for m in methods[:1]]
    cols += ["paper_reported_error", "solver_s"] + [f"{m}_s_per_snapshot" for m in methods[:2]]
    cols = [c for c in cols if c in table]
    fmt = {c: _pct for c in cols if c.endswith(("_error", "_error_late", "_failed", "_exact_field", "_share"))}
    return markdown_table(table[cols], fmt)


def _fmt_all(frame: pd.DataFrame) -> dict:
    return {c: _pct for c in frame.columns if frame[c].dtype.kind == "f"}


def taylor_couette_markdown(table: pd.DataFrame, methods) -> str:
    """Taylor-Couette against both references: the rate of strain (wall stress) and du/dr."""
    from mpsshear.report.markdown import markdown_table

    tc = main_matrix(table[table["case"] == "taylor_couette"])
    if not len(tc):
        return ""
    cols = ["resolution", "parameter", "wall", "analytic_Pa", "analytic_dudr_Pa"]
    for m in methods:
        cols += [f"{m}_Pa", f"{m}_error", f"{m}_error_dudr"]
    cols = [c for c in cols if c in tc]
    return markdown_table(tc[cols], {c: _pct for c in cols if "_error" in c})


def schemes_markdown(table: pd.DataFrame, methods) -> str:
    """Poiseuille at t = 1 s with the solver's default scheme and ``scheme=paper`` side by side
    (mean of both walls' relative errors)."""
    from mpsshear.report.markdown import markdown_table

    pois = table[(table["case"] == "poiseuille") & np.isclose(table["t_end"], T_END["poiseuille"])]
    if not len(pois) or set(pois["scheme"]) != set(SCHEMES):
        return ""
    rows = []
    for (res, a), group in pois.groupby(["resolution", "param_value"], sort=True):
        row = {"resolution": res, "accel": a}
        for m in methods:
            for scheme in SCHEMES:
                row[f"{m}, {scheme} scheme"] = _mean_of_walls(group[group["scheme"] == scheme], f"{m}_error")
        rows.append(row)
    frame = pd.DataFrame(rows)
    return markdown_table(frame, _fmt_all(frame.drop(columns=["resolution", "accel"])))


def late_markdown(table: pd.DataFrame, methods) -> str:
    """The Fig. 6 runs: error at the last snapshot and the mean over the late snapshots."""
    from mpsshear.report.markdown import markdown_table

    late = table[(table["case"] == "poiseuille") & np.isclose(table["t_end"], FIG6_T_END)]
    if not len(late):
        return ""
    rows = []
    for (res, a), group in late.groupby(["resolution", "param_value"], sort=True):
        row = {"resolution": res, "accel": a, "analytic_Pa (t_end)": float(group["analytic_Pa"].abs().mean())}
        for m in methods:
            row[f"{m}, last"] = _mean_of_walls(group, f"{m}_error")
            row[f"{m}, late mean"] = _mean_of_walls(group, f"{m}_error_late")
        default = default_method()
        row[f"{default} on the exact field, late mean"] = _mean_of_walls(group, f"{default}_error_exact_field_late")
        row["solver near-wall velocity error, late mean"] = _mean_of_walls(group, "solver_velocity_error_late")
        row["solver_s"] = float(group["solver_s"].iloc[0])
        rows.append(row)
    frame = pd.DataFrame(rows)
    return markdown_table(frame, {c: _pct for c in frame.columns if c.endswith(("last", "late mean"))})


def _late_note() -> str:
    return ("The estimator's own error (the default on the exact field at the same particles) falls with time and "
            "resolution; the late error beyond it is the solver's (compare its near-wall velocity error; before the solver "
            "remeshed, issue 12, the a = 5 runs left the laminar flow after t ~ 3 s and ended 10-44 % off).")


def shares_markdown(table: pd.DataFrame, methods) -> str:
    """Per case and wall: the solver's near-wall velocity error and, per method, the total error,
    the error on the exact field at the same particles (the estimator's) and the solver's share."""
    from mpsshear.report.markdown import markdown_table

    if not len(table) or "solver_velocity_error" not in table:
        return ""
    cols = ["case", "resolution", "parameter", "scheme", "t_end", "wall", "solver_velocity_error"]
    for m in methods:
        cols += [f"{m}_error", f"{m}_error_exact_field", f"{m}_solver_share"]
    cols = [c for c in cols if c in table]
    return markdown_table(table[cols], {c: _pct for c in cols if c.endswith(("_error", "_exact_field", "_share"))})


def exact_field_summary(check: pd.DataFrame) -> str:
    """One paragraph from :func:`mpsshear.study.tables.ok_check`: which methods keep every ``ok`` estimate within 50 % on the
    exact field at the solver's particles (the estimator's share of the rule) and which do not."""
    if "ok > 50 % off, exact field" not in check or not np.isfinite(check["ok > 50 % off, exact field"]).any():
        return ""
    held = check[check["ok > 50 % off, exact field"] == 0]
    broke = check[check["ok > 50 % off, exact field"] > 0]
    text = ("**The estimators on the exact field at the solver's particles** (every snapshot of every case, "
            "the paper's matrix with both schemes): ")
    if len(held):
        text += (", ".join(f"`{r['method']}`" for _, r in held.iterrows()) + " keep every `ok` estimate within 50 % "
                 "(largest " + ", ".join(f"{_pct(r['largest ok error, exact field'])}" for _, r in held.iterrows()) + ")")
    if len(broke):
        text += ("; " if len(held) else "") + ", ".join(
            f"`{r['method']}` has {int(r['ok > 50 % off, exact field'])} `ok` estimate(s) more than 50 % off "
            f"(largest {_pct(r['largest ok error, exact field'])}): the estimator's own" for _, r in broke.iterrows())
    return text + (". What the solver's field adds beyond these is the solver's; the table below shows it particle "
                   "by particle where an `ok` estimate is more than 50 % off.")


def paper_radius() -> str:
    """The ``paper`` method's default radius as the estimators state it, for the text."""
    from mpsshear import estimators

    module = estimators.method_module("paper")
    value = getattr(module, "DEFAULT_RADIUS", None) or getattr(module, "DEFAULT_RADIUS_SPACINGS", None)
    return f"{value:g} l0" if isinstance(value, (int, float)) else "its estimator's default"


WHY = """Where and why they differ (the causes, each measured in the tables above):

1. **The regression radius.** The paper's value is lost ("pre-stipulated (valendo .)"); 2.1 l0
   is the MPS kernel radius, at which the fluid near a lattice wall lies at two distances only
   and the three-parameter fit is singular (flagged, no number). The `paper` method here runs at
   its default radius ({paper_radius}).
2. **What the Taylor-Couette error is measured against.** The literal method fits the velocity
   relative to the wall particle along its fixed tangent: it measures du/dr at the wall (steady
   `A - B/R1^2`, most likely the paper's Eq. 21), not the rate of strain. **The physical wall
   stress of the rotating cylinder is mu r d(u/r)/dr = mu (du/dr - u/r)**, which differs from
   mu du/dr by mu omega on the inner wall (42 % of its magnitude in steady state for these
   radii); on the fixed outer wall the two agree. The `paper` columns are given against both.
3. **Time.** The paper does not state the time of its reported errors; its Fig. 6 shows the
   shear rate against time. Ours are at t = 1 s (the matrix) and, for the Fig. 6 cases, at
   t = {late_end:g} s and averaged over t >= {late_from:g} s. The estimator is linear in the
   velocity, so an error growing with a at late times is the solver's, not the estimator's.
4. **The solver.** `scheme=paper` is the paper's boundary treatment (standard source, mirrored
   dummy velocities, lattice n0; a compressibility closure of 0.05 that the paper does not
   state); the default scheme is ours (reference_solver/README.md).
"""


SHARES_HOW = """How to read it: `_error` is the total, the estimate on the solver's snapshot against the analytic
wall stress. `_error_exact_field` is the same method, at the same radius and flags, on the exact
start-up field put on the very same particles (the snapshot's positions, kinds and pressure; fluid
velocities from the analytic solution, wall and dummy particles at their wall's velocity): the
estimator's own error on the solver's layout. `_solver_share` is |estimate - estimate on the exact
field| / |analytic|, what the solver's velocity error makes of the estimate; for these fits (linear
in the velocity) the two signed shares add up to the signed total, so the total lies between their
difference and their sum. `solver_velocity_error` is the solver's own error where the fit reads it:
the relative L2 error of the tangential velocity relative to the wall over the fluid within
{layer} of the wall (the default method's radius), at the last snapshot. A small `_error_exact_field`
beside a large total is the solver's error; a total close to `_error_exact_field` is the estimator's."""


def _layer_text(table: pd.DataFrame) -> str:
    values = table["velocity_layer_spacings"].dropna().unique() if "velocity_layer_spacings" in table else []
    return " / ".join(f"{v:g}" for v in values) + " spacings" if len(values) else "the default radius"


def study_markdown(kind: str, table: pd.DataFrame, orders: pd.DataFrame, figs: list[tuple[str, str]],
                   methods, cases: list[StudyCase], missing: list[StudyCase] = (), stale=(),
                   reproduction: pd.DataFrame | None = None, paper_radius: str = "") -> str:
    """``study.md``: how it was made, the headline numbers, the reproduction table, Taylor-Couette
    against both references, the two solver schemes, the late times, the ``ok`` check, the error
    table and the figures."""
    from mpsshear.report.markdown import markdown_table

    t_ends = sorted({(c.flow, c.t_end) for c in cases})
    made = f"`mpsshear study paper --{kind}`" if kind in ("quick", "full") else "`mpsshear.study.run_study(cases=...)`"
    lines = [f"# The paper's validation matrix ({kind})", "",
             f"Made with {made}. Errors: relative error of each wall's mean wall "
             "shear stress (trusted estimates: status ok or a soft flag; where a method trusts none, the number it gives anyway, see `<method>_failed`) at the last snapshot against the analytic start-up "
             "solution at that time (`_late`: the mean over the snapshots at t >= "
             f"{LATE_FRACTION:g} t_end); " + ", ".join(f"{f} to t = {t:g} s" for f, t in t_ends) + ".", ""]
    if missing:
        lines += [f"**Not yet run: {len(missing)} of {len(cases)} cases** ({', '.join(c.case_id for c in missing)}); "
                  f"`mpsshear study paper --{kind}` runs them (finished cases are kept).", ""]
    if stale:
        which = ", ".join(stale) if len(stale) <= 6 else "their records carry the code fingerprints"
        lines += [f"**{len(stale)} of {len(cases)} cases were computed with earlier solver or analysis code** "
                  f"({which}); `mpsshear study paper --{kind}` recomputes them.", ""]
    main = main_matrix(table)
    lines += ["## Headline (the paper's matrix, default solver scheme)", ""]
    head = []
    for method in methods:
        col = f"{method}_error"
        if col in main and np.isfinite(main[col]).any():
            finest = main[main["resolution"] == main.groupby("case")["resolution"].transform("max")]
            head.append({"method": method, "median error": main[col].median(), "max error": main[col].max(),
                         "max error, finest resolution": finest[col].max()})
    if head:
        lines += [markdown_table(pd.DataFrame(head), {c: _pct for c in ("median error", "max error",
                                                                         "max error, finest resolution")}), ""]
    if reproduction is not None and len(reproduction):
        lines += ["## Reproduction: the paper's numbers, its method, our default", ""]
        for _, part in reproduction.groupby("flow", sort=False):
            part = part.drop(columns="flow").dropna(axis=1, how="all")
            lines += [markdown_table(part, _fmt_all(part)), ""]
        lines += [WHY.format(paper_radius=paper_radius or "see the estimators' README", late_end=FIG6_T_END,
                             late_from=LATE_FRACTION * FIG6_T_END), ""]
    sections = [("Taylor-Couette against both references (`_error`: the wall stress, rate of strain; "
                 "`_error_dudr`: du/dr at the wall)", taylor_couette_markdown(table, methods[:3])),
                ("Poiseuille with both solver schemes (t = 1 s, mean of both walls)", schemes_markdown(table, methods[:3])),
                (f"The paper's Fig. 6 cases to late times (t = {FIG6_T_END:g} s; mean of both walls)",
                 (late_markdown(table, methods[:3]) + "\n\n" + _late_note()) if late_markdown(table, methods[:3]) else "")]
    for title, body in sections:
        if body:
            lines += [f"## {title}", "", body, ""]
    shares = shares_markdown(table, methods[:3])
    if shares:
        lines += ["## Estimator and solver apart: the exact field at the solver's particles", "",
                  SHARES_HOW.format(layer=_layer_text(table)), "", shares, ""]
    default = default_method()
    finest = finest_resolution_check(table, default) if default in methods else pd.DataFrame()
    if len(finest):
        applies = finest[finest["rule"].isin(["holds", "FAILS"])]
        fails = applies[applies["rule"] == "FAILS"]
        lines += [f"### At the finest resolution: `{default}` (the default) below 1 % where the solver's near-wall "
                  "velocity error is below 1 %", "",
                  f"{len(applies)} of {len(finest)} walls at the finest resolution have a near-wall velocity error below "
                  f"1 %; on {len(applies) - len(fails)} of them the default's error is below 1 %"
                  + (f", on {len(fails)} it is not (marked FAILS)." if len(fails) else ": the rule holds."), "",
                  markdown_table(finest, {c: _pct for c in finest.columns if c.startswith(("solver", default))}), ""]
    check = ok_check(table, methods)
    if len(check):
        lines += ["## Per-particle check: no `ok` estimate more than 50 % off", "",
                  "The largest relative error of one wall particle's estimate with status `ok` against the analytic "
                  "wall stress, over the paper's matrix (both solver schemes, every wall), at every snapshot after the "
                  f"start whose analytic value is at least {REFERENCE_FLOOR:g} of the wall's largest, and at the late "
                  "ones only; beside it the largest error of any trusted (soft-flagged) estimate, and of `ok` estimates "
                  "in the Fig. 6 runs to late times (where the solver's own error, issue 12, is measured too).", "",
                  markdown_table(check, {c: _pct for c in check.columns if c.startswith("largest")}), ""]
        lines += [exact_field_summary(check), ""]
        bad = over_half_rows(table, methods)
        if len(bad):
            lines += ["Where an `ok` estimate is more than 50 % off, per wall: the snapshot of the worst, the analytic "
                      "stress then, the solver's near-wall velocity error then (relative, and its rms against the exact "
                      "field's rms in the layer), the error of the fluid's mean velocity then (a drift or sloshing of the "
                      "whole fluid, which the exact flow does not have), and per method the worst `ok` error, "
                      "how many `ok` estimates are more than 50 % off (of all the wall's `ok` estimates in the run), the "
                      "largest error of the same method on the exact field at those same particles and snapshots "
                      "(`exact field there`; `flagged there / ok there`: how many of them the method flags on the exact "
                      "field, e.g. `under_resolved`, and the largest error of those it keeps `ok` there) and anywhere on "
                      "the wall (`exact field, wall`). Where `exact field there` is within 50 %, the estimator holds the "
                      "rule on the exact field at those very particles and the excess is the solver's; where it is not "
                      "but the method flags them on the exact field, the exact layer is too thin for the stencil there "
                      "and the solver's error hides the flag.", "",
                      markdown_table(bad, {c: _pct for c in bad.columns
                                           if c.endswith(("error", "there", "wall")) and bad[c].dtype.kind == "f"}), ""]
    lines += ["## Error table", "", table_markdown(table, methods), ""]
    shown = orders[orders["method"].isin(MAIN_METHODS) & np.isfinite(orders["observed_order"])]
    if len(shown):
        lines += ["## Observed orders (error ~ resolution^-p)", "", markdown_table(shown), ""]
    for name, caption in figs:
        lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    return "\n".join(lines)
