"""The case dicts of the synthetic scenes and their one-snapshot Datasets (optionally extruded to 3D)."""

from __future__ import annotations

import copy

import numpy as np

from mpsshear.datamodel import snapshot_dataset
from mpsshear.synthetic.lattice import WALL_STYLES

#: the paper's fluid: density [kg/m^3], dynamic viscosity [Pa s]
GLYCERIN = {"density": 1260.0, "viscosity": 1.412}


def _case(dimension, fluid, spacing, periodic, walls, reference) -> dict:
    """A case dict in the normalised shape of docs/ARCHITECTURE.md."""
    return {
        "schema": "mpsshear-case/1",
        "dimension": dimension,
        "fluid": {"density": float(fluid["density"]), "viscosity": float(fluid["viscosity"])},
        "spacing": float(spacing),
        "periodic": periodic,
        "kinds": None,
        "walls": walls,
        "reference": reference,
    }


def _plane(y, normal_y, declare):
    return {"plane": {"point": [0.0, float(y)], "normal": [0.0, float(normal_y)]}} if declare else None


def _extrude(position, velocity, kind, spacing, depth_layers):
    """Repeat a 2D scene along z in ``depth_layers`` layers ``spacing`` apart (periodic z)."""
    n = len(position)
    z = (np.arange(depth_layers) + 0.5) * spacing
    pos = np.concatenate([np.column_stack([position, np.full(n, zk)]) for zk in z])
    vel = np.concatenate([np.column_stack([velocity, np.zeros(n)])] * depth_layers)
    return pos, vel, np.tile(kind, depth_layers)


def _finish(position, velocity, kind, t, case, wall_style, extra_attrs=None, dimension=2, depth_layers=None):
    spacing = case["spacing"]
    if dimension == 3:
        layers = depth_layers or 6
        position, velocity, kind = _extrude(position, velocity, kind, spacing, layers)
        case = copy.deepcopy(case)
        case["dimension"] = 3
        case["periodic"] = {**case["periodic"], "z": [0.0, layers * spacing]}
        for wall in case["walls"]:
            surface = wall.get("surface") or {}
            if "plane" in surface:
                surface["plane"]["point"] = list(surface["plane"]["point"]) + [0.0]
                surface["plane"]["normal"] = list(surface["plane"]["normal"]) + [0.0]
            if "cylinder" in surface:
                surface["cylinder"]["center"] = list(surface["cylinder"]["center"]) + [0.0]
                surface["cylinder"]["axis"] = [0.0, 0.0, 1.0]
            motion = wall.get("motion")
            if motion:
                motion["velocity"] = list(motion.get("velocity", [0.0, 0.0])) + [0.0]
                motion["angular_velocity"] = [0.0, 0.0, float(motion.get("angular_velocity", 0.0))]
                motion["center"] = list(motion.get("center", [0.0, 0.0])) + [0.0]
    attrs = {
        "source_format": "synthetic",
        "solver": "mpsshear-synthetic",
        "time_source": "file",
        "skipped": [],
        "files": [],
        "wall_surface_offset_spacings": WALL_STYLES[wall_style],
    }
    attrs.update(extra_attrs or {})
    # a steady scene carries time = inf, so analytic.*(case, ..., ds.time) gives the steady reference
    return snapshot_dataset(position, velocity, kind, float(t), attrs=attrs, case=case)


def _steady_time(t):
    return np.inf if t is None else float(t)
