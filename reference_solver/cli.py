"""Command line of the reference solver: ``mpsshear run SCENE ...`` and ``python -m reference_solver ...``.

``add_arguments(parser)`` fills an argparse parser, ``main(args) -> int`` runs the scene and
prints the output folder. A :class:`SolverError` propagates (``mpsshear`` and ``__main__`` turn
it into one line on stderr and exit status 2).
"""

from __future__ import annotations

import argparse
import sys

from .errors import SolverError
from .scenes import SCENES, SCHEME_DEFAULTS


def _param(text: str) -> tuple[str, object]:
    """``K=V`` -> (K, V) with V as int, float, bool, None or str."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--param {text!r} is not of the form KEY=VALUE (e.g. --param accel=2)")
    key, value = text.split("=", 1)
    key, value = key.strip(), value.strip()
    if not key:
        raise argparse.ArgumentTypeError(f"--param {text!r} has an empty key (e.g. --param accel=2)")
    low = value.lower()
    if low in ("none", "null", "default"):
        return key, None
    if low in ("true", "false"):
        return key, low == "true"
    for kind in (int, float):
        try:
            return key, kind(value)
        except ValueError:
            pass
    return key, value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``run`` arguments to ``parser``."""
    lines = [f"  {name}: {spec['description']} (resolution = {spec['resolution_means']}, default {spec['resolution']}; "
             f"params {', '.join(f'{k}={v}' for k, v in spec['params'].items())})" for name, spec in SCENES.items()]
    parser.epilog = ("scenes:\n" + "\n".join(lines) + "\nscheme options (--param, all scenes): "
                     + ", ".join(f"{k}={v}" for k, v in SCHEME_DEFAULTS.items()) + ", scheme=default|paper")
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("scene", choices=list(SCENES), help="the scene to run")
    parser.add_argument("--resolution", type=float, default=None, help="particles across the channel height or the gap, or per cylinder radius (see below)")
    parser.add_argument("--param", action="append", type=_param, default=[], metavar="K=V",
                        help="a scene parameter or scheme option, repeatable (e.g. --param accel=2)")
    parser.add_argument("--t-end", type=float, default=None, help="end time [s] (scene default if omitted)")
    parser.add_argument("--dt-out", type=float, default=None, help="output interval [s] (scene default if omitted)")
    parser.add_argument("--out", default=None, help="output folder (default: ./run_<scene>)")
    parser.add_argument("--resume", action="store_true", help="continue from the last snapshot in --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar (or progress lines, when stderr is not a terminal)")
    parser.add_argument("--force", action="store_true",
                        help="run even when the estimated cost (time steps, particles) exceeds the solver's limits")


def main(args: argparse.Namespace) -> int:
    """Run the scene described by ``args``; print the output folder; return 0."""
    from .run import run_scene

    params = dict(args.param)
    out = args.out if args.out is not None else f"run_{args.scene}"
    path = run_scene(args.scene, resolution=args.resolution, params=params, t_end=args.t_end,
                     dt_out=args.dt_out, out_dir=out, resume=args.resume, progress=not args.quiet,
                     force=args.force)
    print(path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The stand-alone parser of ``python -m reference_solver``."""
    parser = argparse.ArgumentParser(prog="python -m reference_solver", description="the compact 2D MPS reference solver of mpsshear")
    add_arguments(parser)
    return parser


def run(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m reference_solver``: a SolverError becomes one line and exit 2."""
    try:
        args = build_parser().parse_args(argv)
        return main(args)
    except SolverError as error:
        print(f"reference_solver: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("reference_solver: interrupted", file=sys.stderr)
        return 130
