"""The compact 2D MPS reference solver of mpsshear (a producer like any other solver).

Public API: :func:`run_scene`, :data:`SCENES` (scenes and their defaults), :class:`SolverError`.
It imports nothing from ``mpsshear``; it writes VTU snapshots, a ``.pvd`` and ``case.json``
through :mod:`reference_solver.writer`, and mpsshear reads them back through its readers.
See ``reference_solver/README.md`` for the numerics and the switches.

Everything but :class:`SolverError` is imported on first use, so that ``python -m reference_solver``
reaches its own KeyboardInterrupt handler before numpy is imported (SIGINT at start-up exits quietly).
"""

from importlib import import_module

from .errors import SolverError

__all__ = ["run_scene", "SCENES", "SCHEME_DEFAULTS", "PAPER_SCHEME", "SolverError"]

#: public name -> submodule that defines it
_API = {"run_scene": ".run", "SCENES": ".scenes", "SCHEME_DEFAULTS": ".scenes", "PAPER_SCHEME": ".scenes"}


def __getattr__(name):
    if name in _API:
        return getattr(import_module(_API[name], __name__), name)
    raise AttributeError(f"module 'reference_solver' has no attribute {name!r}")
