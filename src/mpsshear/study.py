"""``mpsshear study paper``: the source paper's validation matrix, end to end (PHYSICS.md section 4).

For every case of the matrix (Poiseuille: resolution H/l0 x body force a; Taylor-Couette:
resolution (R2-R1)/l0 x inner angular velocity omega) the reference solver runs from rest to
``t_end``; every snapshot is analysed with the paper's estimator and ours (and, cheaply, the
others); the error of each wall's mean shear stress at the last snapshot against the analytic
start-up solution at that time goes into the error table, next to the paper's reported error
where known and the wall-clock costs.

Outputs in ``--out`` (default ``./mpsshear-out/study``): ``study_table.csv`` and
``study_table.md`` (the error table), ``convergence.csv`` (observed orders), ``convergence.png``,
``speed_vs_error.png``, ``fig07_poiseuille_error.png``, ``fig10_taylor_couette_shear.png`` and
``study.md``. The solver runs and per-case records live in ``--work`` (default
``./mpsshear-out/study-runs``); a case whose record ``<work>/<case>/record.json`` is complete is
skipped on a re-run, so an interrupted study resumes where it stopped. The plan (cases and
predicted cost, from a cost model fitted to the records already made) is printed first.
"""

from __future__ import annotations

import argparse
import json
import math
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mpsshear import progress
from mpsshear.errors import MpsshearError

DEFAULT_OUT = Path("mpsshear-out") / "study"
DEFAULT_WORK = Path("mpsshear-out") / "study-runs"

GLYCERIN = {"density": 1260.0, "viscosity": 1.412}
CHANNEL = {"height": 0.2}
ANNULUS = {"inner_radius": 0.05, "outer_radius": 0.125}

#: the paper's matrix (PHYSICS.md section 4)
PAPER_POISEUILLE_RESOLUTIONS = (20, 40, 100)
PAPER_ACCELS = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)  # m s-2
PAPER_TC_RESOLUTIONS = (15, 37.5, 40)
PAPER_OMEGAS = (5.0, 10.0, 20.0, 50.0)  # rad s-1

#: the estimators compared: the paper's, ours (the default) and the cheap others
METHODS = ("paper", "quadratic", "linear", "weighted", "lsq2d", "wall_force")
MAIN_METHODS = ("paper", "quadratic")

#: simulated time [s] and output interval [s] per flow
T_END = {"poiseuille": 1.0, "taylor_couette": 0.5}
DT_OUT = {"poiseuille": 0.1, "taylor_couette": 0.05}

#: a first guess of the solver's cost per step, c0 + c1 * particles [s], replaced by a fit to the records
DEFAULT_STEP_COST = 3e-3
DEFAULT_COST_PER_PARTICLE_STEP = 2e-5
#: a first guess of one analysis [s per snapshot and method]
DEFAULT_ANALYSIS_COST = 0.05


@dataclass(frozen=True)
class StudyCase:
    """One solver run of the matrix. ``param`` is ``accel`` [m s-2] or ``omega`` [rad s-1]."""

    flow: str
    resolution: float
    param: str
    value: float
    t_end: float
    dt_out: float

    @property
    def case_id(self) -> str:
        res = f"{self.resolution:g}".replace(".", "p")
        val = f"{self.value:g}".replace(".", "p")
        return f"{self.flow}_r{res}_{self.param}{val}"

    def params(self) -> dict:
        return {self.param: float(self.value)}


def paper_reported_error(case: StudyCase) -> tuple[float | None, str]:
    """The paper's reported error for this case: (number or bound, text), (None, "") where unknown."""
    if case.flow == "poiseuille" and case.resolution == 100:
        return (0.128, "12.8 %") if case.value == 10.0 else (0.05, "< 5 %")
    return None, ""


def matrix(kind: str = "full", *, t_end: dict | None = None) -> list[StudyCase]:
    """The study's cases: ``"full"`` is the paper's matrix; ``"quick"`` a CI-sized subset at
    resolutions 20 (Poiseuille, a = 0.5 and 5) and 15 (Taylor-Couette, omega = 5 and 20)."""
    t_end = {**T_END, **(t_end or {})}
    if kind == "full":
        pois = [(r, a) for r in PAPER_POISEUILLE_RESOLUTIONS for a in PAPER_ACCELS]
        tc = [(r, w) for r in PAPER_TC_RESOLUTIONS for w in PAPER_OMEGAS]
    elif kind == "quick":
        pois = [(20, 0.5), (20, 5.0)]
        tc = [(15, 5.0), (15, 20.0)]
    else:
        raise MpsshearError(f"study matrix {kind!r} is unknown; use quick or full")
    cases = [StudyCase("poiseuille", float(r), "accel", float(a), t_end["poiseuille"], DT_OUT["poiseuille"]) for r, a in pois]
    cases += [StudyCase("taylor_couette", float(r), "omega", float(w), t_end["taylor_couette"], DT_OUT["taylor_couette"])
              for r, w in tc]
    return cases


