"""The ``mpsshear`` command line: ``main(argv=None)`` and its subcommands.

Each subcommand lives in the module that does its job; that module provides
``add_arguments(parser)`` and ``main(args) -> int``. This file only dispatches and turns
:class:`MpsshearError` into one line on stderr and exit status 2; an internal error is one line
and exit status 2 too (the traceback with ``MPSSHEAR_DEBUG=1``).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

# Our batched linear algebra is on small matrices, where BLAS threads only contend with dask
# workers and the solver (measured 2-3x slower steps); set before numpy is first imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
from importlib import import_module

#: subcommand -> (module, one-line help)
SUBCOMMANDS = {
    "demo": ("mpsshear.demo", "run small reference-solver cases and analyse them (the embedded default)"),
    "run": ("reference_solver.cli", "run the bundled MPS reference solver on a scene"),
    "info": ("mpsshear.io.info", "describe what a snapshot file or folder holds"),
    "analyze": ("mpsshear.analysis.command", "wall shear for every snapshot: tables, figures, report"),
    "study": ("mpsshear.study", "the source paper's validation matrix, end to end"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only `command`'s module is imported (so `info` never pays for dask or the solver)."""
    parser = argparse.ArgumentParser(
        prog="mpsshear",
        description="Wall shear stress and viscous drag from particle-method (MPS, SPH) snapshots.",
    )
    parser.add_argument("--version", action="version", version=f"mpsshear {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        sp.set_defaults(_module=module)
        if name == command:
            import_module(module).add_arguments(sp)
    return parser


def _command_in(argv: list[str]) -> str | None:
    return next((word for word in argv if word in SUBCOMMANDS), None)


def _version() -> str:
    from mpsshear import __version__

    return __version__


def _user_errors() -> tuple[type[Exception], ...]:
    """Exceptions that are the user's to fix: ours, and the reference solver's own SolverError."""
    from mpsshear.errors import MpsshearError

    try:
        from reference_solver import SolverError
    except ImportError:
        return (MpsshearError,)
    return (MpsshearError, SolverError)


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    """Warnings reach a command-line user as one line, without our source file and line."""
    return f"mpsshear: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    """Run one command; warnings print as one line during it (the previous format is restored on
    return or exit, so in-process callers such as tests keep theirs)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    previous = warnings.formatwarning
    warnings.formatwarning = _one_line_warning
    try:
        return _run(argv)
    finally:
        warnings.formatwarning = previous


def _run(argv: list[str]) -> int:
    try:  # SIGINT while a subcommand's modules are imported (numpy, dask): quiet, as during the run
        parser = build_parser(_command_in(argv))
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        print("mpsshear: interrupted", file=sys.stderr)
        return 130
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(import_module(args._module).main(args) or 0)
    except _user_errors() as error:
        print(f"mpsshear {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mpsshear {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader closed the pipe (`mpsshear info DIR | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit flush is silent
        return 0
    except Exception as error:  # an internal bug: still one line unless asked for the traceback
        if os.environ.get("MPSSHEAR_DEBUG"):
            raise
        print(
            f"mpsshear {args.command}: internal error: {type(error).__name__}: {error} "
            "(set MPSSHEAR_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
