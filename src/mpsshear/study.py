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
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mpsshear import progress
from mpsshear.errors import MpsshearError

DEFAULT_OUT = Path("mpsshear-out") / "study"
DEFAULT_WORK = Path("mpsshear-out") / "study-runs"

#: the paper's matrix (PHYSICS.md section 4)
PAPER_POISEUILLE_RESOLUTIONS = (20, 40, 100)
PAPER_ACCELS = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)  # m s-2
PAPER_TC_RESOLUTIONS = (15, 37.5, 40)
PAPER_OMEGAS = (5.0, 10.0, 20.0, 50.0)  # rad s-1

#: the estimators compared: the paper's, ours (the default) and the cheap others
METHODS = ("paper", "quadratic", "compatible", "linear", "weighted", "lsq2d", "wall_force")
MAIN_METHODS = ("paper", "quadratic", "compatible")


def default_method() -> str:
    """The estimators' default method (``mpsshear analyze`` without ``--method``): "our default"."""
    from mpsshear import estimators

    return estimators.DEFAULT_METHOD

#: simulated time [s] and output interval [s] per flow
T_END = {"poiseuille": 1.0, "taylor_couette": 0.5}
DT_OUT = {"poiseuille": 0.1, "taylor_couette": 0.05}

#: the paper's Fig. 6: wall shear rate against time, Poiseuille a = 0.5 and 5 m s-2, run on to late
#: times (its time axis is lost with the figure; 8 s is 2.2 of the slowest decay time H^2/(pi^2 nu)
#: = 3.6 s, the wall shear within 11 % of steady); the late average is over t >= LATE_FRACTION t_end
FIG6_ACCELS = (0.5, 5.0)
#: (resolution, a) of the Fig. 6 cases in the full study: resolution 100 at a = 5 to 8 s is left
#: out, about 2.6e5 steps of 735 particles (4 ms per step measured on the shared machine: 17 min
#: of CPU, about an hour of wall time under this session's load)
FIG6_FULL = ((20, 0.5), (40, 0.5), (100, 0.5), (20, 5.0), (40, 5.0))
FIG6_T_END = 8.0
FIG6_DT_OUT = 0.2
LATE_FRACTION = 0.5

#: the reference solver's schemes the study runs (``scheme=paper``: the paper's boundary treatment)
SCHEMES = ("default", "paper")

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
    scheme: str = "default"  # the reference solver's --param scheme=

    @property
    def case_id(self) -> str:
        res = f"{self.resolution:g}".replace(".", "p")
        val = f"{self.value:g}".replace(".", "p")
        out = f"{self.flow}_r{res}_{self.param}{val}"
        if self.t_end != T_END.get(self.flow):
            out += f"_t{self.t_end:g}".replace(".", "p")
        return out + ("" if self.scheme == "default" else f"_{self.scheme}")

    def params(self) -> dict:
        return {self.param: float(self.value), **({} if self.scheme == "default" else {"scheme": self.scheme})}


def paper_reported_error(case: StudyCase) -> tuple[float | None, str]:
    """The paper's reported error for this case: (number or bound, text), (None, "") where unknown."""
    if case.flow == "poiseuille" and case.resolution == 100:
        return (0.128, "12.8 %") if case.value == 10.0 else (0.05, "< 5 %")
    return None, ""


def matrix(kind: str = "full", *, t_end: dict | None = None) -> list[StudyCase]:
    """The study's cases: ``"full"`` is the paper's matrix (Poiseuille with both solver schemes),
    plus the paper's Fig. 6 cases to t = 8 s (:data:`FIG6_FULL`); ``"quick"`` a
    CI-sized subset at resolutions 20 (Poiseuille a = 0.5 and 5, both schemes; Fig. 6 cases) and
    15 (Taylor-Couette, omega = 5 and 20)."""
    t_end = {**T_END, **(t_end or {})}
    if kind == "full":
        pois = [(r, a) for r in PAPER_POISEUILLE_RESOLUTIONS for a in PAPER_ACCELS]
        tc = [(r, w) for r in PAPER_TC_RESOLUTIONS for w in PAPER_OMEGAS]
        fig6 = FIG6_FULL
    elif kind == "quick":
        pois = [(20, 0.5), (20, 5.0)]
        tc = [(15, 5.0), (15, 20.0)]
        fig6 = [(20, a) for a in FIG6_ACCELS]
    else:
        raise MpsshearError(f"study matrix {kind!r} is unknown; use quick or full")
    cases = [StudyCase("poiseuille", float(r), "accel", float(a), t_end["poiseuille"], DT_OUT["poiseuille"], scheme)
             for scheme in SCHEMES for r, a in pois]
    cases += [StudyCase("taylor_couette", float(r), "omega", float(w), t_end["taylor_couette"], DT_OUT["taylor_couette"])
              for r, w in tc]
    cases += [StudyCase("poiseuille", float(r), "accel", float(a), FIG6_T_END, FIG6_DT_OUT) for r, a in fig6]
    return cases


