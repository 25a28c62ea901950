"""Case metadata: ``load_case(path_or_dict)`` validates and normalises it (DESIGN.md shape).

The JSON Schema is ``data_schemas/case.schema.json``; on top of it this module checks what a
schema cannot say well (vector lengths against ``dimension``, radii order, overlapping kind
codes) and fills every default, so that consumers can index keys without ``.get``. Units: SI
(m, s, kg m-3, Pa s). Every message names the file (or ``case``), the key and the fix.
"""

from __future__ import annotations

import copy
import json
import math
import warnings
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from mpsshear.errors import CaseError, CaseWarning

SCHEMA_ID = "mpsshear-case/1"
#: Top-level keys the schema knows; others are kept but warned about (likely typos).
KNOWN_KEYS = ("schema", "dimension", "fluid", "spacing", "periodic", "kinds", "walls", "reference", "body_force")
_REFERENCE_DEFAULTS = {
    "poiseuille": {"y0": 0.0},
    "couette": {"y0": 0.0},
    "taylor_couette": {"center": [0.0, 0.0]},
    "stokes_first": {"y0": 0.0},
}


@lru_cache(maxsize=1)
def case_schema() -> dict:
    """The JSON Schema of case metadata (``data_schemas/case.schema.json``)."""
    text = resources.files("mpsshear.data_schemas").joinpath("case.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


def _key_path(parts) -> str:
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _schema_message(error) -> str:
    """One clause naming the offending key for a jsonschema ValidationError."""
    from jsonschema.exceptions import best_match

    while error.validator in ("oneOf", "anyOf") and error.context:
        # "null or object" alternatives: the null branch's complaint says nothing useful
        useful = [e for e in error.context if not (e.validator == "type" and e.validator_value == "null")]
        # an unknown key of a reference flow first: a misspelt key also reads as a required one missing
        unknown = [e for e in useful if e.validator == "additionalProperties" and list(e.absolute_path) == ["reference"]]
        error = unknown[0] if unknown else best_match(useful or error.context)
    where = list(error.absolute_path)
    if error.validator == "required":
        missing = error.message.split("'")[1] if "'" in error.message else error.message
        return f"key '{_key_path(where + [missing])}' is missing; add it"
    if error.validator == "additionalProperties":
        extra = sorted(set(error.instance) - set(error.schema.get("properties", {})))
        names = ", ".join(f"'{_key_path(where + [e])}'" for e in extra)
        known = [k for k in error.schema.get("properties", {})]
        return (f"key {names} is not allowed here; remove or rename it (see data_schemas/case.schema.json)"
                + (f"; known keys: {', '.join(known)}" if where == ["reference"] else ""))
    if error.validator in ("enum", "const"):
        allowed = error.schema.get("enum", [error.schema.get("const")])
        return f"key '{_key_path(where)}' is {error.instance!r}; use one of {allowed}"
    return f"key '{_key_path(where)}' is invalid ({error.message}); fix it to match data_schemas/case.schema.json"


def _fail(source: str, clause: str):
    raise CaseError(f"{source}: {clause}")


def _read(path_or_dict) -> tuple[dict, str]:
    if isinstance(path_or_dict, Mapping):
        return copy.deepcopy(dict(path_or_dict)), "case"
    path = Path(path_or_dict)
    if not path.is_file():
        raise CaseError(f"{path}: case file not found; give the path of an existing case.json")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise CaseError(f"{path}: not valid JSON (line {error.lineno}, column {error.colno}: {error.msg}); fix the syntax") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CaseError(f"{path}: cannot be read ({error}); check the file") from None
    if not isinstance(data, dict):
        raise CaseError(f"{path}: the top level must be a JSON object {{...}}, not {type(data).__name__}; wrap the keys in braces")
    return data, str(path)


def _check_vector(source, value, dim, key):
    if value is not None and len(value) != dim:
        _fail(source, f"key '{key}' has {len(value)} components for dimension {dim}; give {dim} numbers")


def _normalise_walls(case: dict, source: str) -> None:
    dim = case["dimension"]
    names = set()
    for i, wall in enumerate(case["walls"]):
        key = f"walls[{i}]"
        if wall["name"] in names:
            _fail(source, f"key '{key}.name' repeats the wall name {wall['name']!r}; give every wall its own name")
        names.add(wall["name"])
        surface = wall.setdefault("surface", None)
        if surface and "plane" in surface:
            plane = surface["plane"]
            _check_vector(source, plane["point"], dim, f"{key}.surface.plane.point")
            _check_vector(source, plane["normal"], dim, f"{key}.surface.plane.normal")
            norm = math.sqrt(sum(c * c for c in plane["normal"]))
            if norm == 0:
                _fail(source, f"key '{key}.surface.plane.normal' is the zero vector; give the unit normal pointing into the fluid")
            plane["normal"] = [c / norm for c in plane["normal"]]
            plane["point"] = [float(c) for c in plane["point"]]
            for j, (lo, hi) in enumerate(plane.get("extent") or []):  # surface sample points' extent (surfaces.py)
                if not lo < hi:
                    _fail(source, f"key '{key}.surface.plane.extent[{j}]' must be [low, high] with low < high; fix the interval")
        elif surface and "cylinder" in surface:
            cyl = surface["cylinder"]
            _check_vector(source, cyl["center"], dim, f"{key}.surface.cylinder.center")
            cyl["center"] = [float(c) for c in cyl["center"]]
            cyl["radius"] = float(cyl["radius"])
            if dim == 3:
                if cyl.get("axis") is None:
                    _fail(source, f"key '{key}.surface.cylinder.axis' is missing; a 3D cylinder needs its axis "
                                  "direction, e.g. \"axis\": [0, 0, 1]")
                axis = cyl["axis"]
                _check_vector(source, axis, 3, f"{key}.surface.cylinder.axis")
                norm = math.sqrt(sum(c * c for c in axis))
                if norm == 0:
                    _fail(source, f"key '{key}.surface.cylinder.axis' is the zero vector; give the cylinder axis direction")
                cyl["axis"] = [c / norm for c in axis]
            elif "axis" in cyl:
                _fail(source, f"key '{key}.surface.cylinder.axis' is only meaningful in 3D; remove it for dimension 2")
        elif surface and "sphere" in surface:
            sphere = surface["sphere"]
            if dim != 3:
                _fail(source, f"key '{key}.surface.sphere' is 3D only; declare a cylinder for dimension 2")
            _check_vector(source, sphere["center"], 3, f"{key}.surface.sphere.center")
            sphere["center"] = [float(c) for c in sphere["center"]]
            sphere["radius"] = float(sphere["radius"])
        elif surface and "mesh" in surface and source != "case" and not Path(surface["mesh"]).is_absolute():
            surface["mesh"] = str(Path(source).parent / surface["mesh"])  # relative to the case file
        motion = wall.setdefault("motion", None)
        if motion is not None:
            velocity = motion.setdefault("velocity", [0.0] * dim)
            _check_vector(source, velocity, dim, f"{key}.motion.velocity")
            omega = motion.setdefault("angular_velocity", 0.0 if dim == 2 else [0.0, 0.0, 0.0])
            if dim == 2 and not isinstance(omega, (int, float)):
                _fail(source, f"key '{key}.motion.angular_velocity' must be one number [rad/s] in 2D; give a scalar")
            if dim == 3 and isinstance(omega, (int, float)):
                _fail(source, f"key '{key}.motion.angular_velocity' must be a 3-vector [rad/s] in 3D; give [wx, wy, wz]")
            center = motion.setdefault("center", [0.0] * dim)
            _check_vector(source, center, dim, f"{key}.motion.center")
            motion["velocity"] = [float(c) for c in velocity]
            motion["angular_velocity"] = float(omega) if dim == 2 else [float(c) for c in omega]
            motion["center"] = [float(c) for c in center]


def _normalise_reference(case: dict, source: str) -> None:
    ref = case["reference"]
    if ref is None:
        return
    ref.setdefault("start", 0.0)
    for key, default in _REFERENCE_DEFAULTS[ref["flow"]].items():
        ref.setdefault(key, copy.deepcopy(default))
    if ref["flow"] == "taylor_couette":
        if "inner_radius" in ref and "outer_radius" in ref and not ref["inner_radius"] < ref["outer_radius"]:
            _fail(source, "key 'reference.inner_radius' must be smaller than 'reference.outer_radius'; swap or fix them")
        if len(ref["center"]) != 2:
            _fail(source, "key 'reference.center' must have 2 components (Taylor-Couette is 2D here); give [x, y]")
    for key, value in list(ref.items()):
        if isinstance(value, int) and not isinstance(value, bool):
            ref[key] = float(value)


#: a declared surface farther than this fraction of the gap from every wall of the reference flow is not one of them
_NEAR = 0.25


def _expected_motion(ref: dict, wall: dict, dim: int):
    """The reference flow's own rigid motion of a case wall: (velocity (dim,), angular velocity [rad/s] about
    the reference centre, what it is called), or None where the wall is not matched to a reference wall or
    the reference lacks the keys (analytic.reference_wall then says what is missing)."""
    flow = ref["flow"]
    surface = wall.get("surface") or {}
    rest = [0.0] * dim
    if flow == "taylor_couette":
        r1, r2, omega = ref.get("inner_radius"), ref.get("outer_radius"), ref.get("omega")
        radius = (surface.get("cylinder") or {}).get("radius")
        if None in (r1, r2, omega) or (radius is None and wall["name"] not in ("inner", "outer")):
            return None
        if radius is not None and min(abs(radius - r1), abs(radius - r2)) > _NEAR * (r2 - r1):
            return None  # a further wall of the case, not one of the reference flow's
        inner = abs(radius - r1) <= abs(radius - r2) if radius is not None else wall["name"] == "inner"
        return (rest, float(omega), "reference.omega") if inner else (rest, 0.0, "the outer wall at rest")
    plane = surface.get("plane")
    y0 = ref.get("y0", 0.0)
    if plane is not None:
        if abs(abs(plane["normal"][1]) - 1.0) > 1e-9:
            return None
        y, up = plane["point"][1], plane["normal"][1] > 0
    elif wall["name"] in ("bottom", "plate", "top"):
        y, up = None, wall["name"] != "top"
    else:
        return None
    height = ref.get("height")
    if y is not None and height is not None and min(abs(y - y0), abs(y - y0 - height)) > _NEAR * height:
        return None  # a further wall of the case (a lid far off), not one of the reference flow's
    moving = rest[:]
    if flow == "couette" and ref.get("speed") is not None and ref.get("height") is not None:
        top = not up if y is None else abs(y - (y0 + ref["height"])) < abs(y - y0)
        moving[0] = float(ref["speed"]) if top else 0.0
        return moving, 0.0, "reference.speed (the top wall)" if top else "the bottom wall at rest"
    if flow == "stokes_first" and ref.get("speed") is not None and up:
        moving[0] = float(ref["speed"])
        return moving, 0.0, "reference.speed (the plate)"
    if flow == "poiseuille":
        return rest, 0.0, "poiseuille walls at rest"
    return None


def _check_reference_motion(case: dict, source: str) -> None:
    """Refuse a declared wall motion that contradicts the case's reference flow: the estimate subtracts the
    declared motion while the exact value uses the reference's, so one of them is wrong (tested to 1e-9 of
    the larger speed)."""
    ref, dim = case["reference"], case["dimension"]
    for wall in case["walls"]:
        motion = wall.get("motion")
        if ref is None or motion is None:
            continue
        expected = _expected_motion(ref, wall, dim)
        if expected is None:
            continue
        velocity, spin, what = expected
        key = f"walls[{wall['name']}].motion"
        given_spin = motion["angular_velocity"] if dim == 2 else motion["angular_velocity"][2]
        other_spin = 0.0 if dim == 2 else math.hypot(*motion["angular_velocity"][:2])
        if not _close(given_spin, spin) or other_spin != 0.0:
            _fail(source, f"key '{key}.angular_velocity' = {given_spin:g} rad/s disagrees with its reference "
                          f"{ref['flow']} ({what} = {spin:g} rad/s): make them equal, or correct the reference")
        if spin != 0.0 and any(not _close(c, r) for c, r in zip(motion["center"], ref.get("center", [0.0] * 2))):
            _fail(source, f"key '{key}.center' = {motion['center']} disagrees with its reference {ref['flow']} "
                          f"center = {ref['center']}: make them equal")
        if any(not _close(c, r) for c, r in zip(motion["velocity"], velocity)):
            _fail(source, f"key '{key}.velocity' = {motion['velocity']} m/s disagrees with its reference "
                          f"{ref['flow']} ({what}: {velocity} m/s): make them equal, or correct the reference")


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b))


