"""Snapshot times from outside the snapshot files: a user's times file, or a solver's run log.

``read_times_file(path)``: ``--times FILE`` / ``times=`` — one time [s] per snapshot (in listing
order), or rows ``number,time`` (file number, time [s]); ``,``, ``;`` or blanks separate columns,
``#`` starts a comment, a first line that is not numbers is a header.

``find_run_times(folder, spec)``: the times a solver writes beside its output, as the alias table's
``[times]`` names them (DualSPHysics: ``RunPARTs.csv``, else ``Run.out``), in the folder of the
files or the run folder above it. Returns ``{file number: time [s]}``.
"""

from __future__ import annotations

import re
from pathlib import Path

from mpsshear.errors import InputError

_SPLIT = re.compile(r"[,;\s]+")


def _rows(path: Path) -> list[tuple[int, list[float]]]:
    """``(line number, numbers)`` of every non-empty, non-comment line after an optional header."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        raise InputError(f"{path}: the times file cannot be read ({error.strerror}); check the path") from None
    rows = []
    for i, line in enumerate(text.splitlines()):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c for c in _SPLIT.split(line) if c]
        try:
            rows.append((i + 1, [float(c) for c in cells]))
        except ValueError:
            if rows or i > 1:
                raise InputError(f"{path}: line {i + 1} {line[:40]!r} is not numbers; write one time per line, "
                                 "or number,time rows") from None
    return rows


def read_times_file(path) -> tuple[list[float] | None, dict[int, float] | None]:
    """``(times in order, None)`` for a one-column file, ``(None, {number: time})`` for two columns."""
    path = Path(path)
    numbered = _rows(path)
    if not numbered:
        raise InputError(f"{path}: the times file holds no times; write one time [s] per snapshot, one per line")
    rows = [r for _, r in numbered]
    widths = {len(r) for r in rows}
    if widths == {1}:
        _require_increasing(path, [(line, r[0]) for line, r in numbered], "in file order")
        return [r[0] for r in rows], None
    if widths == {2}:
        if any(r[0] != int(r[0]) for r in rows):
            raise InputError(f"{path}: the first column must be file numbers (integers); write number,time rows")
        by_number = sorted(numbered, key=lambda lr: lr[1][0])
        _require_increasing(path, [(line, r[1]) for line, r in by_number], "with the file number")
        return None, {int(r[0]): r[1] for r in rows}
    raise InputError(f"{path}: rows have {sorted(widths)} columns; write one time per line, or number,time rows")


def _require_increasing(path: Path, times: list[tuple[int, float]], order: str) -> None:
    """Refuse times [s] (``(line number, time)`` in snapshot order) that do not increase strictly: sorted
    silently, a snapshot would be labelled with another's time."""
    for (_, before), (line, time) in zip(times, times[1:]):
        if not time > before:
            raise InputError(f"{path}: line {line} time {time:g} s is not after the previous snapshot's {before:g} s; "
                             f"the times must increase strictly {order}: fix that entry or the order of the lines")


def _run_parts_csv(path: Path) -> dict[int, float]:
    """DualSPHysics ``RunPARTs.csv`` (JSph::SaveRunPartsCsv): ``Part;TimeStep [s];Steps;...``."""
    out: dict[int, float] = {}
    columns = None
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        cells = [c.strip() for c in line.split(";")]
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if columns is None:
            columns = cells
            if "Part" not in columns or not any(c.startswith("TimeStep") for c in columns):
                return {}
            part, time = columns.index("Part"), next(i for i, c in enumerate(columns) if c.startswith("TimeStep"))
            continue
        try:
            out[int(cells[part])] = float(cells[time])
        except (ValueError, IndexError):
            continue
    return out


_RUN_OUT_ROW = re.compile(r"^\s*(?:Part_)?(\d{4,})\s+(\S.*)$")
_RUN_OUT_FIRST = re.compile(r"^\s*Part_0+\s+.*particles successfully stored")
#: a count written with thousands separators (DualSPHysics 5.4: ``1,550``)
_GROUPED = re.compile(r"^[-+]?\d{1,3}(?:,\d{3})+(?:\.\d*)?$")


def _run_out_number(cell: str) -> float:
    """One cell of a ``Run.out`` row as a number (``1,550`` read as 1550)."""
    return float(cell.replace(",", "")) if _GROUPED.match(cell) else float(cell)


def _run_out(path: Path) -> dict[int, float]:
    """DualSPHysics ``Run.out`` (JSph::SaveData): after the ``PART   PartTime ...`` header, one row per
    PART, the time [s] in the ``PartTime`` column. Rows start ``Part_0001`` (5.0: ``PART PartTime
    TotalSteps Steps Time/Sec Finish time``; 5.4 adds ``Particles`` and ``Cells``, counts written
    ``1,550``) or ``00001``; PART 0 is the line ``Part_0000 ... particles successfully stored`` (time 0,
    the start of a run that is not a restart)."""
    out: dict[int, float] = {}
    column = None  # index of PartTime among a row's cells after the PART number
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        cells = line.split()
        if cells[:1] == ["PART"] and "PartTime" in cells:
            column = cells.index("PartTime") - 1
            continue
        if _RUN_OUT_FIRST.match(line):
            out.setdefault(0, 0.0)
            continue
        match = _RUN_OUT_ROW.match(line) if column is not None else None
        if match:
            rest = match.group(2).split()
            try:
                out[int(match.group(1))] = _run_out_number(rest[column])
            except (ValueError, IndexError):
                continue
    return out


_PARSERS = {"RunPARTs.csv": _run_parts_csv, "Run.out": _run_out}


def find_run_times(folder, spec: dict) -> tuple[Path, dict[int, float]] | None:
    """``(log file, {number: time})`` from the first of ``spec['run_files']`` found in ``folder`` or
    its parent that gives any time; None when there is none."""
    folder = Path(folder)
    for where in (folder, folder.parent):
        for name in spec.get("run_files", []):
            candidate = where / name
            if candidate.is_file() and name in _PARSERS:
                try:
                    found = _PARSERS[name](candidate)
                except OSError:
                    continue
                if found:
                    return candidate, found
    return None