# ----------------------------------------------------------------------------------------------
# The plan: particle counts, steps, predicted cost


def case_size(case: StudyCase) -> tuple[int, int]:
    """(particles, time steps) of a case, from the solver's layout and time-step rules
    (dt = min(0.2 l0/U, 0.2 l0^2/nu), U the analytic peak speed at t_end)."""
    from mpsshear import analytic

    nu = GLYCERIN["viscosity"] / GLYCERIN["density"]
    if case.flow == "poiseuille":
        height = CHANNEL["height"]
        rows = int(round(case.resolution))
        l0 = height / rows
        particles = 7 * (rows + 5)
        speed = float(analytic.poiseuille_velocity(np.array([height / 2]), case.t_end, accel=case.value,
                                                   height=height, nu=nu)[0])
    else:
        r1, r2 = ANNULUS["inner_radius"], ANNULUS["outer_radius"]
        k = int(round(case.resolution))
        l0 = (r2 - r1) / k
        radii = r1 + np.arange(-2, k + 3) * l0
        particles = int(np.round(2 * np.pi * radii / l0).sum())
        speed = case.value * r1
    dt = min(0.2 * l0 / max(speed, 1e-12), 0.2 * l0 * l0 / nu)
    return particles, int(math.ceil(case.t_end / dt))


def cost_model(records: list[dict]) -> tuple[float, float]:
    """Solver cost per step ``c0 + c1 * particles`` [s]: (c0, c1) fitted (non-negative least squares)
    to the finished records, or the first guess when fewer than two records of different sizes exist."""
    rows = [(r["steps"], r["steps"] * r["particles"], r["solver_seconds"]) for r in records
            if r.get("solver_seconds") and r.get("steps")]
    if len({r[1] / r[0] for r in rows}) >= 2:
        from scipy.optimize import nnls

        a = np.array([r[:2] for r in rows], float)
        b = np.array([r[2] for r in rows], float)
        scale = 1.0 / b  # relative residuals: small and large runs count alike
        (c0, c1), _ = nnls(a * scale[:, None], b * scale)
        if c0 + c1 > 0:
            return float(c0), float(c1)
    return DEFAULT_STEP_COST, DEFAULT_COST_PER_PARTICLE_STEP


def plan(cases: list[StudyCase], work: Path, n_methods: int = len(METHODS)) -> pd.DataFrame:
    """The plan table: case, particles, steps, done (record complete) and predicted seconds (solver,
    from :func:`cost_model`, plus the analyses)."""
    records = [r for r in (read_record(work, c) for c in cases) if r]
    c0, c1 = cost_model(records)
    rows = []
    for case in cases:
        particles, steps = case_size(case)
        done = read_record(work, case)
        snapshots = int(round(case.t_end / case.dt_out)) + 1
        predicted = steps * (c0 + c1 * particles) + snapshots * n_methods * DEFAULT_ANALYSIS_COST
        rows.append({"case": case.case_id, "particles": particles, "steps": steps, "done": bool(done),
                     "predicted_s": 0.0 if done else predicted})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------
# One case


def _record_path(work: Path, case: StudyCase) -> Path:
    return Path(work) / case.case_id / "record.json"


#: the sources whose changes change the numbers: the solver's, and those of the analysis
_SOLVER_SOURCES = ("reference_solver",)
_ANALYSIS_EXCLUDED = {"study.py", "demo.py", "progress.py", "case_flags.py", "cli.py", "report"}


def code_fingerprints() -> dict[str, str]:
    """Short hashes of the solver's and the analysis's Python sources, stored in every record, so
    that a study resumed after the code changed redoes what the change affects (the solver runs
    when the solver changed, the analyses when the estimators, readers or analytic solutions did)."""
    import hashlib

    import mpsshear
    import reference_solver

    def digest(root: Path, skip=()) -> str:
        h = hashlib.sha256()
        for path in sorted(root.rglob("*.py")):
            rel = path.relative_to(root)
            if rel.parts[0] in skip or "__pycache__" in rel.parts:
                continue
            h.update(str(rel).encode())
            h.update(path.read_bytes())
        return h.hexdigest()[:16]

    return {"solver": digest(Path(reference_solver.__file__).parent),
            "analysis": digest(Path(mpsshear.__file__).parent, _ANALYSIS_EXCLUDED)}


