"""Snapshot series: list (cheap), read one, iterate lazily, or open all as one Dataset.

A series is a ``.pvd`` collection, a folder of numbered files (ordered by number: ``_9`` before
``_10``; files sharing a number are the parts of one time step, e.g. DualSPHysics
``PartFluid_0001.vtk`` + ``PartBound_0001.vtk``), or one file. :class:`SnapshotRef` describes
one time step without reading it; it is picklable, so dask can ship it to workers, and reading
it needs nothing but the ref.
"""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
import xarray as xr

from mpsshear.case import resolve_case
from mpsshear.datamodel import OTHER, set_variable_meta
from mpsshear.errors import InputError
from mpsshear.io import pvd, registry, solvers

_NUMBERED = re.compile(r"^(?P<prefix>.*?)(?P<num>\d+(?:\.\d+)?)$")


@dataclass(frozen=True)
class SnapshotRef:
    """One time step of a series, not yet read.

    ``files``: every file of the time step (absolute paths); ``time`` [s] from the ``.pvd`` when
    known; ``number``: the file number; ``schema``: the solver table used; ``case``: the
    normalised case dict (or None).
    """

    files: tuple[str, ...]
    time: float | None = None
    number: int | None = None
    schema: str | None = "generic"  # None: sniff from the arrays when read
    case: dict | None = field(default=None, compare=False, hash=False)


def _split_name(path: str) -> tuple[str, str | None]:
    """(prefix, number token) of a file name without its extension."""
    stem = Path(path).name[: -len(Path(path).suffix)] if Path(path).suffix else Path(path).name
    match = _NUMBERED.match(stem)
    if not match:
        return stem, None
    return match.group("prefix"), match.group("num")


def file_prefix(path: str) -> str:
    """The file name without extension and snapshot number (``PartFluid``, ``case_fluid``)."""
    return _split_name(path)[0].rstrip("_-. ") or Path(path).stem


def _as_number(token: str | None) -> int | None:
    return int(token) if token is not None and token.isdigit() else None


def _folder_groups(folder: Path) -> list[tuple[tuple[str, ...], int | None]]:
    files = sorted(str(p.resolve()) for p in folder.iterdir() if p.is_file() and registry.is_snapshot_file(p))
    if not files:
        known = ", ".join(sorted(registry.BY_EXTENSION) + list(registry.SERIES_EXTENSIONS))
        raise InputError(f"{folder}: the folder holds no snapshot files ({known}); point mpsshear at the folder the solver wrote")
    groups: dict[float, list[str]] = {}
    tokens: dict[float, str] = {}
    loose = []
    for path in files:
        _, token = _split_name(path)
        if token is None:
            loose.append(path)
            continue
        key = float(token)
        groups.setdefault(key, []).append(path)
        tokens[key] = token
    if not groups:
        if len(loose) > 1:
            raise InputError(
                f"{folder}: {len(loose)} snapshot files but none carries a number in its name; "
                "open one file, or number them (<name>_<n>.vtu), or write a .pvd"
            )
        return [((loose[0],), None)]
    if loose:
        warnings.warn(f"{folder}: files without a snapshot number ignored: {[Path(p).name for p in loose]}", stacklevel=3)
    return [(tuple(groups[k]), _as_number(tokens[k])) for k in sorted(groups)]


def _pvd_groups(path: Path) -> list[tuple[tuple[str, ...], int | None, float | None]]:
    out: list[tuple[list[str], int | None, float | None]] = []
    for time, _part, file_path in pvd.entries(str(path)):
        if out and time is not None and out[-1][2] == time:
            out[-1][0].append(file_path)
        else:
            out.append(([file_path], _as_number(_split_name(file_path)[1]), time))
    return [(tuple(files), number, time) for files, number, time in out]


def _names_of(files: tuple[str, ...]) -> list[str]:
    names: list[str] = []
    for path in files:
        try:
            names += registry.reader_for(path).array_names(path)
        except (OSError, ValueError):
            continue
    return list(dict.fromkeys(names))


