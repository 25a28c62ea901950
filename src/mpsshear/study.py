"""``mpsshear study paper``: the source paper's validation matrix, end to end (PHYSICS.md section 4).

For every case of the matrix (Poiseuille: resolution H/l0 x body force a; Taylor-Couette:
resolution (R2-R1)/l0 x inner angular velocity omega) the reference solver runs from rest to
``t_end``; every snapshot is analysed with the paper's estimator and ours (and, cheaply, the
others); the error of each wall's mean shear stress at the last snapshot against the analytic
start-up solution at that time goes into the error table, next to the paper's reported error
where known and the wall-clock costs. Every method also runs on the exact field at the solver's
particles (:mod:`mpsshear.study_exact`): its error there is the estimator's own, the rest of the
total the solver's share, beside the solver's own near-wall velocity error (issue 10).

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
from mpsshear.analysis.command import worker_count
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

#: simulated time [s] and output interval [s] per flow; Taylor-Couette to the paper's Fig. 9 (its
#: velocity profiles; the time axis is lost with the figure): 1.2 s is 2.3 of the slowest decay
#: time (R2 - R1)^2 / (pi^2 nu) = 0.51 s, as Fig. 6's 8 s is of the channel's
T_END = {"poiseuille": 1.0, "taylor_couette": 1.2}
DT_OUT = {"poiseuille": 0.1, "taylor_couette": 0.05}

#: the paper's Fig. 6: wall shear rate against time, Poiseuille a = 0.5 and 5 m s-2, run on to late
#: times (its time axis is lost with the figure; 8 s is 2.2 of the slowest decay time H^2/(pi^2 nu)
#: = 3.6 s, the wall shear within 11 % of steady); the late average is over t >= LATE_FRACTION t_end
FIG6_ACCELS = (0.5, 5.0)
#: (resolution, a) of the Fig. 6 cases in the full study: the paper's two accelerations at all three
#: resolutions (resolution 100 at a = 5 to 8 s is the costliest run of the study, about 4.5e5 steps)
FIG6_FULL = ((20, 0.5), (40, 0.5), (100, 0.5), (20, 5.0), (40, 5.0), (100, 5.0))
FIG6_T_END = 8.0
FIG6_DT_OUT = 0.2
LATE_FRACTION = 0.5

#: the reference solver's schemes the study runs (``scheme=paper``: the paper's boundary treatment)
SCHEMES = ("default", "paper")

#: the solver's cost per step, c0 + c1 * particles [s], before any record is made (then refitted to
#: the records, :func:`cost_model`): the least-squares fit through zero to the quick study's 8 runs on
#: this 2-core machine (24 Dec 2026, the remeshing default scheme, 2 jobs; 175 and 2200 particles,
#: 250-89236 steps, 0.25-120 s); per case the fit is within -14 % / +89 % (the 2 s runs), 0 % on the
#: longest. (Before the remeshing default: 5.65e-6; the first guess before that, 3e-3 + 2e-5 n, was
#: 4-7x the solver's measured cost.)
DEFAULT_STEP_COST = 0.0
DEFAULT_COST_PER_PARTICLE_STEP = 7.7e-6
#: one ``analyze`` call of a case's run: ANALYSIS_CALL_COST + snapshots * (ANALYSIS_SNAPSHOT_COST +
#: ANALYSIS_PARTICLE_COST * particles) [s], per method; the case's exact-field analyses included.
#: Measured on the same quick study (``--analyses-only``, 7 methods): 1.7-2.4 s a case of 11 snapshots
#: of 175 particles, 5.1-5.3 s of 41 snapshots, 3.1-3.2 s of 11 snapshots of 2200 particles
#: (re-measured on 24 Dec with Taylor-Couette to 1.2 s: 2.4-2.55 s, 6.0-7.1 s, and 8.7-8.9 s of 25
#: snapshots of 2200 particles; tests/test_study.py holds the figures the plan is checked against).
ANALYSIS_CALL_COST = 0.084
ANALYSIS_SNAPSHOT_COST = 0.0145
ANALYSIS_PARTICLE_COST = 8.5e-6
#: the study's own cost beyond its cases [s]: start, tables and figures (measured 2.7 s on the quick
#: study's records), and the dask workers' start and hand-over when it runs ``jobs`` > 1 (the quick
#: study took 93.7 s with 2 jobs: its longest case 85.6 s, solver and analyses, + 2.7 s, + 5.4 s;
#: with the remeshing default, 135 s against a longest case of 127 s)
STUDY_FIXED_COST = 3.0
DASK_START_COST = 5.0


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
        predicted = (0.0 if solver_done else steps * (c0 + c1 * particles)) + analysis_cost(snapshots, particles, len(methods))
        if not (solve or solver_done):
            predicted = 0.0
        rows.append({"case": case.case_id, "particles": particles, "steps": steps, "done": bool(done),
                     "predicted_s": 0.0 if done else predicted})
    return pd.DataFrame(rows)


def analysis_cost(snapshots: int, particles: int, methods: int) -> float:
    """Predicted seconds of a case's analyses: ``methods`` ``analyze`` calls over ``snapshots``
    snapshots of ``particles`` particles (see :data:`ANALYSIS_CALL_COST`)."""
    return methods * (ANALYSIS_CALL_COST + snapshots * (ANALYSIS_SNAPSHOT_COST + ANALYSIS_PARTICLE_COST * particles))


def wall_time(predicted_s, jobs: int | None = None) -> float:
    """Predicted wall-clock seconds of running cases of ``predicted_s`` seconds each on ``jobs``
    workers: longest first, each to the worker free first (as :func:`run_study` hands them out),
    plus :data:`STUDY_FIXED_COST` (and :data:`DASK_START_COST` with more than one job)."""
    costs = sorted((float(c) for c in predicted_s if c > 0), reverse=True)
    if not costs:
        return 0.0
    jobs = max(1, int(jobs or 1))
    if jobs == 1 or len(costs) == 1:
        return sum(costs) + STUDY_FIXED_COST
    workers = [0.0] * jobs
    for cost in costs:
        workers[workers.index(min(workers))] += cost
    return max(workers) + STUDY_FIXED_COST + DASK_START_COST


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
RECORD_VERSION = 5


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
    results = {}
    for method in methods:
        try:
            results[method] = analyze(run_dir, out=folder / method, method=method, figures=False)
        except MpsshearError as error:
            record["methods"][method] = {"error_message": str(error)}
    exact, velocity_error = exact_field_analyses(run_dir, list(results))
    for method, result in results.items():
        record["methods"][method] = method_record(result, folder / method, exact.get(method))
    record["near_wall_velocity_error"] = velocity_error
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


#: the layer of the solver's near-wall velocity error: fluid within this many spacings of a wall's
#: surface, the default method's radius (the layer its fit reads) when None
VELOCITY_LAYER_SPACINGS = None


def velocity_layer_spacings() -> float:
    """Thickness of the near-wall layer [spacings] of :func:`mpsshear.study_exact.near_wall_velocity_error`:
    :data:`VELOCITY_LAYER_SPACINGS`, else the default method's ``DEFAULT_RADIUS``."""
    from mpsshear import estimators

    if VELOCITY_LAYER_SPACINGS is not None:
        return float(VELOCITY_LAYER_SPACINGS)
    return float(estimators.method_module(default_method()).DEFAULT_RADIUS)


