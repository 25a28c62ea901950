"""The ``analyze`` subcommand: its arguments and ``main(args)`` (see :func:`mpsshear.analyze`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mpsshear import case_flags, progress
from mpsshear.analysis.outputs import DEFAULT_OUT_ROOT
from mpsshear.analysis.pipeline import analyze, skipped_snapshots
from mpsshear.errors import InputError
from mpsshear.region import parse_region


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``analyze`` subcommand's arguments (the case flags' grammar in the epilog of ``--help``)."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = case_flags.HELP_EPILOG
    parser.add_argument("path", metavar="PATH", help="a snapshot folder, a .pvd series or one snapshot file")
    parser.add_argument(
        "--out", metavar="DIR",
        help=f"output folder (default ./{DEFAULT_OUT_ROOT}/<name of PATH>); a re-run overwrites its "
             "outputs cleanly, an interrupted run leaves the previous ones untouched",
    )
    case_flags.add_reading_arguments(parser)  # --case, --schema, --times (as for info)
    parser.add_argument("--method", metavar="M", help="wall-shear estimator (default: compatible, per wall "
                        "quadratic where its wall momentum balance is unknown or contradicted by the particles, said in the report)")
    parser.add_argument("--radius", type=_radius, metavar="R|auto",
                        help="search radius, m (default: the method's); auto: chosen per wall from the data")
    parser.add_argument("--jobs", type=worker_count, metavar="N", help="analyse snapshots on N local dask workers")
    parser.add_argument("--scheduler", metavar="ADDR", help="analyse on an existing dask.distributed scheduler")
    parser.add_argument("--profile-times", metavar="T,T", help="times [s] of the velocity profiles (nearest snapshots; "
                        "default: 4 spread over the run, the last included)")
    parser.add_argument("--no-figures", action="store_true", help="write tables and report only")
    parser.add_argument("--region", metavar="AXIS=LO:HI[,...]",
                        help="restrict summaries, error tables and drag to the wall points inside a box, e.g. "
                             "x=4:7.5 or x=4:7.5,y=0:1 (m); shear.nc and shear.pvd still cover every wall")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar and no summary lines; per-snapshot warnings counted in one line "
                             "(they are listed in report.md)")
    case_flags.add_arguments(parser)


def main(args: argparse.Namespace) -> int:
    """Run ``analyze`` from parsed arguments; print where the report is."""
    if args.quiet:
        progress.set_quiet(True)  # for this process: a CLI run
    check_methods("--method", [args.method] if args.method else [])
    overrides = case_flags.case_from_flags(args)
    result = analyze(
        args.path, out=args.out, case=args.case, case_overrides=overrides, schema=args.schema,
        times=args.snapshot_times,
        method=args.method, radius=None if args.radius == "auto" else args.radius, jobs=args.jobs,
        scheduler=args.scheduler, estimator_options={"radius": "auto"} if args.radius == "auto" else None,
        figures=not args.no_figures, profile_times=_parse_times(args.profile_times), quiet=args.quiet,
        region=parse_region(args.region) if args.region else None,
    )
    if not args.quiet:
        out = Path(result.attrs["output_dir"])
        print(f"analysed {result.sizes['time']} snapshot(s); skipped {len(skipped_snapshots(result))}")
        print(f"report: {out / 'report.md'}")
    return 0


def check_methods(option: str, names: list[str]) -> None:
    """Refuse a command-line estimator name the registry does not know, naming the ``option`` and the
    choices (an :class:`InputError`: one line, exit status 2), before any file is read."""
    from mpsshear.estimators import METHODS

    unknown = [n for n in names if n not in METHODS]
    if unknown:
        names = "name" if len(unknown) == 1 else "names"
        raise InputError(f"command line {option} {','.join(unknown)!r}: unknown estimator {names}; "
                         f"choose from {', '.join(METHODS)}")


def _radius(text: str) -> float | str:
    """``--radius``: a positive length [m] or ``auto`` (:mod:`mpsshear.estimators.auto_radius`)."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: give a positive length in m, e.g. 0.036, or auto")
    return value


def worker_count(text: str) -> int:
    """``--jobs``: a whole number of workers, 1 or more."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: give a whole number of workers, 1 or more")
    return value


def _parse_times(text: str | None) -> list[float] | None:
    if not text:
        return None
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise InputError(f"command line --profile-times {text!r}: give comma-separated times in seconds, e.g. 0.5,1,2") from None