def load_case(path_or_dict) -> dict:
    """Validate case metadata (a path to JSON or a dict) and return it normalised.

    Every key of ARCHITECTURE.md "Case dict" is present afterwards; plane normals and cylinder
    axes are unit vectors; numbers are floats. Raises :class:`CaseError` naming the file, the
    offending key and the fix.
    """
    import jsonschema

    case, source = _read(path_or_dict)
    validator = jsonschema.Draft202012Validator(case_schema())
    errors = sorted(validator.iter_errors(case), key=lambda e: (len(list(e.absolute_path)), str(e.absolute_path)))
    if errors:
        from jsonschema.exceptions import best_match

        _fail(source, _schema_message(best_match(errors)))
    unknown = [k for k in case if k not in KNOWN_KEYS]
    if unknown:
        warnings.warn(f"{source}: unknown top-level key(s) {unknown} kept but not used; check their spelling",
                      CaseWarning, stacklevel=2)
    dim = case["dimension"]
    case.setdefault("schema", SCHEMA_ID)
    fluid = case.setdefault("fluid", {})
    fluid.setdefault("density", None)
    fluid.setdefault("viscosity", None)
    for key in ("density", "viscosity"):
        if fluid[key] is not None:
            fluid[key] = float(fluid[key])
    case["spacing"] = None if case.get("spacing") is None else float(case["spacing"])
    periodic = case.setdefault("periodic", {})
    for axis, (lo, hi) in periodic.items():
        if axis == "z" and dim == 2:
            _fail(source, "key 'periodic.z' is not an axis of a 2D case; remove it or set 'dimension': 3")
        if not lo < hi:
            _fail(source, f"key 'periodic.{axis}' must be [low, high] with low < high; fix the interval")
        periodic[axis] = [float(lo), float(hi)]
    kinds = case.setdefault("kinds", None)
    if kinds is not None:
        seen: dict[int, str] = {}
        for name in ("fluid", "wall", "dummy"):
            for code in kinds.setdefault(name, []):
                if code in seen:
                    _fail(source, f"key 'kinds.{name}' repeats value {code} already in 'kinds.{seen[code]}'; give each value one kind")
                seen[code] = name
        if not kinds["fluid"] or not kinds["wall"]:
            missing = "fluid" if not kinds["fluid"] else "wall"
            _fail(source, f"key 'kinds.{missing}' is missing or empty; list the values of '{kinds['field']}' meaning {missing}")
    case.setdefault("walls", [])
    _normalise_walls(case, source)
    case.setdefault("reference", None)
    _normalise_reference(case, source)
    _check_reference_motion(case, source)
    if case.setdefault("body_force", None) is not None:
        _check_vector(source, case["body_force"], dim, "body_force")
        case["body_force"] = [float(c) for c in case["body_force"]]
    return case


def find_case_beside(path) -> Path | None:
    """The ``case.json`` in a snapshot folder, or beside a snapshot or ``.pvd`` file, if any."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    candidate = folder / "case.json"
    return candidate if candidate.is_file() else None


def resolve_case(case: Any, path) -> dict | None:
    """The normalised case for a read: ``case`` (path or dict) if given, else ``case.json`` beside ``path``.

    A ``case.json`` found beside the data that is another tool's (a JSON object with no
    ``schema`` key and none of :data:`KNOWN_KEYS`) is ignored with a warning; one that claims
    our schema, or has our keys, is validated (its errors stay errors).
    """
    if case is not None:
        return load_case(case)
    found = find_case_beside(path)
    if found is None:
        return None
    try:
        data = json.loads(found.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        data = None  # load_case names the problem
    if isinstance(data, dict) and not any(key in data for key in KNOWN_KEYS):
        warnings.warn(f"{found}: not an mpsshear case file (no 'schema' key and none of ours), so it is ignored; "
                      "give your case with --case FILE", CaseWarning, stacklevel=2)
        return None
    return load_case(found)
