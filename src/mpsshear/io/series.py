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
from mpsshear.io import pvd, registry, solvers, table_of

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
    #: where ``time`` came from: "pvd", "times_file" (``times=``/``--times``), "run_log" (a solver's log)
    time_source: str | None = None
    #: the alias table itself when it came from a user's TOML file (``schema=PATH.toml``)
    table: dict | None = field(default=None, compare=False, hash=False)


@dataclass(frozen=True)
class SetAside:
    """A file found with the snapshots that is not particles (a mesh, cells without point data, a
    folder named like a snapshot...): never read as a snapshot. ``number``: its frame number."""

    path: str
    number: int | None
    reason: str


class SnapshotList(list):
    """The :class:`SnapshotRef` of a series, in order, plus ``set_aside`` (:class:`SetAside`)."""

    def __init__(self, refs=(), set_aside=()):
        super().__init__(refs)
        self.set_aside: list[SetAside] = list(set_aside)

    def set_aside_at(self, number: int | None) -> list[SetAside]:
        """The files set aside with frame number ``number`` (e.g. that frame's rigid-body meshes)."""
        return [entry for entry in self.set_aside if entry.number == number]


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


def _folder_groups(folder: Path) -> tuple[list[tuple[tuple[str, ...], int | None]], list[SetAside]]:
    entries = sorted(folder.iterdir())
    aside = [SetAside(str(p.resolve()), _as_number(_split_name(str(p))[1]),
                      "a folder, not a file" if p.is_dir() else "not a regular file (a FIFO, socket or device)")
             for p in entries if registry.is_snapshot_file(p) and not p.is_file()]
    files = [str(p.resolve()) for p in entries if p.is_file() and registry.is_snapshot_file(p)]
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
        return [((loose[0],), None)], aside
    if loose:
        warnings.warn(f"{folder}: files without a snapshot number ignored: {[Path(p).name for p in loose]}", stacklevel=3)
    for key, paths in groups.items():
        _require_one_per_stream(paths, f"{folder}", f"snapshot number {tokens[key]}")
    return [(tuple(groups[k]), _as_number(tokens[k])) for k in sorted(groups)], aside


def _require_one_per_stream(paths: list[str], where: str, what: str) -> None:
    """Files of one time step must come from different streams (PartFluid + PartBound), never two
    files of one stream (s_1.vtu and s_01.vtu), which would be merged into one snapshot."""
    seen: dict[str, str] = {}
    for path in paths:
        prefix = file_prefix(path)
        if prefix in seen:
            raise InputError(
                f"{where}: {Path(seen[prefix]).name} and {Path(path).name} are two snapshots at one {what}; "
                "remove or renumber one of them (or fix the .pvd timestep)"
            )
        seen[prefix] = path


def _pvd_groups(path: Path) -> list[tuple[tuple[str, ...], int | None, float | None]]:
    """One group per timestep (all entries at one time are the parts of one snapshot); one file
    listed twice is read once (with a warning); two files of one stream at one time are an error."""
    by_time: dict[float, list[str]] = {}
    order: list[tuple[float | None, list[str]]] = []
    listed: dict[str, int] = {}
    for time, _part, file_path in pvd.entries(str(path)):
        listed[file_path] = listed.get(file_path, 0) + 1
        if listed[file_path] > 1:
            continue
        if time is None:
            order.append((None, [file_path]))
        elif time in by_time:
            by_time[time].append(file_path)
        else:
            by_time[time] = [file_path]
            order.append((time, by_time[time]))
    twice = [f"{Path(f).name} ({n} times)" for f, n in listed.items() if n > 1]
    if twice:
        warnings.warn(f"{path}: files listed more than once, each read once: {', '.join(twice)}", stacklevel=3)
    for time, files in order:
        _require_one_per_stream(files, str(path), f"timestep {time:g}" if time is not None else "timestep")
    return [(tuple(files), _as_number(_split_name(files[0])[1]), time) for time, files in order]


def _set_aside_meshes(groups, where: str) -> tuple[list, list[SetAside]]:
    """Drop the files without point arrays: meshes (SPlisHSPlasH ``rb_data_<body>_<frame>.vtk``) and
    other outputs, never merged into a frame. Each file is judged alone: a damaged file (cut short,
    unreadable) is not a mesh and sets no other file aside; it is named when it is read."""
    meshes: set[str] = set()
    for files, _, _ in groups:
        for f in files:
            try:
                if Path(f).is_file() and registry.reader_for(f).is_mesh(f):
                    meshes.add(f)
            except (OSError, ValueError, InputError):
                continue  # an unreadable file is reported when it is read
    every = [f for files, _, _ in groups for f in files]
    if not meshes or len(every) == len(meshes) == 1:
        return groups, []
    aside, kept = [], []
    for files, number, time in groups:
        keep = tuple(f for f in files if f not in meshes)
        aside += [SetAside(f, number, "no point data (a mesh or other output, not particles)") for f in files if f in meshes]
        if keep:
            kept.append((keep, number, time))
    return kept, aside