def exact_field_analyses(run_dir: Path, methods) -> tuple[dict, dict]:
    """Every method on the exact field at the solver's particles (:func:`mpsshear.study_exact.exact_snapshot`:
    the same snapshots, positions, kinds and pressure, the velocities the analytic start-up solution's
    and the walls'), with the options the study's analyses use (the method's default radius and
    flags), and the solver's near-wall velocity error per snapshot.

    Returns ``({method: result}, velocity)``: each result is the snapshots' wall-shear results
    combined along ``time`` (the body name as ``wall_body``, as in ``shear.nc``; a method that raises
    on the exact field is left out); ``velocity[body]`` the series of
    :func:`mpsshear.study_exact.near_wall_velocity` (``time``, ``error``, ``exact_rms``, ``error_rms``,
    ``layer_spacings``) and ``velocity["net_velocity_error"]`` that of
    :func:`mpsshear.study_exact.net_velocity_error` (``time``, ``error`` [m/s]).
    """
    import warnings

    from mpsshear import io
    from mpsshear.analysis.combine import WALL_BODY, combine
    from mpsshear.analysis.pipeline import resolve
    from mpsshear.estimators import wall_shear
    from mpsshear.neighbors import fluid_spacing
    from mpsshear.study_exact import exact_snapshot, near_wall_velocity, net_velocity_error

    refs, case, _ = resolve(Path(run_dir))
    per_method = {m: [] for m in methods}
    velocity, times, seen, drift = {}, [], set(), []
    layer = velocity_layer_spacings()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the analyses of the solver's field have reported them
        for ref in refs:
            try:
                ds = io.read_snapshot(ref)
            except (MpsshearError, OSError, ValueError, KeyError):
                continue  # skipped by the analyses as well
            t = float(ds["time"].values[0])
            if t in seen:
                continue
            seen.add(t)
            spacing = float(case.get("spacing") or fluid_spacing(ds))
            times.append(t)
            for body, values in near_wall_velocity(ds, case, layer * spacing).items():
                velocity.setdefault(body, []).append(values)
            drift.append(net_velocity_error(ds, case))
            exact = exact_snapshot(ds, case)
            for method in list(per_method):
                try:
                    per_method[method].append(wall_shear(exact, case=case, method=method).load())
                except MpsshearError:
                    per_method.pop(method)
    out = {}
    for method, parts in per_method.items():
        if parts:
            combined = combine(parts)
            out[method] = combined.rename_vars({"body": WALL_BODY}) if "body" in combined.variables else combined
    order = np.argsort(times, kind="stable")
    velocity_error = {body: {"time": [times[k] for k in order], "layer_spacings": layer,
                             **{key: [values[k][key] for k in order] for key in ("error", "exact_rms", "error_rms")}}
                      for body, values in velocity.items()}
    velocity_error["net_velocity_error"] = {"time": [times[k] for k in order], "error": [drift[k] for k in order]}
    return out, velocity_error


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
    (:func:`exact_field_analyses`) per snapshot, its relative error against ``exact`` (T,) [Pa]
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
    method on the exact field at the same particles, :func:`exact_field_analyses`), the estimator's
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