def read_record(work: Path, case: StudyCase, *, any_code: bool = False) -> dict | None:
    """The finished record of ``case`` under ``work``, or None; a record made by other solver or
    analysis code counts as unfinished unless ``any_code``."""
    try:
        record = json.loads(_record_path(work, case).read_text())
    except (FileNotFoundError, ValueError):
        return None
    if not (record.get("complete") and record.get("case") == asdict(case)):
        return None
    if not any_code and record.get("code") != code_fingerprints():
        return None
    return record


def available_methods(methods) -> list[str]:
    """The requested methods the estimators know (all requested when no registry is exposed)."""
    try:
        from mpsshear import estimators

        known = getattr(estimators, "METHODS", None)
    except ImportError:  # pragma: no cover
        known = None
    if not known:
        return list(methods)
    return [m for m in methods if m in known]


def _run_solver(case: StudyCase, run_dir: Path, *, resume: bool, quiet: bool) -> str | None:
    """Run the reference solver for ``case`` into ``run_dir``; None, or the message of the
    ``SolverError`` that stopped it (a blow-up keeps its snapshots, which are then analysed).

    An interrupted run is resumed; if the solver refuses to resume it (its settings changed
    since), the run is started again from scratch.
    """
    import shutil

    import reference_solver

    try:
        reference_solver.run_scene(case.flow, resolution=case.resolution, params=case.params(), t_end=case.t_end,
                                   dt_out=case.dt_out, out_dir=run_dir, resume=resume,
                                   progress=progress.enabled(True if quiet else None))
    except Exception as error:  # noqa: BLE001 - the solver's own SolverError is not an mpsshear class
        if type(error).__name__ != "SolverError":
            raise
        if resume:
            shutil.rmtree(run_dir, ignore_errors=True)
            return _run_solver(case, run_dir, resume=False, quiet=quiet)
        return str(error)
    return None


def run_case(case: StudyCase, work: Path, methods, *, quiet: bool = False) -> dict:
    """Run the solver on ``case`` (resuming its snapshots), analyse with every method, write the record."""
    import shutil

    from mpsshear import analyze
    from mpsshear.report import atomic

    folder = Path(work) / case.case_id
    run_dir = folder / "run"
    particles, steps = case_size(case)
    solver_json = folder / "solver.json"
    code = code_fingerprints()["solver"]
    try:
        solver = json.loads(solver_json.read_text())
    except (FileNotFoundError, ValueError):
        solver = None
    same = solver is not None and solver.get("case") == asdict(case) and solver.get("code") == code
    if not (same and solver.get("complete")):
        # run the solver; resume only a run this very code started (else start again from scratch)
        if not same:
            shutil.rmtree(run_dir, ignore_errors=True)
        atomic.write_json(solver_json, {"case": asdict(case), "code": code, "complete": False})
        t0 = _time.perf_counter()
        solver_error = _run_solver(case, run_dir, resume=run_dir.exists(), quiet=quiet)
        solver = {"case": asdict(case), "seconds": _time.perf_counter() - t0, "error": solver_error,
                  "code": code, "complete": True}
        atomic.write_json(solver_json, solver)
    solver_seconds, solver_error = solver["seconds"], solver["error"]
    record = {"case": asdict(case), "case_id": case.case_id, "particles": particles, "steps": steps,
              "solver_seconds": solver_seconds, "solver_error": solver_error, "methods": {}}
    for method in methods:
        try:
            result = analyze(run_dir, out=folder / method, method=method, figures=False)
        except MpsshearError as error:
            record["methods"][method] = {"error_message": str(error)}
            continue
        record["methods"][method] = method_record(result, folder / method)
    record["code"] = code_fingerprints()
    record["complete"] = True
    atomic.write_json(_record_path(work, case), record)
    return record