def list_snapshots(path, *, case=None, schema: str | None = None) -> list[SnapshotRef]:
    """The time steps of a file, folder or ``.pvd``, in order, without reading any array.

    ``case`` is a path or dict in the case-metadata shape (a ``case.json`` beside the data is
    used otherwise); ``schema`` forces a solver table by name.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{path}: no such file or folder; check the path")
    case_dict = resolve_case(case, p)
    if schema is not None:
        solvers.get_table(schema)
    if p.is_dir():
        pvds = sorted(q for q in p.iterdir() if q.suffix.lower() == ".pvd")
        if len(pvds) > 1:
            raise InputError(f"{p}: the folder holds several .pvd collections ({', '.join(q.name for q in pvds)}); open one of them")
        groups = _pvd_groups(pvds[0]) if pvds else [(f, n, None) for f, n in _folder_groups(p)]
    elif p.suffix.lower() in registry.SERIES_EXTENSIONS:
        groups = _pvd_groups(p)
    else:
        registry.reader_for(p)
        resolved = str(p.resolve())
        groups = [((resolved,), _as_number(_split_name(resolved)[1]), None)]
    kinds = case_dict.get("kinds") if case_dict else None
    table_name = schema
    if table_name is None:
        for files, _, _ in groups:
            if all(Path(f).is_file() for f in files):
                names = _names_of(files)
                if names:
                    table_name = solvers.choose_table(names, Path(files[0]).name, files[0], schema=None, case_kinds=kinds)["name"]
                    break
        if table_name is None:
            table_name = "generic"
    return [SnapshotRef(files, time, number, table_name, case_dict) for files, number, time in groups]


class DamagedFileError(InputError):
    """A file of a series cannot be read at all (missing, truncated, garbage): skippable."""


def _read_file(path: str):
    if not Path(path).is_file():
        raise DamagedFileError(f"{path}: file not found (listed in the series); restore it or remove it from the .pvd")
    try:
        return registry.reader_for(path).read(path)
    except InputError as error:
        raise DamagedFileError(str(error)) from None
    except (SystemExit, Exception) as error:  # any reader failure is bad input, with its reason
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise DamagedFileError(f"{path}: the file is damaged or unreadable ({reason}); re-export it") from None


def read_snapshot(ref: SnapshotRef, *, check: bool = True) -> xr.Dataset:
    """Read one time step (all its files) as a one-snapshot data-model Dataset.

    The time comes from the file's FieldData (``TimeValue``/``TIME``/``Time``), else the ``.pvd``,
    else the file number; ``attrs['time_source']`` says which. With ``check`` (default), a
    snapshot without fluid or wall particles is an InputError.
    """
    kinds = ref.case.get("kinds") if ref.case else None
    raws = [_read_file(f) for f in ref.files]
    if ref.schema is None:
        names = list(dict.fromkeys(n for raw in raws for n in raw.arrays))
        table = solvers.choose_table(names, Path(ref.files[0]).name, ref.files[0], schema=None, case_kinds=kinds)
    else:
        table = solvers.get_table(ref.schema)
    parts = [solvers.extract(raw, table, prefix=file_prefix(raw.path), case_kinds=kinds) for raw in raws]
    times = [p.time for p in parts if p.time is not None]
    if times:
        time, source = times[0], "file"
    elif ref.time is not None:
        time, source = ref.time, "pvd"
    elif ref.number is not None:
        time, source = float(ref.number), "file_number"
    else:
        time, source = 0.0, "none"
    formats = "+".join(dict.fromkeys(r.format for r in raws))
    ds = solvers.build_snapshot(
        parts, table, time=time, time_source=source, source_format=formats, case=ref.case, check=check
    )
    ds.attrs["files"] = list(ref.files)
    return ds


def iter_snapshots(path, *, case=None, schema: str | None = None, check: bool = True) -> Iterator[xr.Dataset]:
    """Yield the snapshots of a series one at a time (one in memory at a time).

    A damaged snapshot (a file that cannot be read) among several is skipped with a warning; every yielded Dataset lists the
    skips so far in ``attrs['skipped']`` (``"path: reason"``). A lone snapshot that fails, or a
    series where all fail, raises. 2D and 3D snapshots mixed in one series raise.
    """
    refs = list_snapshots(path, case=case, schema=schema)
    skipped: list[str] = []
    first = None  # (dimension, first file) of the first snapshot read; not the snapshot itself
    for ref in refs:
        try:
            ds = read_snapshot(ref, check=check)
        except DamagedFileError as error:
            if len(refs) == 1:
                raise
            skipped.append(str(error))
            warnings.warn(f"snapshot skipped: {error}", stacklevel=2)
            continue
        if first is None:
            first = (ds.attrs["dimension"], ref.files[0])
        elif ds.attrs["dimension"] != first[0]:
            raise InputError(
                f"{ref.files[0]}: the snapshot is {ds.attrs['dimension']}D but {first[1]} is "
                f"{first[0]}D; keep one dimension per series (separate the files)"
            )
        ds.attrs["skipped"] = list(skipped)
        yield ds
        del ds  # hold no snapshot while reading the next
    if first is None:
        raise InputError(f"{path}: none of the {len(refs)} snapshots can be read; the first fails with: {skipped[0]}")


def _stack(snapshots: list[xr.Dataset]) -> xr.Dataset:
    """Concatenate one-snapshot Datasets along time, padding particles (NaN, kind = other)."""
    n_max = max(ds.sizes["particle"] for ds in snapshots)
    names = list(dict.fromkeys(k for ds in snapshots for k in ds.data_vars))
    data_vars = {}
    for name in names:
        model = next(ds[name] for ds in snapshots if name in ds.data_vars)
        tail = model.shape[2:]
        ragged = any(name not in ds.data_vars or ds.sizes["particle"] < n_max for ds in snapshots)
        if name == "kind":
            out = np.full((len(snapshots), n_max), OTHER, dtype=np.int8)
        elif np.issubdtype(model.dtype, np.floating) or ragged:
            out = np.full((len(snapshots), n_max) + tail, np.nan, dtype=np.result_type(model.dtype, np.float64))
        else:
            out = np.empty((len(snapshots), n_max) + tail, dtype=model.dtype)
        for i, ds in enumerate(snapshots):
            if name in ds.data_vars and ds[name].shape[2:] == tail:
                out[i, : ds.sizes["particle"]] = ds[name].values[0]
        data_vars[name] = (model.dims, out, dict(model.attrs))
    first = snapshots[0]
    coords = {"time": [float(ds["time"].values[0]) for ds in snapshots], "axis": first["axis"].values}
    series = xr.Dataset(data_vars, coords=coords, attrs=dict(first.attrs))
    series["time"].attrs.update(first["time"].attrs)
    return set_variable_meta(series)


def open_series(path, *, case=None, schema: str | None = None) -> xr.Dataset:
    """All snapshots of a file, folder or ``.pvd`` as one Dataset (``time``, ``particle``, ``axis``).

    Where particle counts differ, shorter snapshots are padded (NaN, kind = other). Attrs as for
    one snapshot, plus ``files`` (one entry per snapshot, its files joined by ``" + "``),
    ``skipped`` and ``time_source`` (``"mixed"`` when snapshots differ). For long series use
    :func:`iter_snapshots`, which holds one snapshot at a time.
    """
    snapshots = list(iter_snapshots(path, case=case, schema=schema))
    series = _stack(snapshots)
    sources = list(dict.fromkeys(ds.attrs["time_source"] for ds in snapshots))
    series.attrs["time_source"] = sources[0] if len(sources) == 1 else "mixed"
    series.attrs["files"] = [" + ".join(ds.attrs["files"]) for ds in snapshots]
    series.attrs["skipped"] = list(snapshots[-1].attrs["skipped"])
    counts: dict[str, int] = {}
    for ds in snapshots:
        for key, value in json.loads(ds.attrs["nonfinite_counts"]).items():
            counts[key] = counts.get(key, 0) + value
    series.attrs["nonfinite_counts"] = json.dumps(counts)
    return series


def open_snapshot(path, *, case=None, schema: str | None = None) -> xr.Dataset:
    """One particle file as a one-snapshot Dataset (a ``case.json`` beside it is used)."""
    p = Path(path)
    if p.is_dir() or p.suffix.lower() in registry.SERIES_EXTENSIONS:
        raise InputError(f"{path}: open_snapshot reads one particle file; use open_series for a folder or .pvd")
    if not p.exists():
        raise InputError(f"{path}: no such file or folder; check the path")
    registry.reader_for(p)
    if schema is not None:
        solvers.get_table(schema)
    resolved = str(p.resolve())
    ref = SnapshotRef((resolved,), None, _as_number(_split_name(resolved)[1]), schema, resolve_case(case, p))
    return read_snapshot(ref)  # the solver is sniffed from the arrays read, no extra scan
