"""Solver conventions as data: the alias tables of ``data_schemas/solvers/*.toml`` and their use.

``choose_table`` sniffs which solver wrote a file from its array names and file name (scores, no
array read); ``extract`` applies one table to a :class:`RawSnapshot` (velocity, kind, standard
names); ``build_snapshot`` merges the parts of one time step and makes the data-model Dataset.
Every rule lives in the tables; this module only interprets them.
"""

from __future__ import annotations

import json
import re
import tomllib
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import numpy as np
import xarray as xr

from mpsshear.datamodel import DUMMY, FLUID, KIND_CODES, OTHER, WALL, snapshot_dataset
from mpsshear.errors import InputError
from mpsshear.io.raw import RawSnapshot

#: FieldData names that hold the snapshot time [s], in order of preference.
TIME_FIELDS = ("TimeValue", "TIME", "Time", "time")
_KIND_BY_NAME = {"fluid": FLUID, "wall": WALL, "dummy": DUMMY}
_AXIS_NAMES = "xyz"


@lru_cache(maxsize=1)
def load_tables() -> dict[str, dict]:
    """All alias tables by name (read once from the installed ``data_schemas/solvers``)."""
    tables = {}
    for entry in sorted(resources.files("mpsshear.data_schemas").joinpath("solvers").iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            table = tomllib.loads(entry.read_text(encoding="utf-8"))
            tables[table["name"]] = table
    return tables


def load_table_file(path) -> dict:
    """A user's alias table from a TOML file in the format of ``data_schemas/solvers/*.toml``.

    It needs ``name`` and ``[fields] velocity`` (or ``[velocity_components] names``), and a way to
    tell the kinds (``[kinds]``, ``[file_kinds]``, or a case file's ``kinds``). The table records
    its file as ``source_path``.
    """
    from pathlib import Path

    path = Path(path)
    if not path.is_file():
        raise InputError(f"--schema {path}: no such file; give a solver name or the path of a TOML alias table")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: not a valid TOML alias table ({error}); fix the syntax (see data_schemas/solvers/*.toml)") from None
    fields_ = table.get("fields")
    if not isinstance(fields_, dict) or not (fields_.get("velocity") or table.get("velocity_components", {}).get("names")):
        raise InputError(f"{path}: the table has no [fields] velocity = [...] list; name the velocity array(s) "
                         "(see data_schemas/solvers/*.toml)")
    for key, value in fields_.items():
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise InputError(f"{path}: [fields] {key} must be a list of array names, e.g. {key} = [\"{key}\"]")
    kinds = table.get("kinds")
    if kinds is not None and not (isinstance(kinds, dict) and isinstance(kinds.get("field"), str)):
        raise InputError(f"{path}: [kinds] needs field = \"<array name>\" and fluid/wall/dummy code lists")
    table.setdefault("name", path.stem)
    table["source_path"] = str(path.resolve())
    return table


def get_table(name: str) -> dict:
    """The table called ``name``, or loaded from ``name`` when it is a ``.toml`` path; an
    InputError listing the known names otherwise."""
    if str(name).lower().endswith(".toml") or "/" in str(name):
        return load_table_file(name)
    tables = load_tables()
    if name not in tables:
        raise InputError(f"schema={name!r} is not a known solver table; use one of {', '.join(sorted(tables))} "
                         "or the path of your own TOML table (--schema PATH.toml)")
    return tables[name]


def misfit(table: dict, components: dict[str, int]) -> str | None:
    """Why the table's velocity or kind fields do not fit the arrays' shapes (None when they fit)."""
    aliases = [n for n in table.get("fields", {}).get("velocity", []) if n in components]
    parts = [n for n in table.get("velocity_components", {}).get("names", [])[:2] if n in components]
    vector_ok = any(components[n] in (2, 3) for n in aliases)
    parts_ok = len(parts) == 2 and all(components[n] == 1 for n in parts)
    if (aliases or parts) and not (vector_ok or parts_ok):
        if aliases and components[aliases[0]] == 1:
            return f"the velocity array {aliases[0]!r} has 1 component (a magnitude, not a vector)"
        if aliases:
            return f"the velocity array {aliases[0]!r} has {components[aliases[0]]} components, but a velocity has 2 or 3"
        wrong = next(n for n in parts if components[n] != 1)
        return f"{wrong!r} has {components[wrong]} components where {table['name']} has one velocity component per array"
    kind_field = table.get("kinds", {}).get("field")
    if kind_field in components and components[kind_field] != 1:
        return f"the kind array {kind_field!r} has {components[kind_field]} components, not 1"
    return None


def fits(table: dict, names: list[str], components: dict[str, int] | None) -> bool:
    """Whether the table's velocity and kind fields fit the arrays' shapes (components per name).

    Without ``components`` (not known) every table fits. A velocity alias must have 2 or 3
    components, velocity component arrays and the kind array 1.
    """
    return not components or misfit(table, components) is None


def score(table: dict, names: list[str], file_name: str) -> int:
    """How well ``names`` (array names) and ``file_name`` fit ``table``; 0 means not at all."""
    sniff = table.get("sniff", {})
    if not sniff.get("enabled", True):
        return 0
    present = set(names)
    if any(n not in present for n in sniff.get("all_of", [])) or any(n in present for n in sniff.get("none_of", [])):
        return 0
    value = 4 * len(sniff.get("all_of", [])) + sum(n in present for n in sniff.get("any_of", []))
    kinds = table.get("kinds", {})
    if kinds.get("field") in present:
        value += 2
    if value and sniff.get("file_name") and re.search(sniff["file_name"], file_name):
        value += 3
    return value


def choose_table(names: list[str], file_name: str, path: str, *, schema: str | None, case_kinds: dict | None,
                 components: dict[str, int] | None = None) -> dict:
    """The table for a file with array ``names``: ``schema`` if given, else the best sniff among
    the tables whose fields fit the arrays' ``components`` (per name, when known).

    No match falls back to the ``generic`` table when the case names the kinds; otherwise, like
    a tie between tables, it is an InputError that lists the arrays and names the fix.
    """
    if schema:
        return get_table(schema)
    scores = sorted(((score(t, names, file_name) if fits(t, names, components) else 0, n)
                     for n, t in load_tables().items()), reverse=True)
    best = [n for s, n in scores if s and s == scores[0][0]]
    if components:
        found = ", ".join(f"{n!r}({components.get(n, '?')})" for n in names) or "none"
    else:
        found = ", ".join(repr(n) for n in names) or "none"
    if len(best) == 1:
        return load_tables()[best[0]]
    if case_kinds:
        return load_tables()["generic"]
    known = ", ".join(sorted(n for n in load_tables() if n != "generic"))
    by_name = sorted(((score(t, names, file_name), n) for n, t in load_tables().items()), reverse=True)
    if not best and components and by_name[0][0] and [s for s, _ in by_name].count(by_name[0][0]) == 1:
        name = by_name[0][1]
        raise InputError(
            f"{path}: the array names fit {name} but not their shapes: {misfit(load_tables()[name], components)}; "
            "export the velocity vector (NumberOfComponents 3) or give your own table with --schema PATH.toml"
        )
    if best:
        raise InputError(
            f"{path}: the layout fits several solvers ({', '.join(best)}; arrays found: {found}); "
            "choose one with schema=/--schema"
        )
    raise InputError(
        f"{path}: no known solver layout fits the arrays found ({found}, components in brackets); give your own "
        f"alias table with --schema PATH.toml (format of data_schemas/solvers/*.toml), a known one (--schema "
        f"{known.replace(', ', '|')}), or --kinds FIELD:fluid=C,wall=C"
    )


@dataclass
class Part:
    """One file's particles after applying a table: arrays (N, 3) or (N,) or (N, k)."""

    path: str
    points: np.ndarray
    velocity: np.ndarray
    kind: np.ndarray
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    time: float | None = None


def _sanitize(name: str) -> str:
    return re.sub(r"\W+", "_", name.strip()).strip("_") or "array"


def _map_kind(values: np.ndarray, spec: dict) -> np.ndarray:
    values = np.asarray(values).reshape(-1)
    out = np.full(values.shape[0], OTHER, dtype=np.int8)
    for kind_name, code in _KIND_BY_NAME.items():
        codes = spec.get(kind_name) or []
        if codes:
            out[np.isin(values, np.asarray(codes))] = code
    return out


def _kind(raw: RawSnapshot, table: dict, prefix: str, case_kinds: dict | None) -> tuple[np.ndarray, str | None]:
    """Kind codes (N,) int8 and the array they came from (None when from the file name)."""
    named = (case_kinds or {}).get("field")
    if named and named not in raw.arrays and (table.get("kinds") or {}).get("field") in raw.arrays:
        # the user named a kind array this file lacks: never fall back silently to the table's
        raise InputError(
            f"{raw.path}: the kind array {named!r} named by the case/--kinds is missing (arrays found: "
            f"{raw.describe_arrays()}); name one of them in 'kinds' (--kinds FIELD:fluid=C,wall=C)"
        )
    for spec in (case_kinds, table.get("kinds")):
        if spec and spec.get("field") in raw.arrays:
            return _map_kind(raw.arrays[spec["field"]], spec), spec["field"]
    rules = table.get("file_kinds")
    if rules:
        for kind_name in ("fluid", "wall", "dummy"):
            if rules.get(kind_name) and re.search(rules[kind_name], prefix):
                return np.full(raw.n_points, _KIND_BY_NAME[kind_name], np.int8), None
        if rules.get("default"):
            return np.full(raw.n_points, KIND_CODES[rules["default"]], np.int8), None
    wanted = (case_kinds or {}).get("field") or table.get("kinds", {}).get("field")
    what = f"the kind array {wanted!r} is missing" if wanted else "no array or file name gives the particle kinds"
    raise InputError(
        f"{raw.path}: {what} (arrays found: {raw.describe_arrays()}); give a case file whose 'kinds' "
        "names the kind array and its fluid/wall/dummy values, or pass schema=/--schema"
    )


def _velocity(raw: RawSnapshot, table: dict) -> tuple[np.ndarray, list[str]]:
    """Velocity (N, 3) [m/s] and the source array names."""
    aliases = table.get("fields", {}).get("velocity", [])
    misfit = None  # (name, components) of an alias present with the wrong shape
    for name in aliases:
        if name in raw.arrays:
            value = np.asarray(raw.arrays[name])
            if value.ndim == 2 and value.shape[1] in (2, 3):
                if value.shape[1] == 2:
                    value = np.column_stack([value, np.zeros(value.shape[0], value.dtype)])
                return value, [name]
            misfit = misfit or (name, 1 if value.ndim == 1 else int(np.prod(value.shape[1:])))
    components = table.get("velocity_components", {}).get("names", [])
    if components and all(c in raw.arrays for c in components[:2]):
        cols = [np.asarray(raw.arrays[c]).reshape(-1) for c in components if c in raw.arrays]
        while len(cols) < 3:
            cols.append(np.zeros_like(cols[0]))
        return np.column_stack(cols), [c for c in components if c in raw.arrays]
    if misfit and misfit[1] == 1:
        raise InputError(
            f"{raw.path}: the velocity array {misfit[0]!r} has 1 component (a magnitude, not a vector); "
            "export the velocity vector (NumberOfComponents 3)"
        )
    if misfit:
        raise InputError(
            f"{raw.path}: the velocity array {misfit[0]!r} has {misfit[1]} components, but a velocity has 2 or 3; "
            "export the velocity vector (NumberOfComponents 3) or give the right array with --schema PATH.toml"
        )
    looked = ", ".join(repr(a) for a in aliases + components) or "none"
    raise InputError(
        f"{raw.path}: no velocity array (looked for {looked}; arrays found: {raw.describe_arrays()}); "
        "export the velocity vector or pass schema=/--schema naming the solver whose names fit"
    )


def file_time(raw: RawSnapshot) -> float | None:
    """The time [s] stored in the file's FieldData, if any."""
    for name in TIME_FIELDS:
        if name in raw.field_data and np.size(raw.field_data[name]):
            return float(np.asarray(raw.field_data[name]).reshape(-1)[0])
    return None


def extract(raw: RawSnapshot, table: dict, *, prefix: str, case_kinds: dict | None) -> Part:
    """Apply ``table`` to one file: velocity, kind and data-model names for known arrays."""
    velocity, used = _velocity(raw, table)
    kind, kind_field = _kind(raw, table, prefix, case_kinds)
    rename = {}
    for std, aliases in table.get("fields", {}).items():
        if std == "velocity":
            continue
        for alias in aliases:
            if alias in raw.arrays and alias not in used:
                rename[alias] = std
                break
    arrays = {}
    dropped = set(table.get("drop", []))
    for name, value in raw.arrays.items():
        if name in used or name in dropped:
            continue
        key = rename.get(name) or _sanitize(name)
        if key in ("kind", "position", "velocity") or (name == kind_field and key == "kind"):
            continue
        if key in arrays:
            key = f"{key}_{_sanitize(name)}"
        arrays[key] = np.asarray(value)
    return Part(raw.path, np.asarray(raw.points), velocity, kind, arrays, file_time(raw))


def _merge(parts: list[Part]) -> Part:
    if len(parts) == 1:
        return parts[0]
    names = list(dict.fromkeys(k for p in parts for k in p.arrays))
    arrays = {}
    for name in names:
        shapes = [p.arrays[name].shape[1:] for p in parts if name in p.arrays]
        tail = shapes[0]
        chunks = []
        for p in parts:
            value = p.arrays.get(name)
            if value is None or value.shape[1:] != tail:
                value = np.full((p.points.shape[0],) + tail, np.nan)
            chunks.append(value)
        arrays[name] = np.concatenate(chunks)
    times = [p.time for p in parts if p.time is not None]
    return Part(
        " + ".join(p.path for p in parts),
        np.concatenate([p.points for p in parts]),
        np.concatenate([p.velocity for p in parts]),
        np.concatenate([p.kind for p in parts]),
        arrays,
        times[0] if times else None,
    )


def _axes(points: np.ndarray, table: dict, dimension: int | None, path: str) -> list[int]:
    """Indices of the file's coordinate columns that become the data model's x, y[, z]."""
    if points.shape[0] == 0:
        return [0, 1, 2] if dimension == 3 else [0, 1]
    flat = [bool(np.all(points[:, i] == points[0, i])) for i in range(3)]
    if dimension == 3:
        return [0, 1, 2]
    if flat[2]:
        return [0, 1]
    if table.get("plane_2d") == "xz" and flat[1]:
        return [0, 2]
    if dimension == 2:
        if flat[1]:
            return [0, 2]
        if flat[0]:
            return [1, 2]
        raise InputError(
            f"{path}: the case says dimension 2 but the particles spread along x, y and z; "
            "set 'dimension': 3 in the case file"
        )
    return [0, 1, 2]


#: [file length unit] beyond this, squared distances between particles overflow float64
MAX_COORDINATE = 1e150


def _check_positions(points: np.ndarray, where: str) -> None:
    """NaN/inf or absurdly large coordinates are a damaged file, not particles to analyse."""
    with np.errstate(invalid="ignore", over="ignore"):
        if np.isfinite(np.sum(points)) and float(np.max(np.abs(points))) <= MAX_COORDINATE:
            return  # fast path: one pass for the sum, one for the maximum
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        first = int(np.flatnonzero(~finite)[0])
        raise InputError(
            f"{where}: {int((~finite).sum())} particle positions are NaN or infinite (the first is particle {first}); "
            "the file is damaged, re-export it"
        )
    raise InputError(
        f"{where}: particle coordinates reach {float(np.max(np.abs(points))):.3g}, beyond {MAX_COORDINATE:g} "
        "(distances would overflow); check the file's length unit or re-export it"
    )


def nonfinite_counts(ds: xr.Dataset) -> dict[str, int]:
    """Number of NaN/inf values per floating variable (only those with any)."""
    out = {}
    for name, var in ds.data_vars.items():
        if np.issubdtype(var.dtype, np.floating):
            values = var.values
            with np.errstate(over="ignore", invalid="ignore"):
                if np.isfinite(np.sum(values)):  # fast path: a finite sum means no NaN/inf
                    continue
            count = int(values.size - np.count_nonzero(np.isfinite(values)))
            if count:
                out[name] = count
    return out


def walls_as_geometry(case: dict | None) -> bool:
    """True when the case declares walls and every one as geometry (``surface``: plane, cylinder, sphere
    or mesh), so a snapshot needs no wall particles (fluid-only output, e.g. SPlisHSPlasH)."""
    walls = (case or {}).get("walls") or []
    return bool(walls) and all(
        isinstance(w.get("surface"), dict) and any(k in w["surface"] for k in ("plane", "cylinder", "sphere", "mesh"))
        for w in walls
    )


def build_snapshot(
    parts: list[Part],
    table: dict,
    *,
    time: float,
    time_source: str,
    source_format: str,
    case: dict | None,
    check: bool = True,
) -> xr.Dataset:
    """Merge the parts of one time step into a one-snapshot data-model Dataset.

    With ``check`` a snapshot without fluid or without wall particles is an InputError (no wall
    particles is fine when :func:`walls_as_geometry` holds for the case); a snapshot with no
    particles always is. NaN/inf values are kept, counted in the attrs
    (``nonfinite_counts``, JSON) and reported with a warning.
    """
    merged = _merge(parts)
    files = [p.path for p in parts]
    where = files[0] if len(files) == 1 else " + ".join(files)
    n = merged.points.shape[0]
    if n == 0:
        raise InputError(f"{where}: the snapshot holds 0 particles; check the export or remove the file")
    _check_positions(merged.points, where)
    dimension = case.get("dimension") if case else None
    axes = _axes(merged.points, table, dimension, where)
    take = slice(0, len(axes)) if axes in ([0, 1], [0, 1, 2]) else axes  # a view where possible
    arrays = {}
    for name, value in merged.arrays.items():
        if value.ndim == 2 and value.shape[1] == 3 and len(axes) == 2:
            value = value[:, take]
        arrays[name] = value
    kind = merged.kind
    if check:
        for code, label in ((FLUID, "fluid"), (WALL, "wall")):
            if code == WALL and walls_as_geometry(case):
                continue  # estimated at surface sample points (mpsshear.estimators.geometry_walls), no particles needed
            if not np.any(kind == code):
                counts = {k: int(np.sum(kind == c)) for k, c in KIND_CODES.items() if np.any(kind == c)}
                raise InputError(
                    f"{where}: no {label} particles (kinds found: {counts}); include the {label} files "
                    "of this time step or give a case file whose 'kinds' names the right values"
                )
    attrs = {
        "source_format": source_format,
        "solver": table["name"],
        "time_source": time_source,
        "wall_surface_offset_spacings": float(table.get("wall_surface_offset_spacings", 0.0)),
        "file_axes": " ".join(_AXIS_NAMES[i] for i in axes),
        "files": files,
        "skipped": [],
    }
    ds = snapshot_dataset(
        merged.points[:, take], merged.velocity[:, take], kind, time, arrays=arrays, attrs=attrs, case=case
    )
    counts = nonfinite_counts(ds)
    ds.attrs["nonfinite_counts"] = json.dumps(counts)
    if counts:
        warnings.warn(f"{where}: NaN/inf values kept: {counts}", stacklevel=3)
    return ds