def method_record(result, analysis_dir: Path) -> dict:
    """What the study keeps of one analysis: per body, the time series of mean shear rate and
    stress, and at the last time the analytic value, estimate and relative error; the cost."""
    summary = pd.read_csv(analysis_dir / "summary.csv")
    errors = pd.read_csv(analysis_dir / "errors.csv") if (analysis_dir / "errors.csv").is_file() else None
    n_snap = max(1, int(result.sizes["time"]))
    viscosity = float(result.attrs.get("viscosity") or json.loads(result.attrs["case"])["fluid"]["viscosity"])
    out = {"seconds_per_snapshot": float(result.attrs.get("analysis_seconds", np.nan)) / n_snap,
           "snapshots": n_snap, "bodies": {}}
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
                last = e.iloc[-1]
                estimate, trusted = float(last["estimate"]), True
                if not np.isfinite(estimate):  # no trusted estimate: report the number the method gives, flagged
                    estimate, trusted = float(last_row["wall_shear_stress_mean_all"]), False
                exact = float(last["analytic"])
                entry.update(time_last=float(last["time"]), analytic=exact, estimate=estimate, trusted=trusted,
                             relative_error=abs(estimate - exact) / abs(exact) if exact else float("nan"),
                             analytic_series=e["analytic"].tolist(),
                             analytic_rate_series=(e["analytic"] / viscosity).tolist())
        out["bodies"][body] = entry
    return out


# ----------------------------------------------------------------------------------------------
# Tables


def study_table(records: list[dict], methods) -> pd.DataFrame:
    """The error table: one row per case and wall; per method the estimate [Pa] (the mean of the
    trusted estimates; where a method trusts none, the mean of the numbers it gives anyway), its
    relative error and ``<method>_failed``, the fraction of wall particles without a trusted estimate;
    the paper's reported error; solver and estimator wall-clock [s]."""
    rows = []
    for rec in records:
        case = StudyCase(**rec["case"])
        bound, text = paper_reported_error(case)
        bodies = list(dict.fromkeys(b for m in rec["methods"].values() for b in m.get("bodies", {})))
        for body in bodies:
            row = {"case": case.flow, "resolution": case.resolution, "parameter": f"{case.param}={case.value:g}",
                   "param_value": case.value, "wall": body, "time": np.nan, "analytic_Pa": np.nan}
            for method in methods:
                entry = rec["methods"].get(method, {}).get("bodies", {}).get(body, {})
                if "analytic" in entry:
                    row["time"], row["analytic_Pa"] = entry["time_last"], entry["analytic"]
                row[f"{method}_Pa"] = entry.get("estimate", np.nan)
                row[f"{method}_error"] = entry.get("relative_error", np.nan)
                row[f"{method}_failed"] = entry.get("n_failed_last", 0) / max(1, entry.get("n_wall_last", 1))
                row[f"{method}_s_per_snapshot"] = rec["methods"].get(method, {}).get("seconds_per_snapshot", np.nan)
            row["paper_reported_error"] = text
            row["paper_error_bound"] = bound if bound is not None else np.nan
            row["solver_s"] = rec["solver_seconds"]
            row["solver_note"] = rec.get("solver_error") or ""
            rows.append(row)
    return pd.DataFrame(rows)


def observed_orders(table: pd.DataFrame, methods) -> pd.DataFrame:
    """Observed order p of each (flow, parameter, wall, method): the least-squares slope of
    log(error) against log(resolution), error ~ resolution^-p (needs two resolutions or more)."""
    rows = []
    for (flow, param, wall), group in table.groupby(["case", "parameter", "wall"], sort=False):
        for method in methods:
            col = f"{method}_error"
            if col not in group:
                continue
            g = group[np.isfinite(group[col]) & (group[col] > 0)].sort_values("resolution")
            if g["resolution"].nunique() < 2:
                order = np.nan
            else:
                order = -float(np.polyfit(np.log(g["resolution"]), np.log(g[col]), 1)[0])
            rows.append({"case": flow, "parameter": param, "wall": wall, "method": method,
                         "resolutions": " ".join(f"{r:g}" for r in g["resolution"]), "observed_order": order})
    return pd.DataFrame(rows)


def _pct(v) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{100 * v:.2f} %"


def table_markdown(table: pd.DataFrame, methods) -> str:
    """The error table as Markdown (errors in %, estimates in Pa)."""
    from mpsshear.report.markdown import markdown_table

    cols = ["case", "resolution", "parameter", "wall", "time", "analytic_Pa"]
    for m in methods:
        cols += [f"{m}_Pa", f"{m}_error"]
    cols += [f"{m}_failed" for m in methods[:1]]
    cols += ["paper_reported_error", "solver_s"] + [f"{m}_s_per_snapshot" for m in methods[:2]]
    cols = [c for c in cols if c in table]
    fmt = {f"{m}_error": _pct for m in methods} | {f"{m}_failed": _pct for m in methods}
    return markdown_table(table[cols], fmt)