# ----------------------------------------------------------------------------------------------
# The plan: particle counts, steps, predicted cost


def case_size(case: StudyCase) -> tuple[int, int]:
    """(particles, time steps) of a case: the reference solver's own estimate
    (:func:`reference_solver.feasibility.estimate`, its layout and time-step rules at the scene's
    speed scale)."""
    from reference_solver import feasibility
    from reference_solver.run import split_params

    scene_p, scheme = split_params(case.flow, case.params())
    est = feasibility.estimate(case.flow, case.resolution, scene_p, scheme, case.t_end, case.dt_out)
    return est.particles, est.steps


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


def plan(cases: list[StudyCase], work: Path, methods=METHODS, solve: bool = True) -> pd.DataFrame:
    """The plan table: case, particles, steps, done (record complete) and predicted seconds (solver,
    from :func:`cost_model`, unless its run is already made by this solver code, plus the analyses;
    with ``solve=False`` a case without a finished run is predicted 0: it is not run)."""
    records = [r for r in (read_record(work, c, any_code=True) for c in cases) if r]
    c0, c1 = cost_model(records)
    solver_code = code_fingerprints()["solver"]
    rows = []
    for case in cases:
        particles, steps = case_size(case)
        done = read_record(work, case, methods=methods)
        snapshots = int(round(case.t_end / case.dt_out)) + 1
        ran = _solver_state(work, case)
        solver_done = ran is not None and ran.get("complete") and ran.get("code") == solver_code
        predicted = (0.0 if solver_done else steps * (c0 + c1 * particles)) + snapshots * len(methods) * DEFAULT_ANALYSIS_COST
        if not (solve or solver_done):
            predicted = 0.0
        rows.append({"case": case.case_id, "particles": particles, "steps": steps, "done": bool(done),
                     "predicted_s": 0.0 if done else predicted})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------
# One case


def _record_path(work: Path, case: StudyCase) -> Path:
    return Path(work) / case.case_id / "record.json"


#: the sources whose changes change the numbers: the solver's, and those of the analysis
_SOLVER_SOURCES = ("reference_solver",)
#: sources that cannot change a run's numbers: the command line and the cost check run before it
_SOLVER_EXCLUDED = {"cli.py", "__main__.py", "feasibility.py"}
_ANALYSIS_EXCLUDED = {"study.py", "demo.py", "progress.py", "case_flags.py", "cli.py", "report"}
#: per-particle errors count at snapshots whose reference is at least this fraction of its largest magnitude
REFERENCE_FLOOR = 0.1
#: the version of what :func:`method_record` keeps: records of another version are redone
RECORD_VERSION = 3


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

    return {"solver": digest(Path(reference_solver.__file__).parent, _SOLVER_EXCLUDED),
            "analysis": digest(Path(mpsshear.__file__).parent, _ANALYSIS_EXCLUDED),
            "record": str(RECORD_VERSION)}


def read_record(work: Path, case: StudyCase, *, any_code: bool = False, methods=()) -> dict | None:
    """The finished record of ``case`` under ``work``, or None; a record made by other solver or
    analysis code, or without one of ``methods``, counts as unfinished unless ``any_code``."""
    try:
        record = json.loads(_record_path(work, case).read_text())
    except (FileNotFoundError, ValueError):
        return None
    if not (record.get("complete") and record.get("case") == asdict(case)):
        return None
    if not any_code and not set(methods) <= set(record.get("methods", {})):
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


