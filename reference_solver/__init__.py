"""The compact 2D MPS reference solver of mpsshear (a producer like any other solver).

Public API: :func:`run_scene`, :data:`SCENES` (scenes and their defaults), :class:`SolverError`.
It imports nothing from ``mpsshear``; it writes VTU snapshots, a ``.pvd`` and ``case.json``
through :mod:`reference_solver.writer`, and mpsshear reads them back through its readers.
See ``reference_solver/README.md`` for the numerics and the switches.
"""

from .errors import SolverError
from .run import run_scene
from .scenes import PAPER_SCHEME, SCENES, SCHEME_DEFAULTS

__all__ = ["run_scene", "SCENES", "SCHEME_DEFAULTS", "PAPER_SCHEME", "SolverError"]
