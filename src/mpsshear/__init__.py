"""mpsshear: wall shear stress and viscous drag from particle-method snapshots.

The public API, imported on first use (so ``import mpsshear`` stays cheap)::

    open_series, open_snapshot, load_case, wall_shear, drag, analyze
"""

from importlib import import_module

from mpsshear.errors import CaseError, EstimatorError, InputError, MpsshearError, SolverError

__version__ = "0.1.0"

#: public name -> module that defines it
_API = {
    "open_series": "mpsshear.io",
    "open_snapshot": "mpsshear.io",
    "iter_snapshots": "mpsshear.io",
    "load_case": "mpsshear.case",
    "wall_shear": "mpsshear.estimators",
    "drag": "mpsshear.forces",
    "analyze": "mpsshear.analysis",
}

__all__ = sorted(_API) + ["MpsshearError", "InputError", "CaseError", "EstimatorError", "SolverError"]


def __getattr__(name):
    if name in _API:
        return getattr(import_module(_API[name]), name)
    raise AttributeError(f"module 'mpsshear' has no attribute {name!r}")