# ----------------------------------------------------------------------------------------------
# Tables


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
    :func:`lab_frame_slope`), ``_failed`` (the fraction of wall particles without a trusted
    estimate), ``_ok_max_error`` / ``_trusted_max_error`` (the largest per-particle error of an
    ``ok`` / trusted estimate over every snapshot) and ``_ok_over_half`` (how many ``ok`` estimates
    are more than 50 % off); the paper's reported error; solver and estimator wall-clock [s].

    Estimator and solver apart (records with the exact-field analyses, :func:`exact_field_analyses`):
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
    near-wall velocity error (:func:`mpsshear.study_exact.near_wall_velocity_error`, within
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


def exact_field_summary(check: pd.DataFrame) -> str:
    """One paragraph from :func:`ok_check`: which methods keep every ``ok`` estimate within 50 % on the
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
        f"predicted time {wall_time(todo['predicted_s'], jobs if run else 1) / 60:.1f} min"
        + (f" with {jobs} jobs" if run and jobs and jobs > 1 else ""))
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
        # longest predicted first: the last case to start is then a short one
        cost = dict(zip(the_plan["case"], the_plan["predicted_s"]))
        todo_cases.sort(key=lambda c: -cost[c.case_id])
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
    parser.add_argument("--jobs", type=worker_count, metavar="N", help="run N cases at a time on local dask workers")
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
    if args.methods:
        from mpsshear.analysis.command import check_methods

        check_methods("--methods", list(methods))
    t_end = parse_t_end(args.t_end)
    if args.plan:
        work = Path(args.work) if args.work else DEFAULT_WORK
        table = plan(matrix(args.kind, t_end=t_end), work, available_methods(methods))
        print(table.to_string(index=False))
        print(f"predicted time: {wall_time(table['predicted_s'], 1) / 60:.1f} min on one worker"
              + (f", {wall_time(table['predicted_s'], args.jobs) / 60:.1f} min with {args.jobs} jobs"
                 if args.jobs and args.jobs > 1 else ""))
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