def _warn_set_aside(where, aside: list[SetAside]) -> None:
    if not aside:
        return
    by_reason: dict[tuple[str, str], int] = {}
    for entry in aside:
        key = (f"{_split_name(entry.path)[0]}*{Path(entry.path).suffix}", entry.reason)
        by_reason[key] = by_reason.get(key, 0) + 1
    text = "; ".join(f"{pattern} ({n} file{'s' if n > 1 else ''}: {reason})" for (pattern, reason), n in by_reason.items())
    warnings.warn(f"{where}: set aside, not read as snapshots: {text}", stacklevel=3)


def _apply_times(groups, times, table: dict, where: Path):
    """Times from ``times`` (a file) or the table's run log: ``(groups with times, source)``."""
    from mpsshear.io import times as times_io

    if times is not None:
        ordered, by_number = times_io.read_times_file(times)
        if ordered is not None:
            if len(ordered) != len(groups):
                raise InputError(
                    f"{times}: {len(ordered)} times for {len(groups)} snapshots; give one time per snapshot "
                    "(in file order) or number,time rows"
                )
            return [(f, n, t) for (f, n, _), t in zip(groups, ordered)], "times_file"
        missing = [n for _, n, _ in groups if n not in by_number]
        if missing:
            raise InputError(f"{times}: no time for file number(s) {missing[:5]}; add a number,time row for each snapshot")
        return [(f, n, by_number[n]) for f, n, _ in groups], "times_file"
    spec = table.get("times")
    if not spec or not groups or any(t is not None for _, _, t in groups):
        return groups, None
    found = times_io.find_run_times(Path(groups[0][0][0]).parent, spec)
    if found is None:
        return groups, None
    log, by_number = found
    missing = [n for _, n, _ in groups if n not in by_number]
    if missing:
        warnings.warn(f"{log}: no time for file number(s) {missing[:5]}; the times of this log are not used "
                      "(give --times FILE)", stacklevel=3)
        return groups, None
    return [(f, n, by_number[n]) for f, n, _ in groups], "run_log"


def _require_distinct_times(groups, where) -> None:
    seen: dict[float, tuple[str, ...]] = {}
    for files, _, time in groups:
        if time is None:
            continue
        if time in seen:
            raise InputError(
                f"{where}: {Path(seen[time][0]).name} and {Path(files[0]).name} have the same time {time:g} s; "
                "fix the times (or remove one snapshot), so that no time step is analysed twice"
            )
        seen[time] = files