def _solver_state(work: Path, case: StudyCase) -> dict | None:
    """``<work>/<case>/solver.json`` (case, solver code, seconds, complete) when it is this case's, else None."""
    try:
        state = json.loads((Path(work) / case.case_id / "solver.json").read_text())
    except (FileNotFoundError, ValueError):
        return None
    return state if state.get("case") == asdict(case) else None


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
    solver = _solver_state(work, case)
    same = solver is not None and solver.get("code") == code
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


def _particle_errors(result, body: str, times: np.ndarray, reference: np.ndarray, late_from: float = 0.0) -> dict:
    """Largest relative error of the per-particle estimates of ``body`` against ``reference``
    (T,) [Pa] at ``times`` [s]: among status ``ok`` and among trusted (soft-flagged) estimates,
    and how many ``ok`` ones are more than 50 % off; ``late_max``: the largest ``ok`` error at
    t >= ``late_from`` [s]. Counted are the snapshots whose reference is
    at least REFERENCE_FLOOR of its largest magnitude in the run (a relative error against a
    wall the start-up has not reached yet, e.g. the outer cylinder at t = 0.05 s, measures nothing)."""
    from mpsshear.estimators.status import FAILED, OK

    tau = result["wall_shear_stress"].values
    status = result["status"].values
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
    rel = np.where(usable[:, None] & mine & np.isfinite(tau), rel, np.nan)
    ok = np.where(status == OK, rel, np.nan)
    trusted = np.where(status < FAILED, rel, np.nan)

    def largest(a):
        return float(np.nanmax(a)) if np.isfinite(a).any() else float("nan")

    worst_time = (float(result["time"].values[np.nanargmax(np.nanmax(np.where(np.isfinite(ok), ok, -1.0), axis=1))])
                  if np.isfinite(ok).any() else float("nan"))
    late = result["time"].values >= late_from - 1e-9
    return {"max": largest(ok), "trusted_max": largest(trusted), "over_half": int(np.sum(ok > 0.5)),
            "ok_count": int(np.isfinite(ok).sum()), "max_time": worst_time, "late_max": largest(ok[late])}


def method_record(result, analysis_dir: Path) -> dict:
    """What the study keeps of one analysis, per body: the time series of the mean shear rate and
    stress, of the estimate (mean of the trusted estimates; where a method trusts none, the mean
    of the numbers it gives anyway, marked untrusted) and of two references, the analytic wall
    shear stress (rate of strain) and :func:`lab_frame_slope` (du/dr); at the last time the
    estimate and its errors against both; the largest per-particle errors of ``ok`` and trusted
    estimates over every snapshot (:func:`_particle_errors`); the cost."""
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
        out["bodies"][body] = entry
    return out


# ----------------------------------------------------------------------------------------------
# Tables


def _late_mean(entry: dict, key: str, t_end: float) -> float:
    """Mean of the series ``entry[key]`` over the snapshots at t >= LATE_FRACTION t_end (NaN if none)."""
    times = np.asarray(entry.get("error_time", []), float)
    values = np.asarray(entry.get(key, []), float)
    late = values[(times >= LATE_FRACTION * t_end - 1e-9) & np.isfinite(values)] if len(values) == len(times) else []
    return float(np.mean(late)) if len(late) else float("nan")


def study_table(records: list[dict], methods) -> pd.DataFrame:
    """The error table: one row per case (flow, resolution, parameter, solver ``scheme``,
    ``t_end``) and wall. Per method: the estimate [Pa] at the last snapshot (the mean of the
    trusted estimates; where a method trusts none, the mean of the numbers it gives anyway), its
    relative error against the analytic wall shear stress (``_error``; ``_error_late``: the mean
    over the snapshots at t >= LATE_FRACTION t_end) and against the lab-frame slope du/dn
    (``_error_dudr``, ``_error_dudr_late``; equal to the former on plane walls, see
    :func:`lab_frame_slope`), ``_failed`` (the fraction of wall particles without a trusted
    estimate), ``_ok_max_error`` / ``_trusted_max_error`` (the largest per-particle error of an
    ``ok`` / trusted estimate over every snapshot) and ``_ok_over_half`` (how many ``ok`` estimates
    are more than 50 % off); the paper's reported error; solver and estimator wall-clock [s]."""
    rows = []
    for rec in records:
        case = StudyCase(**rec["case"])
        bound, text = paper_reported_error(case)
        bodies = list(dict.fromkeys(b for m in rec["methods"].values() for b in m.get("bodies", {})))
        for body in bodies:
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