# ----------------------------------------------------------------------------------------------
# Driving it


def run_study(kind: str = "quick", *, out: str | Path | None = None, work: str | Path | None = None,
              methods=METHODS, t_end: dict | None = None, quiet: bool = False,
              cases: list[StudyCase] | None = None, jobs: int | None = None, run: bool = True) -> pd.DataFrame:
    """Run (or resume) the study and write its tables and figures; return the error table.

    ``kind`` picks the matrix (``quick``/``full``) unless ``cases`` gives one; finished cases
    (complete record in ``work``) are not run again. ``jobs > 1`` runs the cases on that many
    local dask worker processes (127.0.0.1), one case per task. ``run=False`` runs nothing and
    writes the tables and figures of the cases finished so far (``study.md`` lists the others).
    """
    from mpsshear.report import atomic, study_figures

    out = Path(out) if out is not None else DEFAULT_OUT
    work = Path(work) if work is not None else DEFAULT_WORK
    if cases is not None:
        kind = "custom"
    cases = list(cases) if cases is not None else matrix(kind, t_end=t_end)
    methods = available_methods(methods)
    the_plan = plan(cases, work, len(methods))
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    todo = the_plan[~the_plan["done"]]
    say(f"study {kind}: {len(cases)} cases ({len(cases) - len(todo)} done), methods {', '.join(methods)}; "
        f"predicted time {todo['predicted_s'].sum() / 60:.1f} min")
    for row in the_plan.itertuples(index=False):
        say(f"  {row.case:<40s} {row.particles:>7d} particles {row.steps:>7d} steps  "
            + ("done" if row.done else f"~{row.predicted_s:.0f} s"))
    records = {case.case_id: read_record(work, case, any_code=not run) for case in cases}
    todo_cases = [c for c in cases if records[c.case_id] is None] if run else []
    if jobs and jobs > 1 and len(todo_cases) > 1:
        records.update(_run_cases_dask(todo_cases, work, methods, jobs, say))
    else:
        for case in todo_cases:
            t0 = _time.perf_counter()
            # another run on the same work folder may have finished it meanwhile
            records[case.case_id] = read_record(work, case) or run_case(case, work, methods, quiet=quiet)
            say(f"[study] {case.case_id}: solver {records[case.case_id]['solver_seconds']:.1f} s, total "
                f"{_time.perf_counter() - t0:.1f} s")
    missing = [c for c in cases if records[c.case_id] is None]
    records = [records[c.case_id] for c in cases if records[c.case_id] is not None]
    table = study_table(records, methods)
    orders = observed_orders(table, methods)
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_csv(out / "study_table.csv", table)
    atomic.write_text(out / "study_table.md", table_markdown(table, methods) + "\n")
    atomic.write_csv(out / "convergence.csv", orders)
    figs = study_figures.write_all(out, table, orders, records, methods)
    current = code_fingerprints()
    stale = [r["case_id"] for r in records if r.get("code") != current]
    atomic.write_text(out / "study.md", study_markdown(kind, table, orders, figs, methods, cases, missing, stale))
    say(f"study table: {out / 'study_table.md'}")
    return table


def _run_cases_dask(cases, work, methods, jobs, say) -> dict:
    from distributed import as_completed

    from mpsshear.analysis.pipeline import dask_client

    done = {}
    with dask_client(jobs=jobs) as client:
        futures = {client.submit(run_case, c, work, methods, quiet=True, pure=False): c for c in cases}
        for future in as_completed(futures):
            case = futures[future]
            done[case.case_id] = future.result()
            say(f"[study] {case.case_id}: solver {done[case.case_id]['solver_seconds']:.1f} s")
    return done