def list_snapshots(path, *, case=None, schema: str | None = None, times=None) -> SnapshotList:
    """The time steps of a file, folder or ``.pvd``, in order, without reading any array.

    ``case`` is a path or dict in the case-metadata shape (a ``case.json`` beside the data is
    used otherwise); ``schema`` forces a solver table by name or by the path of a user's TOML
    table; ``times`` is a times file (see :mod:`mpsshear.io.times`). Files that are not
    particles are set aside (``.set_aside`` of the result, one warning line).
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{path}: no such file or folder; check the path")
    case_dict = resolve_case(case, p)
    forced = solvers.get_table(schema) if schema is not None else None
    aside: list[SetAside] = []
    if p.is_dir():
        pvds = sorted(q for q in p.iterdir() if q.suffix.lower() == ".pvd")
        if len(pvds) > 1:
            raise InputError(f"{p}: the folder holds several .pvd collections ({', '.join(q.name for q in pvds)}); open one of them")
        if pvds:
            groups = _pvd_groups(pvds[0])
        else:
            found, aside = _folder_groups(p)
            groups = [(f, n, None) for f, n in found]
    elif p.suffix.lower() in registry.SERIES_EXTENSIONS:
        groups = _pvd_groups(p)
    else:
        registry.reader_for(p)
        resolved = str(p.resolve())
        groups = [((resolved,), _as_number(_split_name(resolved)[1]), None)]
    groups, meshes = _set_aside_meshes(groups, str(p))
    aside += meshes
    _warn_set_aside(p, aside)
    kinds = case_dict.get("kinds") if case_dict else None
    chosen = [forced] * len(groups) if forced is not None else table_of.tables_of(groups, kinds, file_prefix)
    known = [t for t in chosen if t is not None]
    table = known[0] if known else solvers.get_table("generic")  # the run log's and the times' table
    had_times = any(t is not None for _, _, t in groups)
    groups, source = _apply_times(groups, times, table, p)
    source = source or ("pvd" if had_times else None)
    _require_distinct_times(groups, times or p)
    refs = [SnapshotRef(files, time, number, None if t is None else t["name"], case_dict,
                        source if time is not None else None, t if t is not None and t.get("source_path") else None)
            for (files, number, time), t in zip(groups, chosen)]
    return SnapshotList(refs, aside)


class DamagedFileError(InputError):
    """A file of a series cannot be read at all (missing, truncated, garbage): skippable."""


def _read_file(path: str):
    if not Path(path).exists():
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
    for raw in raws:
        if not raw.arrays:
            raise InputError(f"{raw.path}: the file holds no point data (a mesh or other output, not particles); "
                             "give the particle files (a folder sets such files aside)")
    if ref.table is not None:
        table = ref.table
    elif ref.schema is None:
        names = list(dict.fromkeys(n for raw in raws for n in raw.arrays))
        components = {n: (1 if a.ndim == 1 else int(a.shape[1])) for raw in raws for n, a in raw.arrays.items()}
        table = solvers.choose_table(names, Path(ref.files[0]).name, ref.files[0], schema=None, case_kinds=kinds,
                                     components=components)
    else:
        table = solvers.get_table(ref.schema)
    parts = [solvers.extract(raw, table, prefix=file_prefix(raw.path), case_kinds=kinds) for raw in raws]
    times = [p.time for p in parts if p.time is not None]
    if ref.time is not None and ref.time_source in ("times_file", "run_log"):
        time, source = ref.time, ref.time_source  # given for the series: wins over a file's own
    elif times:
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


def iter_snapshots(path, *, case=None, schema: str | None = None, check: bool = True, times=None) -> Iterator[xr.Dataset]:
    """Yield the snapshots of a series one at a time (one in memory at a time).

    A damaged snapshot (a file that cannot be read) among several is skipped with a warning; every yielded Dataset lists the
    skips so far in ``attrs['skipped']`` (``"path: reason"``). A lone snapshot that fails, or a
    series where all fail, raises. 2D and 3D snapshots mixed in one series raise.
    """
    refs = list_snapshots(path, case=case, schema=schema, times=times)
    skipped: list[str] = []
    first = None  # (dimension, first file) of the first snapshot read; not the snapshot itself
    seen: dict[float, str] = {}  # time -> first file: one time step is never yielded twice
    for ref in refs:
        try:
            ds = read_snapshot(ref, check=check)
        except DamagedFileError as error:
            if len(refs) == 1:
                raise
            skipped.append(str(error))
            warnings.warn(f"snapshot skipped: {error}", stacklevel=2)
            continue
        time = float(ds["time"].values[0])
        if time in seen:
            reason = f"{ref.files[0]}: the same time {time:g} as {seen[time]} (a duplicate time step); remove one of them"
            skipped.append(reason)
            warnings.warn(f"snapshot skipped: {reason}", stacklevel=2)
            continue
        seen[time] = ref.files[0]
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
    if first is None and not skipped:
        aside = "; ".join(f"{Path(a.path).name} ({a.reason})" for a in refs.set_aside[:3]) or "none"
        raise InputError(f"{path}: no snapshots to read (set aside: {aside}); point mpsshear at the particle files")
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


def open_series(path, *, case=None, schema: str | None = None, times=None) -> xr.Dataset:
    """All snapshots of a file, folder or ``.pvd`` as one Dataset (``time``, ``particle``, ``axis``).

    Where particle counts differ, shorter snapshots are padded (NaN, kind = other). Attrs as for
    one snapshot, plus ``files`` (one entry per snapshot, its files joined by ``" + "``),
    ``skipped`` and ``time_source`` (``"mixed"`` when snapshots differ). For long series use
    :func:`iter_snapshots`, which holds one snapshot at a time.
    """
    snapshots = list(iter_snapshots(path, case=case, schema=schema, times=times))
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
    table = solvers.get_table(schema) if schema is not None else None
    resolved = str(p.resolve())
    ref = SnapshotRef((resolved,), None, _as_number(_split_name(resolved)[1]), table and table["name"],
                      resolve_case(case, p), None, table if table and table.get("source_path") else None)
    return read_snapshot(ref)  # the solver is sniffed from the arrays read, no extra scan