def table_markdown(table: pd.DataFrame, methods) -> str:
    """The error table as Markdown (errors in %, estimates in Pa): the last snapshot's error of
    every method, the late mean of the first two."""
    from mpsshear.report.markdown import markdown_table

    cols = ["case", "resolution", "parameter", "scheme", "t_end", "wall", "time", "analytic_Pa"]
    for m in methods:
        cols += [f"{m}_Pa", f"{m}_error"]
    cols += [f"{m}_error_late" for m in methods[:2]]
    cols += [f"{m}_failed" for m in methods[:1]]
    cols += ["paper_reported_error", "solver_s"] + [f"{m}_s_per_snapshot" for m in methods[:2]]
    cols = [c for c in cols if c in table]
    fmt = {c: _pct for c in cols if c.endswith(("_error", "_error_late", "_failed"))}
    return markdown_table(table[cols], fmt)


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
        for row in finest.sort_values(["param_value", "wall"]).itertuples(index=False):
            r = row._asdict()
            to_slope, to_strain = r.get("paper_error_dudr", np.nan), r.get("paper_error", np.nan)
            note = ""
            if np.isfinite(to_slope) and np.isfinite(to_strain) and r["wall"] == "inner":
                note = "closer to du/dr than to the wall stress" if to_slope < to_strain else "closer to the wall stress than to du/dr"
            rows.append({
                "flow": "taylor_couette", "case": f"Taylor-Couette res {r['resolution']:g}, {r['parameter']}, {r['wall']}",
                "paper reported": _tc_reported(r["param_value"]),
                "paper vs du/dr, t = 0.5 s": to_slope, "paper vs wall stress, t = 0.5 s": to_strain,
                f"{default} vs wall stress, t = 0.5 s": r.get(f"{default}_error", np.nan), "note": note})
    return pd.DataFrame(rows)


def _tc_reported(omega: float) -> str:
    """What the paper says about Taylor-Couette (no numbers): good at the lowest, worse at the highest omega."""
    if omega <= min(PAPER_OMEGAS):
        return "good agreement (low omega)"
    if omega >= max(PAPER_OMEGAS):
        return "larger error (high omega), mostly inner"
    return "not stated"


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
        row["solver_s"] = float(group["solver_s"].iloc[0])
        rows.append(row)
    frame = pd.DataFrame(rows)
    return markdown_table(frame, {c: _pct for c in frame.columns if c.endswith(("last", "late mean"))})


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
                     "largest ok error, Fig. 6 runs": top(late_runs, f"{m}_ok_max_error")})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------
# Driving it


