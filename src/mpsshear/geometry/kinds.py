"""The registry of declared surface kinds (case key -> class) and the case parser that dispatches
through it. A new kind: its module, and one line in :data:`KINDS`."""

from __future__ import annotations

import numpy as np

from mpsshear.errors import CaseError
from mpsshear.geometry.base import Surface
from mpsshear.geometry.cylinder import Cylinder
from mpsshear.geometry.plane import Plane
from mpsshear.geometry.sphere import Sphere

__all__ = ["KINDS", "parse_surface", "assign_bodies"]

#: case key -> surface class (each with ``parse(spec, dimension, wall_name)``); meshes are read from
#: their files with the fluid at hand (:func:`mpsshear.geometry.mesh.mesh_surface`), not parsed here
KINDS: dict[str, type[Surface]] = {
    "plane": Plane,
    "cylinder": Cylinder,
    "sphere": Sphere,
}


def parse_surface(surface: dict | None, dimension: int, wall_name: str = "?") -> Surface | None:
    """The declared surface of one wall (a case's ``walls[*].surface``) as a :class:`Surface`, or None."""
    if not surface:
        return None
    for key, cls in KINDS.items():
        if key in surface:
            return cls.parse(surface[key], dimension, wall_name)
    names = [f"'{k}'" for k in KINDS]
    listed = " or ".join([", ".join(names[:-1]), names[-1]]) if len(names) > 1 else names[0]
    raise CaseError(f"case walls[{wall_name}].surface has no {listed} entry: declare one or drop it")


def assign_bodies(position: np.ndarray, surfaces: list[Surface]) -> np.ndarray:
    """Index (N,) of the nearest declared surface for each point (|signed distance| smallest)."""
    dist = np.stack([np.abs(s.signed_distance(position)[0]) for s in surfaces], axis=1)
    return np.argmin(dist, axis=1)
