"""Running the study: one case (:func:`run_case`: the reference solver, resumed where it stopped,
then every method's analysis of its snapshots and of the exact field at its particles, into the
case's record) and the whole (:func:`run_study`: the plan, the cases not yet done, one at a time or
on ``jobs`` local dask workers, then the tables, figures and ``study.md``)."""

from __future__ import annotations

import time as _time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from mpsshear import progress
from mpsshear.errors import MpsshearError
from mpsshear.study import bodies, cylinder_array, store
from mpsshear.study.cases import METHODS, StudyCase, default_method, matrix
from mpsshear.study.cost import case_size, plan, wall_time
from mpsshear.study.figures import write_cylinder_figures, write_figures
from mpsshear.study.markdown import paper_radius, study_markdown, table_markdown
from mpsshear.study.record import method_record
from mpsshear.study.tables import observed_orders, reproduction_table, study_table


DEFAULT_OUT = Path("mpsshear-out") / "study"
DEFAULT_WORK = Path("mpsshear-out") / "study-runs"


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
    code = store.code_fingerprints()["solver"]
    solver = store.solver_state(work, case)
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
    record["code"] = store.code_fingerprints()
    record["complete"] = True
    atomic.write_json(store.record_path(work, case), record)
    return record


#: the layer of the solver's near-wall velocity error: fluid within this many spacings of a wall's
#: surface, the default method's radius (the layer its fit reads) when None
VELOCITY_LAYER_SPACINGS = None


def velocity_layer_spacings() -> float:
    """Thickness of the near-wall layer [spacings] of :func:`mpsshear.study.exact.near_wall_velocity_error`:
    :data:`VELOCITY_LAYER_SPACINGS`, else the default method's ``DEFAULT_RADIUS``."""
    from mpsshear import estimators

    if VELOCITY_LAYER_SPACINGS is not None:
        return float(VELOCITY_LAYER_SPACINGS)
    return float(estimators.method_module(default_method()).DEFAULT_RADIUS)


def exact_field_analyses(run_dir: Path, methods) -> tuple[dict, dict]:
    """Every method on the exact field at the solver's particles (:func:`mpsshear.study.exact.exact_snapshot`:
    the same snapshots, positions, kinds and pressure, the velocities the analytic start-up solution's
    and the walls'), with the options the study's analyses use (the method's default radius and
    flags), and the solver's near-wall velocity error per snapshot.

    Returns ``({method: result}, velocity)``: each result is the snapshots' wall-shear results
    combined along ``time`` (the body name as ``wall_body``, as in ``shear.nc``; a method that raises
    on the exact field is left out); ``velocity[body]`` the series of
    :func:`mpsshear.study.exact.near_wall_velocity` (``time``, ``error``, ``exact_rms``, ``error_rms``,
    ``layer_spacings``) and ``velocity["net_velocity_error"]`` that of
    :func:`mpsshear.study.exact.net_velocity_error` (``time``, ``error`` [m/s]).
    """
    import warnings

    from mpsshear import io
    from mpsshear.analysis.combine import WALL_BODY, combine
    from mpsshear.analysis.pipeline import resolve
    from mpsshear.estimators import wall_shear
    from mpsshear.neighbors import fluid_spacing
    from mpsshear.study.exact import exact_snapshot, near_wall_velocity, net_velocity_error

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
    from mpsshear.report import atomic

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
    records = {case.case_id: store.read_record(work, case, any_code=not run, methods=methods) for case in cases}
    todo_cases = [c for c in cases if records[c.case_id] is None] if run else []
    if not solve:
        solver_code = store.code_fingerprints()["solver"]
        todo_cases = [c for c in todo_cases if (store.solver_state(work, c) or {}).get("complete")
                      and store.solver_state(work, c).get("code") == solver_code]
    if jobs and jobs > 1 and len(todo_cases) > 1:
        # longest predicted first: the last case to start is then a short one
        cost = dict(zip(the_plan["case"], the_plan["predicted_s"]))
        todo_cases.sort(key=lambda c: -cost[c.case_id])
        records.update(_run_cases_dask(todo_cases, work, methods, jobs, say))
    else:
        for case in todo_cases:
            t0 = _time.perf_counter()
            # another run on the same work folder may have finished it meanwhile
            records[case.case_id] = store.read_record(work, case, methods=methods) or run_case(case, work, methods, quiet=quiet)
            say(f"[study] {case.case_id}: solver {records[case.case_id]['solver_seconds']:.1f} s, total "
                f"{_time.perf_counter() - t0:.1f} s")
    missing = [c for c in cases if records[c.case_id] is None]
    records = [records[c.case_id] for c in cases if records[c.case_id] is not None]
    if not records:
        raise MpsshearError(f"study: no finished case in --work {work} to tabulate: run the study without "
                            f"--tables-only first (--plan shows what it runs)")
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
    figs = write_figures(out, table, orders, records, methods, default)
    current = store.code_fingerprints()
    stale = [r["case_id"] for r in records if r.get("code") != current]
    body_rows = _body_rows(kind, methods, out, run, say)
    cyl_rows, cyl_figs = cylinder_outputs(kind, methods, out, run, work, say)
    atomic.write_text(out / "study.md", study_markdown(kind, table, orders, figs, methods, cases, missing, stale,
                                                      reproduction, paper_radius()) + bodies.bodies_markdown(body_rows)
                      + cylinder_array.cylinder_markdown(cyl_rows, cyl_figs))
    say(f"study table: {out / 'study_table.md'}")
    return table


