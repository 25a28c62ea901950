"""A reference flow's wall positions from the declared walls.

``y0``/``height`` (Poiseuille, Couette), ``y0`` (Stokes' first problem) and ``center``/
``inner_radius``/``outer_radius`` (Taylor-Couette) that the reference does not state are taken
from the declared plane or cylinder walls; a stated value that disagrees with them by more than
``TOLERANCE_SPACINGS`` spacings (5 % of the walls' size when the spacing is unknown) is a
CaseError naming both. So a channel centred at y = 0 is never compared with a reference whose
walls default to y = 0 and y = H.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from mpsshear.errors import CaseError

#: a stated wall position may differ from the declared wall by this many spacings (a solver's
#: no-slip point can lie up to about half a spacing beyond its declared surface, on both walls)
TOLERANCE_SPACINGS = 1.5


def _planes(walls: list) -> tuple[list, list]:
    """(name, y) of the declared planes normal to y facing up (fluid above) and facing down."""
    up, down = [], []
    for wall in walls:
        plane = (wall.get("surface") or {}).get("plane")
        if not plane:
            continue
        normal = np.asarray(plane["normal"], dtype=float)
        normal = normal / np.linalg.norm(normal)
        if abs(normal[1]) >= 0.99:
            (up if normal[1] > 0 else down).append((wall["name"], float(plane["point"][1])))
    return up, down


def declared_geometry(flow: str, walls: list) -> tuple[dict, str]:
    """The reference keys the declared walls fix, and a description of those walls ('' when none)."""
    if flow in ("poiseuille", "couette", "stokes_first"):
        up, down = _planes(walls)
        if flow == "stokes_first" and len(up) == 1:
            return {"y0": up[0][1]}, f"{up[0][0]} at y = {up[0][1]:g}"
        if len(up) == 1 and len(down) == 1 and down[0][1] > up[0][1]:
            return ({"y0": up[0][1], "height": down[0][1] - up[0][1]},
                    f"{up[0][0]} at y = {up[0][1]:g}, {down[0][0]} at y = {down[0][1]:g}")
        return {}, ""
    cylinders = [(w["name"], (w.get("surface") or {}).get("cylinder")) for w in walls]
    cylinders = [(n, c) for n, c in cylinders if c]
    if len(cylinders) == 2:
        (n1, c1), (n2, c2) = sorted(cylinders, key=lambda nc: float(nc[1]["radius"]))
        if np.allclose(c1["center"], c2["center"]):
            center = [float(c) for c in c1["center"][:2]]
            return ({"center": center, "inner_radius": float(c1["radius"]), "outer_radius": float(c2["radius"])},
                    f"{n1} radius {float(c1['radius']):g}, {n2} radius {float(c2['radius']):g}, "
                    f"centre ({center[0]:g}, {center[1]:g})")
    return {}, ""


def stated_reference(case, path, found: dict | None) -> dict:
    """The reference keys as the case file or dict states them, before defaults are filled."""
    from mpsshear.case import find_case_beside

    if found is None:
        return {}
    if isinstance(case, dict):
        return dict(case.get("reference") or {})
    source = Path(case) if case is not None else find_case_beside(path)
    try:
        return dict(json.loads(Path(source).read_text(encoding="utf-8")).get("reference") or {})
    except (OSError, ValueError, TypeError, AttributeError):
        return {}


def place_reference(case: dict | None, stated: dict, *, what: str = "declared walls") -> dict | None:
    """``case`` with the reference's unstated wall positions taken from its walls (``what`` they are, for
    the message); a CaseError when a stated one disagrees with them."""
    if not case or not case.get("reference"):
        return case
    case = copy.deepcopy(case)
    ref = case["reference"]
    geometry, walls = declared_geometry(ref["flow"], case.get("walls") or [])
    if not geometry:
        return case
    size = max(abs(float(v)) for k, v in geometry.items() if k in ("height", "outer_radius")) if (
        {"height", "outer_radius"} & set(geometry)) else 1.0
    tolerance = TOLERANCE_SPACINGS * float(case["spacing"]) if case.get("spacing") else 0.05 * size
    for key, value in geometry.items():
        if key not in stated:
            ref[key] = value
            continue
        if float(np.linalg.norm(np.subtract(stated[key], value))) > tolerance:
            shown = ",".join(f"{v:g}" for v in np.atleast_1d(value))
            raise CaseError(f"reference {ref['flow']}: {key} = {stated[key]} disagrees with the {what} "
                            f"({walls}, which give {key} = {shown}); give {key}={shown} or leave {key} out "
                            "to take it from the walls")
    return case


def found_walls(result) -> list[dict]:
    """Surfaces of the walls found from the particles, from the result's wall points at the last time:
    a plane through their mean where their normals agree (|mean normal| >= 0.9), else a circle
    about their mean (a full ring) at their mean distance."""
    from mpsshear.analysis.combine import WALL_BODY

    last = result.isel(time=-1)
    body = last[WALL_BODY].values.astype(str)
    walls = []
    for name in sorted(set(body.tolist()) - {"", "nan"}):  # a loop over bodies, not points
        pos, normal = last["position"].values[body == name], last["normal"].values[body == name]
        keep = np.isfinite(pos).all(axis=1) & np.isfinite(normal).all(axis=1)
        if not keep.any():
            continue
        pos, normal = pos[keep], normal[keep]
        centre, mean_normal = pos.mean(axis=0), normal.mean(axis=0)
        if np.linalg.norm(mean_normal) >= 0.9:
            walls.append({"name": name, "surface": {"plane": {"point": centre.tolist(), "normal": mean_normal.tolist()}}})
        else:
            radius = float(np.linalg.norm((pos - centre)[:, :2], axis=1).mean())
            walls.append({"name": name, "surface": {"cylinder": {"center": centre.tolist(), "radius": radius}}})
    return walls


def place_reference_on_found_walls(case: dict | None, stated: dict, result) -> dict | None:
    """For a case that declares no walls: the reference's unstated wall positions from the walls found
    from the particles (see :func:`found_walls`); the case's walls stay undeclared."""
    if not case or not case.get("reference"):
        return case
    if case.get("walls"):
        return require_placed(case, "the declared walls")
    placed = place_reference({**case, "walls": found_walls(result)}, stated, what="walls found from the particles")
    return require_placed({**case, "reference": placed["reference"]}, "the walls found from the particles")


#: the wall-position keys each reference flow needs, which the walls may give
PLACED_KEYS = {"poiseuille": ("height",), "couette": ("height",), "taylor_couette": ("inner_radius", "outer_radius")}


def require_placed(case: dict, what: str) -> dict:
    """``case`` unchanged when its reference states or was given every key of :data:`PLACED_KEYS`; else a
    CaseError naming the first missing key (``what`` walls were looked at, for the message)."""
    ref = case["reference"]
    for key in PLACED_KEYS.get(ref["flow"], ()):
        if ref.get(key) is None:
            raise CaseError(f"reference {ref['flow']}: key 'reference.{key}' is not given and {what} do not "
                            f"determine it (two plane walls normal to y, or two cylinders about one centre): "
                            f"give {key}=VALUE in --reference (or the case file) or declare the walls")
    return case
