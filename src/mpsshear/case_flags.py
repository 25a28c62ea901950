"""Case metadata from command-line flags, for external data that has no ``case.json``.

Each flag fills one part of the case dict of DESIGN.md; what the flags give is merged over a
case file (``--case``) or the ``case.json`` found next to the snapshots, flags winning. The
grammar (values are SI: m, s, Pa s, kg m-3, rad s-1):

``--viscosity MU`` and ``--density RHO``
    ``fluid.viscosity`` (dynamic, Pa s) and ``fluid.density``.
``--spacing L0``, ``--dimension D``
    ``spacing`` (m) and ``dimension`` (2 or 3).
``--periodic x=0:0.4`` (repeatable)
    ``periodic.x = [0.0, 0.4]``.
``--wall-plane NAME:point=0,0:normal=0,1[:velocity=U,0]`` (repeatable)
    a plane wall, ``normal`` pointing into the fluid, optional translation ``velocity``.
``--wall-cylinder NAME:center=0,0:radius=0.05[:omega=50]`` (repeatable)
    a cylinder wall, optional ``omega`` (rad s-1, counter-clockwise) about its centre.
``--wall-sphere NAME:center=0,0,0:radius=0.1[:velocity=U,V,W]`` (repeatable, 3D)
    a sphere wall, optional translation ``velocity``.
``--kinds type:fluid=0,wall=1,dummy=2``
    the per-particle field holding the kind and the codes of each kind (``wall=1,3`` for two codes).
``--reference poiseuille:accel=0.5,height=0.2``
    the reference flow and its parameters (``taylor_couette:omega=5,inner_radius=0.05,
    outer_radius=0.125,center=0,0``).
``--wall-mesh NAME:PATH[:velocity=U,V][:omega=W:center=X,Y]`` (repeatable)
    a wall given as a mesh file (VTK/VTP/STL/OBJ; lines in 2D, triangles in 3D), estimated at
    sample points on it; PATH relative to the working directory, else to the data folder.
``--body-force GX,GY[,GZ]``
    ``body_force``: the body force per unit mass (acceleration vector, m s-2), e.g. ``0.5,0``.

In every ``key=value`` list, ``:`` and ``,`` both separate items, and an item without ``=``
continues the value before it (so ``center=0,0`` is a list of two numbers).
"""

from __future__ import annotations

import argparse
import copy
from typing import Any

from mpsshear.errors import CaseError

#: flag -> attribute name on the argparse namespace
FLAG_DESTS = {
    "--viscosity": "viscosity",
    "--density": "density",
    "--spacing": "spacing",
    "--dimension": "dimension",
    "--periodic": "periodic",
    "--wall-plane": "wall_plane",
    "--wall-cylinder": "wall_cylinder",
    "--wall-sphere": "wall_sphere",
    "--kinds": "kinds",
    "--reference": "reference",
    "--wall-mesh": "wall_mesh",
    "--body-force": "body_force",
}