def _body_rows(kind: str, methods, out: Path, run: bool, say) -> pd.DataFrame | None:
    """The body-flow rows of the quick or full study (:mod:`mpsshear.study.bodies`), written to
    ``bodies_table.csv``; with ``run=False`` the table written before, if any; none for custom cases."""
    from mpsshear.report import atomic

    path = out / "bodies_table.csv"
    if not run:
        if not path.exists():
            return None
        rows = pd.read_csv(path, dtype={"refused": str})
        rows["refused"] = rows["refused"].fillna("")
        return rows
    if not bodies.body_cases(kind):
        return None
    t0 = _time.perf_counter()
    rows = bodies.body_table(kind, methods)
    atomic.write_csv(path, rows)
    say(f"[study] body flows: {len(rows)} rows, {_time.perf_counter() - t0:.1f} s")
    return rows


def cylinder_outputs(kind: str, methods, out: Path, run: bool, work: Path,
                     say=lambda *a: None) -> tuple[pd.DataFrame | None, list[tuple[str, str]]]:
    """The cylinder-array rows (:mod:`mpsshear.study.cylinder_array`) and their wall profiles, written
    to ``cylinder_array_table.csv`` and ``cylinder_array_profiles.csv`` in ``out``, the runs under
    ``work``/cylinder_array; with ``run=False`` the tables written before, if any. Then its figures,
    drawn from those two tables only (:func:`mpsshear.study.figures.write_cylinder_figures`).
    Returns (rows or None, [(figure file, caption)])."""
    from mpsshear.report import atomic

    path, profile_path = out / "cylinder_array_table.csv", out / "cylinder_array_profiles.csv"
    if not run:
        rows = pd.read_csv(path, keep_default_na=False, na_values=[""], dtype={"refused": str}) if path.exists() else None
        profiles = pd.read_csv(profile_path) if profile_path.exists() else None
    else:
        if not cylinder_array.cylinder_cases(kind):
            return None, []
        t0 = _time.perf_counter()
        collected = []
        rows = cylinder_array.cylinder_table(kind, methods, work=Path(work) / "cylinder_array", profiles=collected)
        profiles = cylinder_array.profiles_frame(collected)
        out.mkdir(parents=True, exist_ok=True)
        atomic.write_csv(path, rows)
        atomic.write_csv(profile_path, profiles)
        say(f"[study] cylinder array: {len(rows)} rows, {_time.perf_counter() - t0:.1f} s")
    if rows is None:
        return None, []
    rows["refused"] = rows["refused"].fillna("").astype(str)
    return rows, write_cylinder_figures(out, rows, profiles, methods, default_method())


def cylinder_section(kind: str, out: Path, work: Path, methods, *, run: bool = True, quiet: bool = False) -> Path:
    """Only the cylinder-array rows (:func:`cylinder_outputs`) and their section of ``out``/study.md
    (replaced in place, the rest of the file kept; the section alone when there is none). MpsshearError
    when ``run`` is False and ``out`` holds no ``cylinder_array_table.csv``."""
    from mpsshear.report import atomic

    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    rows, figs = cylinder_outputs(kind, methods, out, run, work, say)
    if rows is None:
        raise MpsshearError(f"study --cylinder-only: no cylinder-array rows in --out {out} "
                            f"(no cylinder_array_table.csv{'' if run else '; run without --tables-only first'})")
    path = out / "study.md"
    text = path.read_text() if path.exists() else ""
    atomic.write_text(path, cylinder_array.splice_section(text, cylinder_array.cylinder_markdown(rows, figs)))
    say(f"study: {path} (cylinder-array section)")
    return path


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