def run_study(kind: str = "quick", *, out: str | Path | None = None, work: str | Path | None = None,
              methods=METHODS, t_end: dict | None = None, quiet: bool = False,
              cases: list[StudyCase] | None = None, jobs: int | None = None, run: bool = True,
              solve: bool = True) -> pd.DataFrame:
    """Run (or resume) the study and write its tables and figures; return the error table.

    ``kind`` picks the matrix (``quick``/``full``) unless ``cases`` gives one; finished cases
    (complete record in ``work``) are not run again. ``jobs > 1`` runs the cases on that many
    local dask worker processes (127.0.0.1), one case per task. ``run=False`` runs nothing and
    writes the tables and figures of the cases finished so far (``study.md`` lists the others);
    ``solve=False`` runs no solver: it analyses only the cases whose solver run this solver code
    has finished (the others are listed as not yet run).
    """
    from mpsshear.report import atomic, study_figures

    out = Path(out) if out is not None else DEFAULT_OUT
    work = Path(work) if work is not None else DEFAULT_WORK
    if cases is not None:
        kind = "custom"
    cases = list(cases) if cases is not None else matrix(kind, t_end=t_end)
    methods = available_methods(methods)
    the_plan = plan(cases, work, methods, solve)
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    todo = the_plan[~the_plan["done"]]
    say(f"study {kind}: {len(cases)} cases ({len(cases) - len(todo)} done), methods {', '.join(methods)}; "
        f"predicted time {todo['predicted_s'].sum() / 60:.1f} min")
    for row in the_plan.itertuples(index=False):
        say(f"  {row.case:<40s} {row.particles:>7d} particles {row.steps:>7d} steps  "
            + ("done" if row.done else f"~{row.predicted_s:.0f} s"))
    records = {case.case_id: read_record(work, case, any_code=not run, methods=methods) for case in cases}
    todo_cases = [c for c in cases if records[c.case_id] is None] if run else []
    if not solve:
        solver_code = code_fingerprints()["solver"]
        todo_cases = [c for c in todo_cases if (_solver_state(work, c) or {}).get("complete")
                      and _solver_state(work, c).get("code") == solver_code]
    if jobs and jobs > 1 and len(todo_cases) > 1:
        records.update(_run_cases_dask(todo_cases, work, methods, jobs, say))
    else:
        for case in todo_cases:
            t0 = _time.perf_counter()
            # another run on the same work folder may have finished it meanwhile
            records[case.case_id] = read_record(work, case, methods=methods) or run_case(case, work, methods, quiet=quiet)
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
    default = default_method()
    reproduction = reproduction_table(table, default) if default in methods and "paper" in methods else None
    if reproduction is not None:
        atomic.write_csv(out / "reproduction.csv", reproduction)
    figs = study_figures.write_all(out, table, orders, records, methods, main=main_matrix(table), default=default,
                                   late_t_end=FIG6_T_END)
    current = code_fingerprints()
    stale = [r["case_id"] for r in records if r.get("code") != current]
    atomic.write_text(out / "study.md", study_markdown(kind, table, orders, figs, methods, cases, missing, stale,
                                                      reproduction, _paper_radius()))
    say(f"study table: {out / 'study_table.md'}")
    return table


def _paper_radius() -> str:
    """The ``paper`` method's default radius as the estimators state it, for the text."""
    from mpsshear import estimators

    module = estimators.method_module("paper")
    value = getattr(module, "DEFAULT_RADIUS", None) or getattr(module, "DEFAULT_RADIUS_SPACINGS", None)
    return f"{value:g} l0" if isinstance(value, (int, float)) else "its estimator's default"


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
                (f"The paper's Fig. 6 cases to late times (t = {FIG6_T_END:g} s; mean of both walls)", late_markdown(table, methods[:3]))]
    for title, body in sections:
        if body:
            lines += [f"## {title}", "", body, ""]
    check = ok_check(table, methods)
    if len(check):
        lines += ["## Per-particle check: no `ok` estimate more than 50 % off", "",
                  "The largest relative error of one wall particle's estimate with status `ok` against the analytic "
                  "wall stress, over the paper's matrix (both solver schemes, every wall), at every snapshot after the "
                  f"start whose analytic value is at least {REFERENCE_FLOOR:g} of the wall's largest, and at the late "
                  "ones only; beside it the largest error of any trusted (soft-flagged) estimate, and of `ok` estimates "
                  "in the Fig. 6 runs to late times (where the solver's own error, issue 12, is measured too).", "",
                  markdown_table(check, {c: _pct for c in check.columns if c.startswith("largest")}), ""]
    lines += ["## Error table", "", table_markdown(table, methods), ""]
    shown = orders[orders["method"].isin(MAIN_METHODS) & np.isfinite(orders["observed_order"])]
    if len(shown):
        lines += ["## Observed orders (error ~ resolution^-p)", "", markdown_table(shown), ""]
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
    parser.add_argument("--analyses-only", action="store_true",
                        help="run no solver: analyse the cases whose solver runs are finished, list the others")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def main(args: argparse.Namespace) -> int:
    """Run the study (or print its plan)."""
    if args.quiet:
        progress.set_quiet(True)  # for this process: a CLI run
    methods = tuple(m.strip() for m in args.methods.split(",")) if args.methods else METHODS
    t_end = parse_t_end(args.t_end)
    if args.plan:
        work = Path(args.work) if args.work else DEFAULT_WORK
        table = plan(matrix(args.kind, t_end=t_end), work, available_methods(methods))
        print(table.to_string(index=False))
        print(f"predicted time: {table['predicted_s'].sum() / 60:.1f} min on one worker")
        return 0
    run_study(args.kind, out=args.out, work=args.work, methods=methods, quiet=args.quiet, t_end=t_end, jobs=args.jobs,
              run=not args.tables_only, solve=not args.analyses_only)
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
