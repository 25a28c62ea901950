"""What every scene builder shares: the :class:`Scene` it returns, the default fluid, the
parameter check (2D, SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import SolverError
from .neighbors import Box

GLYCERIN = {"density": 1260.0, "viscosity": 1.412}


@dataclass
class Scene:
    """A built scene. Arrays: ``pos`` (N, 2) [m], ``kind`` (N,) 0 fluid / 1 wall / 2 dummy,
    ``wall_of`` (N,) wall index or -1; ``accel`` (2,) [m/s^2]; ``char_speed`` [m/s]."""

    name: str
    pos: np.ndarray
    kind: np.ndarray
    wall_of: np.ndarray
    walls: list
    box: Box
    l0: float
    density: float
    viscosity: float
    accel: np.ndarray
    char_speed: float
    case: dict
    inside: Callable[[np.ndarray], np.ndarray]


def _positive(name: str, value, scene: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise SolverError(f"{scene}: parameter {name}={value!r} is not a number: give --param {name}=<number>.") from None
    if not math.isfinite(value) or value <= 0:
        raise SolverError(f"{scene}: parameter {name}={value} must be positive: give --param {name}=<positive number>.")
    return value