def study_markdown(kind: str, table: pd.DataFrame, orders: pd.DataFrame, figs: list[tuple[str, str]],
                   methods, cases: list[StudyCase], missing: list[StudyCase] = (), stale=()) -> str:
    """``study.md``: how it was made, the headline numbers, the table and the figures."""
    from mpsshear.report.markdown import markdown_table

    t_ends = sorted({(c.flow, c.t_end) for c in cases})
    made = f"`mpsshear study paper --{kind}`" if kind in ("quick", "full") else "`mpsshear.study.run_study(cases=...)`"
    lines = [f"# The paper's validation matrix ({kind})", "",
             f"Made with {made}. Errors: relative error of each wall's mean wall "
             "shear stress (trusted estimates: status ok or a fallback used; where a method trusts none, the number it gives anyway, see `<method>_failed`) at the last snapshot against the analytic start-up "
             "solution at that time; " + ", ".join(f"{f} to t = {t:g} s" for f, t in t_ends) + ".", ""]
    if missing:
        lines += [f"**Not yet run: {len(missing)} of {len(cases)} cases** ({', '.join(c.case_id for c in missing)}); "
                  f"`mpsshear study paper --{kind}` runs them (finished cases are kept).", ""]
    if stale:
        which = ", ".join(stale) if len(stale) <= 6 else "their records carry the code fingerprints"
        lines += [f"**{len(stale)} of {len(cases)} cases were computed with earlier solver or analysis code** "
                  f"({which}); `mpsshear study paper --{kind}` recomputes them.", ""]
    lines += ["## Headline", ""]
    head = []
    for method in methods:
        col = f"{method}_error"
        if col in table and np.isfinite(table[col]).any():
            finest = table[table["resolution"] == table.groupby("case")["resolution"].transform("max")]
            head.append({"method": method, "median error": table[col].median(), "max error": table[col].max(),
                         "max error, finest resolution": finest[col].max()})
    if head:
        lines += [markdown_table(pd.DataFrame(head), {c: _pct for c in ("median error", "max error",
                                                                         "max error, finest resolution")}), ""]
    lines += ["## Error table", "", table_markdown(table, methods), ""]
    main = orders[orders["method"].isin(MAIN_METHODS) & np.isfinite(orders["observed_order"])]
    if len(main):
        lines += ["## Observed orders (error ~ resolution^-p)", "", markdown_table(main), ""]
    for name, caption in figs:
        lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``study`` subcommand's arguments."""
    parser.add_argument("which", choices=["paper"], help="the study to run (the source paper's matrix)")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", dest="kind", action="store_const", const="quick",
                      help="a CI-sized subset at resolutions 20 and 15 (the default)")
    size.add_argument("--full", dest="kind", action="store_const", const="full", help="the paper's whole matrix")
    parser.set_defaults(kind="quick")
    parser.add_argument("--out", metavar="DIR", help=f"tables and figures (default ./{DEFAULT_OUT})")
    parser.add_argument("--work", metavar="DIR", help=f"solver runs and per-case records, for resuming (default ./{DEFAULT_WORK})")
    parser.add_argument("--methods", metavar="M,M", help=f"estimators to compare (default {','.join(METHODS)})")
    parser.add_argument("--t-end", action="append", metavar="FLOW=T",
                        help=f"simulated time per flow, s (default {', '.join(f'{k}={v:g}' for k, v in T_END.items())})")
    parser.add_argument("--jobs", type=int, metavar="N", help="run N cases at a time on local dask workers")
    parser.add_argument("--plan", action="store_true", help="print the plan and predicted cost, run nothing")
    parser.add_argument("--tables-only", action="store_true",
                        help="run nothing: write the tables and figures of the cases finished so far")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def main(args: argparse.Namespace) -> int:
    """Run the study (or print its plan)."""
    if args.quiet:
        progress.set_quiet(True)  # for this process: a CLI run
    methods = tuple(m.strip() for m in args.methods.split(",")) if args.methods else METHODS
    t_end = parse_t_end(args.t_end)
    if args.plan:
        work = Path(args.work) if args.work else DEFAULT_WORK
        table = plan(matrix(args.kind, t_end=t_end), work, len(methods))
        print(table.to_string(index=False))
        print(f"predicted time: {table['predicted_s'].sum() / 60:.1f} min on one worker")
        return 0
    run_study(args.kind, out=args.out, work=args.work, methods=methods, quiet=args.quiet, t_end=t_end, jobs=args.jobs,
              run=not args.tables_only)
    return 0


def parse_t_end(specs) -> dict:
    """``["poiseuille=2", ...]`` -> ``{"poiseuille": 2.0}`` (the flows of the matrix only)."""
    out = {}
    for spec in specs or []:
        flow, sep, value = spec.partition("=")
        try:
            if not sep or flow not in T_END:
                raise ValueError
            out[flow] = float(value)
            if not out[flow] > 0:
                raise ValueError
        except ValueError:
            raise MpsshearError(f"command line --t-end {spec!r}: expected FLOW=T with FLOW one of "
                                f"{', '.join(T_END)} and T > 0 in seconds, e.g. poiseuille=2") from None
    return out
