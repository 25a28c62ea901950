"""``mpsshear demo``: the embedded default, end to end in a few minutes on 2 cores.

Runs two small reference-solver cases (plane Poiseuille at resolution 20, Taylor-Couette at
resolution 15), analyses both with the default estimator, writes one report per case and a
top report linking them, and prints where the report is. Output folder: ``--out`` (default
``./mpsshear-out/demo``): ``runs/<case>/`` holds the snapshots, ``<case>/`` each analysis
(see :mod:`mpsshear.analysis`), ``report.md`` the overview. A re-run replaces the outputs
cleanly (the solver runs are redone; nothing stale is kept).
"""

from __future__ import annotations

import argparse
import shutil
import time as _time
from pathlib import Path

import pandas as pd

from mpsshear import progress

DEFAULT_OUT = Path("mpsshear-out") / "demo"

#: the demo's cases: name -> (scene, resolution, params, t_end [s], dt_out [s])
DEMO_CASES = {
    "poiseuille": ("poiseuille", 20, {"accel": 0.5}, 4.0, 0.25),
    "taylor_couette": ("taylor_couette", 15, {"omega": 5.0}, 1.0, 0.1),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``demo`` subcommand's arguments."""
    parser.add_argument("--out", metavar="DIR", help=f"output folder (default ./{DEFAULT_OUT})")
    parser.add_argument("--quiet", action="store_true", help="no progress bars; print only the report path")


def run_demo(out: str | Path | None = None, *, verbose: bool = True) -> Path:
    """Run, analyse and report the demo cases; return the path of the top ``report.md``."""
    import reference_solver

    from mpsshear import analyze
    from mpsshear.report import atomic
    from mpsshear.report.markdown import key_errors, markdown_table, _pct

    out = Path(out) if out is not None else DEFAULT_OUT
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# mpsshear demo", "",
             "Two small reference-solver runs, analysed with the default estimator against the analytic "
             "start-up solutions. Each case has its own report with figures.", ""]
    for name, (scene, resolution, params, t_end, dt_out) in DEMO_CASES.items():
        run_dir = out / "runs" / name
        shutil.rmtree(run_dir, ignore_errors=True)  # a re-run redoes the solver run from scratch
        if verbose:
            print(f"[demo] {name}: reference solver, resolution {resolution}, {params}, t_end {t_end} s", flush=True)
        t0 = _time.perf_counter()
        reference_solver.run_scene(scene, resolution=resolution, params=dict(params), t_end=t_end, dt_out=dt_out,
                                   out_dir=run_dir, progress=progress.enabled())
        solver_s = _time.perf_counter() - t0
        t0 = _time.perf_counter()
        result = analyze(run_dir, out=out / name)
        analysis_s = _time.perf_counter() - t0
        if verbose:
            print(f"[demo] {name}: solver {solver_s:.1f} s, analysis {analysis_s:.1f} s", flush=True)
        lines += [f"## {name.replace('_', '-')}", "",
                  f"Scene `{scene}`, resolution {resolution}, parameters {params}, {result.sizes['time']} snapshots "
                  f"to t = {float(result['time'].values.max()):.3g} s; solver {solver_s:.1f} s, analysis {analysis_s:.1f} s.",
                  f"Full report: [{name}/report.md]({name}/report.md).", ""]
        errors_csv = out / name / "errors.csv"
        if errors_csv.is_file():
            table = key_errors(pd.read_csv(errors_csv))
            lines += [markdown_table(table, {c: _pct for c in ("relative error (last)", "median rel. error",
                                                                 "max rel. error")}), ""]
        for png, caption in (("shear_vs_time.png", "wall shear against time"),
                             ("velocity_profile.png", "velocity profile")):
            if (out / name / png).is_file():
                lines += [f"![{name}: {caption}]({name}/{png})", ""]
    report = atomic.write_text(out / "report.md", "\n".join(lines))
    return report


def main(args: argparse.Namespace) -> int:
    """Run the demo and print where its report is."""
    if args.quiet:
        progress.set_quiet(True)  # for this process: a CLI run
    report = run_demo(args.out, verbose=not args.quiet)
    print(f"report: {report}")
    return 0