#: keys a wall flag accepts, per surface kind
_PLANE_KEYS = {"point", "normal", "velocity"}
_CYLINDER_KEYS = {"center", "radius", "omega", "velocity", "axis"}
_SPHERE_KEYS = {"center", "radius", "velocity"}
_KIND_NAMES = ("fluid", "wall", "dummy")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the case flags (as one argument group) to ``parser``."""
    group = parser.add_argument_group(
        "case metadata as flags",
        "for data without a case file; merged over --case or the case.json next to the snapshots "
        "(see mpsshear.case_flags for the grammar)",
    )
    group.add_argument("--viscosity", type=float, metavar="MU", help="dynamic viscosity of the fluid, Pa s")
    group.add_argument("--density", type=float, metavar="RHO", help="fluid density, kg m-3")
    group.add_argument("--spacing", type=float, metavar="L0", help="initial particle spacing, m")
    group.add_argument("--dimension", type=int, choices=(2, 3), help="spatial dimension of the data")
    group.add_argument("--periodic", action="append", metavar="AXIS=LO:HI", help="periodic axis, e.g. x=0:0.4")
    group.add_argument(
        "--wall-plane", action="append", metavar="NAME:point=X,Y:normal=NX,NY",
        help="a plane wall, normal into the fluid, e.g. bottom:point=0,0:normal=0,1 (optional :velocity=U,V)",
    )
    group.add_argument(
        "--wall-cylinder", action="append", metavar="NAME:center=X,Y:radius=R",
        help="a cylinder wall, e.g. inner:center=0,0:radius=0.05:omega=5 (omega in rad s-1)",
    )
    group.add_argument(
        "--wall-sphere", action="append", metavar="NAME:center=X,Y,Z:radius=R",
        help="a sphere wall (3D), e.g. ball:center=0,0,0:radius=0.1 (optional :velocity=U,V,W)",
    )
    group.add_argument(
        "--kinds", metavar="FIELD:fluid=C,wall=C,dummy=C",
        help="which per-particle field holds the kind and its codes, e.g. type:fluid=0,wall=1",
    )
    group.add_argument(
        "--reference", metavar="FLOW:key=value,...",
        help="the exact flow to compare with, e.g. poiseuille:accel=0.5,height=0.2",
    )
    group.add_argument(
        "--wall-mesh", action="append", metavar="NAME:PATH",
        help="a wall given as a mesh file, e.g. body:rb_data_0_1.vtk (optional :velocity=U,V or :omega=W:center=X,Y)",
    )
    group.add_argument("--body-force", metavar="GX,GY[,GZ]",
                       help="body force per unit mass (acceleration vector), m s-2, e.g. 0.5,0")


def _number(text: str, flag: str, spec: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise CaseError(f"command line {flag} {spec!r}: {text!r} is not a number; give SI numbers such as 0.05") from None


def parse_pairs(text: str, flag: str, spec: str) -> dict[str, list[str]]:
    """Split ``k=v1,v2:k2=v3`` into ``{"k": ["v1", "v2"], "k2": ["v3"]}`` (``:`` and ``,`` both separate)."""
    pairs: dict[str, list[str]] = {}
    last = None
    for token in text.replace(":", ",").split(","):
        token = token.strip()
        if not token:
            continue
        if "=" in token:
            key, value = (part.strip() for part in token.split("=", 1))
            if not key:
                raise CaseError(f"command line {flag} {spec!r}: an item has no key before '='; write key=value")
            pairs[key] = [value] if value else []
            last = key
        elif last is None:
            raise CaseError(f"command line {flag} {spec!r}: {token!r} has no key; write key=value")
        else:
            pairs[last].append(token)
    return pairs


def _head(spec: str, flag: str, what: str) -> tuple[str, str]:
    head, sep, rest = spec.partition(":")
    if not head.strip() or not sep:
        raise CaseError(f"command line {flag} {spec!r}: expected {what}:key=value,...; see `mpsshear analyze --help`")
    return head.strip(), rest


def _vector(values: list[str], flag: str, spec: str, key: str) -> list[float]:
    if len(values) not in (2, 3):
        raise CaseError(f"command line {flag} {spec!r}: {key} needs 2 or 3 comma-separated numbers, got {len(values)}")
    return [_number(v, flag, spec) for v in values]


def _scalar(values: list[str], flag: str, spec: str, key: str) -> float:
    if len(values) != 1:
        raise CaseError(f"command line {flag} {spec!r}: {key} needs one number, got {len(values)}")
    return _number(values[0], flag, spec)


def parse_periodic(spec: str) -> dict[str, list[float]]:
    """``"x=0:0.4"`` -> ``{"x": [0.0, 0.4]}`` [m]."""
    axis, sep, rng = spec.partition("=")
    lo, sep2, hi = rng.partition(":")
    axis = axis.strip()
    if not sep or not sep2 or axis not in ("x", "y", "z"):
        raise CaseError(f"command line --periodic {spec!r}: expected AXIS=LO:HI with AXIS x, y or z, such as x=0:0.4")
    lo_f, hi_f = _number(lo, "--periodic", spec), _number(hi, "--periodic", spec)
    if not hi_f > lo_f:
        raise CaseError(f"command line --periodic {spec!r}: HI must be larger than LO")
    return {axis: [lo_f, hi_f]}


def parse_wall(spec: str, surface: str) -> dict:
    """One ``--wall-plane``/``--wall-cylinder``/``--wall-sphere`` spec -> a case ``walls`` entry."""
    flag = f"--wall-{surface}"
    name, rest = _head(spec, flag, "NAME")
    pairs = parse_pairs(rest, flag, spec)
    allowed = {"plane": _PLANE_KEYS, "cylinder": _CYLINDER_KEYS, "sphere": _SPHERE_KEYS}[surface]
    unknown = sorted(set(pairs) - allowed)
    if unknown:
        raise CaseError(f"command line {flag} {spec!r}: unknown key {unknown[0]!r}; use {', '.join(sorted(allowed))}")
    if surface == "plane":
        missing = [k for k in ("point", "normal") if k not in pairs]
        if missing:
            raise CaseError(f"command line {flag} {spec!r}: {missing[0]} is missing; give point=X,Y and normal=NX,NY")
        geometry = {"point": _vector(pairs["point"], flag, spec, "point"),
                    "normal": _vector(pairs["normal"], flag, spec, "normal")}
    else:
        missing = [k for k in ("center", "radius") if k not in pairs]
        if missing:
            raise CaseError(f"command line {flag} {spec!r}: {missing[0]} is missing; give center="
                            f"{'X,Y,Z' if surface == 'sphere' else 'X,Y'} and radius=R")
        geometry = {"center": _vector(pairs["center"], flag, spec, "center"),
                    "radius": _scalar(pairs["radius"], flag, spec, "radius")}
        if "axis" in pairs:
            geometry["axis"] = _vector(pairs["axis"], flag, spec, "axis")
    wall: dict[str, Any] = {"name": name, "surface": {surface: geometry}}
    motion: dict[str, Any] = {}
    if "velocity" in pairs:
        motion["velocity"] = _vector(pairs["velocity"], flag, spec, "velocity")
    if "omega" in pairs:
        motion["angular_velocity"] = _scalar(pairs["omega"], flag, spec, "omega")
        motion["center"] = list(geometry["center"])
    if motion:
        wall["motion"] = motion
    return wall


def parse_wall_mesh(spec: str) -> dict:
    """One ``--wall-mesh NAME:PATH[:velocity=U,V][:omega=W:center=X,Y]`` spec -> a case ``walls`` entry."""
    from pathlib import Path

    name, rest = _head(spec, "--wall-mesh", "NAME")
    path, _, keys = rest.partition(":")
    if not path.strip() or "=" in path:
        raise CaseError(f"command line --wall-mesh {spec!r}: the mesh path is missing; give NAME:PATH, e.g. body:body.stl")
    pairs = parse_pairs(keys, "--wall-mesh", spec) if keys else {}
    unknown = sorted(set(pairs) - {"velocity", "omega", "center"})
    if unknown:
        raise CaseError(f"command line --wall-mesh {spec!r}: unknown key {unknown[0]!r}; use center, omega, velocity")
    here = Path(path.strip())
    wall: dict[str, Any] = {"name": name, "surface": {"mesh": str(here.resolve()) if here.exists() else str(here)}}
    motion: dict[str, Any] = {}
    if "velocity" in pairs:
        motion["velocity"] = _vector(pairs["velocity"], "--wall-mesh", spec, "velocity")
    if "omega" in pairs:
        motion["angular_velocity"] = _scalar(pairs["omega"], "--wall-mesh", spec, "omega")
    if "center" in pairs:
        motion["center"] = _vector(pairs["center"], "--wall-mesh", spec, "center")
    if motion:
        wall["motion"] = motion
    return wall


def parse_kinds(spec: str) -> dict:
    """``"type:fluid=0,wall=1,dummy=2"`` -> ``{"field": "type", "fluid": [0], "wall": [1], "dummy": [2]}``."""
    field, rest = _head(spec, "--kinds", "FIELD")
    pairs = parse_pairs(rest, "--kinds", spec)
    unknown = sorted(set(pairs) - set(_KIND_NAMES))
    if unknown:
        raise CaseError(f"command line --kinds {spec!r}: unknown kind {unknown[0]!r}; use fluid, wall and dummy")
    if "fluid" not in pairs or "wall" not in pairs:
        raise CaseError(f"command line --kinds {spec!r}: give the codes of both fluid and wall, e.g. type:fluid=0,wall=1")
    kinds: dict[str, Any] = {"field": field}
    for name in _KIND_NAMES:
        codes = []
        for value in pairs.get(name, []):
            try:
                codes.append(int(value))
            except ValueError:
                raise CaseError(f"command line --kinds {spec!r}: kind code {value!r} is not an integer") from None
        kinds[name] = codes
    return kinds


def parse_reference(spec: str) -> dict:
    """``"poiseuille:accel=0.5,height=0.2"`` -> ``{"flow": "poiseuille", "accel": 0.5, "height": 0.2}``."""
    flow, rest = _head(spec, "--reference", "FLOW")
    reference: dict[str, Any] = {"flow": flow}
    for key, values in parse_pairs(rest, "--reference", spec).items():
        numbers = [_number(v, "--reference", spec) for v in values]
        if not numbers:
            raise CaseError(f"command line --reference {spec!r}: {key} has no value")
        reference[key] = numbers[0] if len(numbers) == 1 else numbers
    return reference


def case_from_flags(args: argparse.Namespace) -> dict:
    """The partial case dict the flags on ``args`` give (``{}`` when none is set)."""
    get = lambda name: getattr(args, name, None)  # noqa: E731
    case: dict[str, Any] = {}
    fluid = {k: get(k) for k in ("density", "viscosity") if get(k) is not None}
    if fluid:
        case["fluid"] = fluid
    if get("spacing") is not None:
        case["spacing"] = float(get("spacing"))
    if get("dimension") is not None:
        case["dimension"] = int(get("dimension"))
    if get("periodic"):
        case["periodic"] = {}
        for spec in get("periodic"):
            case["periodic"].update(parse_periodic(spec))
    walls = [parse_wall(s, "plane") for s in get("wall_plane") or []]
    walls += [parse_wall(s, "cylinder") for s in get("wall_cylinder") or []]
    walls += [parse_wall(s, "sphere") for s in get("wall_sphere") or []]
    walls += [parse_wall_mesh(s) for s in get("wall_mesh") or []]
    if walls:
        names = [w["name"] for w in walls]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup:
            raise CaseError(f"command line --wall-*: wall name {dup!r} is given twice; give each wall its own name")
        case["walls"] = walls
    if get("kinds"):
        case["kinds"] = parse_kinds(get("kinds"))
    if get("reference"):
        case["reference"] = parse_reference(get("reference"))
    if get("body_force"):
        spec = get("body_force")
        case["body_force"] = [_number(v, "--body-force", spec) for v in spec.replace(":", ",").split(",") if v.strip()]
    return case


def merge_case(base: dict | None, overrides: dict) -> dict | None:
    """``base`` with the flag values of ``overrides`` laid over it (``fluid``/``periodic`` key by key,
    ``walls``, ``kinds`` and ``reference`` replaced whole); None when both are empty."""
    if not overrides:
        return copy.deepcopy(base) if base else None
    merged = copy.deepcopy(base) if base else {}
    for key, value in overrides.items():
        if key in ("fluid", "periodic") and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = copy.deepcopy(value)
    merged.setdefault("schema", "mpsshear-case/1")
    return merged


#: the grammar of every case flag with an example, for the ``--help`` of the commands that take them
HELP_EPILOG = """case flags (values in SI units: m, s, Pa s, kg m-3, rad s-1):
  --viscosity 1.412 --density 1260       fluid.viscosity (dynamic) and fluid.density
  --spacing 0.01 --dimension 2           particle spacing and dimension
  --periodic x=0:0.4                     a periodic axis (repeat the flag for more axes)
  --wall-plane NAME:point=X,Y:normal=NX,NY[:velocity=U,V]
      e.g. bottom:point=0,0:normal=0,1   normal into the fluid (repeat for more walls)
  --wall-cylinder NAME:center=X,Y:radius=R[:omega=W][:velocity=U,V][:axis=AX,AY,AZ]
      e.g. inner:center=0,0:radius=0.05:omega=5   (3D cylinders need axis=0,0,1, any direction)
  --wall-sphere NAME:center=X,Y,Z:radius=R[:velocity=U,V,W]
      e.g. ball:center=0,0,0:radius=0.1  a sphere wall (3D only)
  --wall-mesh NAME:PATH[:velocity=U,V][:omega=W:center=X,Y]
      e.g. body:rb_data_0_1.vtk          a wall given as a mesh (VTK/VTP/STL/OBJ; lines in 2D, triangles in 3D)
  --kinds FIELD:fluid=C,wall=C[,dummy=C]
      e.g. type:fluid=0,wall=1,2,dummy=3 (several codes per kind: wall=1,2)
  --body-force GX,GY[,GZ]                the body force per unit mass, m s-2, e.g. 0.5,0
  --reference FLOW:key=value,...         the exact flow to compare with:
      poiseuille:accel=A,height=H[,y0=Y0]          body force A [m s-2] along x, walls at y0 and y0+H
      couette:speed=U,height=H[,y0=Y0]             top wall moving at U along x
      stokes_first:speed=U[,y0=Y0]                 plate at y0 started at U along x
      taylor_couette:omega=W,inner_radius=R1,outer_radius=R2[,center=X,Y]   inner cylinder turning at W
      all: [start=T0] (default 0); y0, height, center and the radii default to the declared walls
In key=value lists ':' and ',' both separate items; an item without '=' continues the value before it."""


def add_reading_arguments(parser: argparse.ArgumentParser) -> None:
    """``--case``, ``--schema`` and ``--times`` for a command that reads snapshots (``info``,
    ``analyze``).

    ``--schema`` is a solver table's name or the path of a user's TOML alias table; ``--times`` a
    file of snapshot times [s] (one per snapshot, or ``number,time`` rows; see ``mpsshear.io.times``).
    """
    parser.add_argument("--case", metavar="FILE", help="case metadata (JSON); default: the case.json next to the snapshots")
    parser.add_argument("--schema", metavar="NAME|PATH.toml",
                        help="solver field-alias table: a known name (e.g. dualsphysics) or your own TOML table")
    parser.add_argument("--times", metavar="FILE", dest="snapshot_times",
                        help="snapshot times [s]: one per line in file order, or number,time rows (file number, time)")
