"""The study's plan and its cost model: particles and steps per case (the reference solver's own
estimate), the solver's cost per step fitted to the records made so far, the analyses' cost, and
the wall time of the whole on ``jobs`` workers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mpsshear.study import store
from mpsshear.study.cases import METHODS, StudyCase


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
    records = [r for r in (store.read_record(work, c, any_code=True) for c in cases) if r]
    c0, c1 = cost_model(records)
    solver_code = store.code_fingerprints()["solver"]
    rows = []
    for case in cases:
        particles, steps = case_size(case)
        done = store.read_record(work, case, methods=methods)
        snapshots = int(round(case.t_end / case.dt_out)) + 1
        ran = store.solver_state(work, case)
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
    workers: longest first, each to the worker free first (as :func:`mpsshear.study.runs.run_study` hands them out),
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
