"""The registry of wall-shear methods: name -> module (imported on first use)."""

from __future__ import annotations

from importlib import import_module

from mpsshear.errors import EstimatorError

__all__ = ["METHODS", "DEFAULT_METHOD", "method_module"]

#: method name -> module (imported on first use)
METHODS = {
    "paper": "mpsshear.estimators.paper",
    "quadratic": "mpsshear.estimators.quadratic",
    "linear": "mpsshear.estimators.linear",
    "weighted": "mpsshear.estimators.weighted",
    "lsq2d": "mpsshear.estimators.lsq2d",
    "wall_force": "mpsshear.estimators.wall_force",
    "compatible": "mpsshear.estimators.compatible",
}
DEFAULT_METHOD = "compatible"


def method_module(name: str):
    """The module of a registered method."""
    if name not in METHODS:
        raise EstimatorError(f"wall_shear method {name!r} is unknown: use one of {', '.join(METHODS)}")
    return import_module(METHODS[name])
