"""``mpsshear demo``: the embedded default, end to end in a few minutes on 2 cores.

Runs three small reference-solver cases (plane Poiseuille at resolution 20, Taylor-Couette at
resolution 15, the periodic cylinder array at 5 spacings per radius), analyses each with the
default estimator, writes one report per case and a top report linking them, and prints where
the report is. The cylinder array, a body without an analytic solution, is compared with a
coarse finite-element reference (:mod:`mpsshear.references.cylinder_array`, cached). Output folder: ``--out`` (default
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

#: the demo's cases: name -> (scene, resolution, params, t_end [s], dt_out [s]) (None: the scene's default)
DEMO_CASES = {
    "poiseuille": ("poiseuille", 20, {"accel": 0.5}, 4.0, 0.25),
    "taylor_couette": ("taylor_couette", 15, {"omega": 5.0}, 1.0, 0.1),
    "cylinder_array": ("cylinder_array", 5, {}, None, None),
}

#: the O-grid of the demo's finite-element reference (n_theta, n_radial): 4e-5 of the finest mesh's
#: Stokes drag (benchmarks/measure_cylinder_array_fem.py), about a second
DEMO_FEM_MESH = (64, 16)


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
             "Small reference-solver runs, analysed with the default estimator against the analytic "
             "start-up solutions (channel, annulus) or a finite-element reference (the cylinder array). "
             "Each case has its own report with figures.", ""]
    for name, (scene, resolution, params, t_end, dt_out) in DEMO_CASES.items():
        run_dir = out / "runs" / name
        shutil.rmtree(run_dir, ignore_errors=True)  # a re-run redoes the solver run from scratch
        if verbose:
            print(f"[demo] {name}: reference solver, resolution {resolution}, {params}, "
                  f"t_end {'the scene default' if t_end is None else f'{t_end} s'}", flush=True)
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
        figures = [("shear_vs_time.png", "wall shear against time"), ("velocity_profile.png", "velocity profile")]
        if scene == "cylinder_array":
            lines += _cylinder_lines(run_dir, out / name)
            figures = [("shear_along_wall.png", "wall shear stress along the cylinder"),
                       ("particle_map.png", "particles by speed, wall by shear stress"),
                       ("shear_vs_time.png", "wall shear against time")]
        for png, caption in figures:
            if (out / name / png).is_file():
                lines += [f"![{name}: {caption}]({name}/{png})", ""]
    report = atomic.write_text(out / "report.md", "\n".join(lines))
    return report


def _cylinder_lines(run_dir: Path, analysis_dir: Path) -> list[str]:
    """Markdown lines comparing a cylinder_array run with the finite-element reference of its cell:
    the superficial velocity (the solver's: fluid fraction times the mean fluid u_x, averaged over
    the last three snapshots) and the viscous force (``mpsshear analyze``'s drag, last snapshot)."""
    import json
    import math

    import numpy as np

    from mpsshear.io import list_snapshots, read_snapshot
    from mpsshear.references.cylinder_array import reference
    from mpsshear.report.markdown import _pct, markdown_table

    case = json.loads((run_dir / "case.json").read_text(encoding="utf-8"))
    cyl = case["walls"][0]["surface"]["cylinder"]
    a, (x0, x1), (y0, y1) = cyl["radius"], case["periodic"]["x"], case["periodic"]["y"]
    L, H = x1 - x0, y1 - y0
    rho, mu, g = case["fluid"]["density"], case["fluid"]["viscosity"], case["body_force"][0]
    ref = reference(radius=a, length=L, height=H, accel=g, density=rho, viscosity=mu,
                    n_theta=DEMO_FEM_MESH[0], n_radial=DEMO_FEM_MESH[1])
    fraction = 1 - math.pi * a * a / (L * H)
    speeds = []
    for snap in list_snapshots(run_dir)[-3:]:
        ds = read_snapshot(snap)
        fluid = ds["kind"].values == 0
        speeds.append(fraction * float(np.mean(ds["velocity"].values[fluid, 0])))
    U = float(np.mean(speeds))
    summary = pd.read_csv(analysis_dir / "summary.csv")
    last = summary[(summary["time"] == summary["time"].max()) & (summary["body"] == "cylinder")]
    drag = float(last["drag_force_x"].iloc[0]) if len(last) else math.nan
    rows = pd.DataFrame({
        "quantity": ["superficial velocity [m/s]", "viscous force F_x [N/m]", "pressure force F_x [N/m]",
                     "total force F_x [N/m]"],
        "solver / mpsshear": [U, drag, math.nan, math.nan],
        "FEM reference": [ref.superficial_velocity, ref.force_viscous[0], ref.force_pressure[0], ref.force_total[0]],
    })
    rows["relative difference"] = rows["solver / mpsshear"] / rows["FEM reference"] - 1
    return [f"Against the finite-element reference of the same cell (Taylor-Hood P2/P1, {DEMO_FEM_MESH[0]}x{DEMO_FEM_MESH[1]} "
            f"O-grid; solid fraction {1 - fraction:.4f}, Re {ref.reynolds:.3g}; momentum balance rho g (L^2 - pi a^2) = "
            f"{ref.balance:.4g} N/m). The solver's superficial velocity is averaged over the last three snapshots; "
            "the viscous force is mpsshear's drag on the last one.", "",
            markdown_table(rows, {"relative difference": _pct}), ""]


def main(args: argparse.Namespace) -> int:
    """Run the demo and print where its report is."""
    if args.quiet:
        progress.set_quiet(True)  # for this process: a CLI run
    report = run_demo(args.out, verbose=not args.quiet)
    print(f"report: {report}")
    return 0
