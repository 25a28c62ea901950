"""``mpsshear study paper``: the subcommand's arguments and entry (see :mod:`mpsshear.study`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mpsshear import progress
from mpsshear.analysis.command import worker_count
from mpsshear.errors import MpsshearError
from mpsshear.study.cases import METHODS, T_END, matrix
from mpsshear.study.cost import plan, wall_time
from mpsshear.study.runs import DEFAULT_OUT, DEFAULT_WORK, available_methods, cylinder_section, run_study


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
    parser.add_argument("--cylinder-only", action="store_true",
                        help="only the cylinder-array rows (issue 20): run them (with --tables-only: read their "
                             "tables in --out), write their tables and figures and replace their section of "
                             "--out's study.md")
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
    if args.cylinder_only:
        cylinder_section(args.kind, Path(args.out) if args.out else DEFAULT_OUT,
                         Path(args.work) if args.work else DEFAULT_WORK, available_methods(methods),
                         run=not args.tables_only, quiet=args.quiet)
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
