"""Snapshot output of the reference solver: VTU files, a ParaView ``.pvd`` collection, ``case.json``.

Imports nothing from ``mpsshear``: the analysis package reads this output like anyone else's.

Layout written into ``out_dir``::

    <name>_0000.vtu, <name>_0001.vtu, ...   one snapshot each (points as vertex cells, binary, zlib)
    <name>.pvd                              ParaView collection, one DataSet per snapshot with its time
    case.json                               the case metadata (DESIGN.md "Case metadata")

meshio drops FieldData when it writes, so the time [s] is inserted into each VTU afterwards as
``<FieldData><DataArray type="Float64" Name="TimeValue" ...>t</DataArray></FieldData>`` and is
also kept in the ``.pvd``. Every file is written atomically (``name.tmp-<pid>`` in the same
folder, then ``os.replace``), so a crash never leaves a partial file looking complete.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np

__all__ = ["SeriesWriter", "write_case"]

_GRID_TAG = b"<UnstructuredGrid>"


def _tmp_path(path: Path) -> Path:
    return path.with_name(f"{path.name}.tmp-{os.getpid()}")


def _write_text_atomic(path: Path, text: str) -> Path:
    tmp = _tmp_path(path)
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_case(out_dir, case: dict) -> Path:
    """Write ``case`` as ``out_dir/case.json`` (atomically) and return its path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return _write_text_atomic(out_dir / "case.json", json.dumps(case, indent=2, default=_json_default) + "\n")


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"case value {value!r} of type {type(value).__name__} is not JSON serialisable")


def _pad3(values: np.ndarray, n: int) -> np.ndarray:
    """(n,) stays; (n, 2) becomes (n, 3) with a zero z column; (n, 3) stays."""
    values = np.asarray(values)
    if values.ndim == 2 and values.shape[1] == 2:
        out = np.zeros((n, 3), dtype=np.result_type(values.dtype, np.float64))
        out[:, :2] = values
        return out
    return values


def _time_text(time: float) -> str:
    return repr(float(time))


class SeriesWriter:
    """Write a snapshot series: ``write()`` one VTU per call and keep the ``.pvd`` up to date.

    ``out_dir`` is created if needed; ``name`` prefixes the files (``<name>_<NNNN>.vtu``,
    ``<name>.pvd``); ``case`` is written to ``case.json`` at once. With ``resume=True`` an
    existing ``.pvd`` is read back and numbering continues after its last snapshot.
    """

    def __init__(self, out_dir, *, name: str, case: dict, resume: bool = False):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.name = str(name)
        self.pvd_path = self.out_dir / f"{self.name}.pvd"
        self._entries: list[tuple[float, str]] = []  # (time [s], file name relative to out_dir)
        if resume and self.pvd_path.exists():
            self._entries = self._read_pvd()
        self._next = 1 + max((self._number(f) for _, f in self._entries), default=-1)
        write_case(self.out_dir, case)

    # ------------------------------------------------------------------ public
    def write(self, time: float, position: np.ndarray, arrays: dict[str, np.ndarray]) -> Path:
        """Write one snapshot at ``time`` [s] and return the VTU path.

        ``position`` is (N, 2) or (N, 3) [m]; ``arrays`` maps names to (N,) or (N, 2|3) arrays
        (``velocity`` [m/s], ``kind`` 0 fluid / 1 wall / 2 dummy, ``pressure`` [Pa],
        ``number_density``, ``particle_id``). 2D vectors are written with z = 0; ``kind`` and
        ``particle_id`` as int32.
        """
        position = np.asarray(position, dtype=np.float64)
        if position.ndim != 2 or position.shape[1] not in (2, 3):
            raise ValueError(f"position must be (N, 2) or (N, 3), got shape {position.shape}")
        n = position.shape[0]
        point_data = {}
        for key, value in arrays.items():
            value = np.asarray(value)
            if value.shape[0] != n:
                raise ValueError(f"array {key!r} has {value.shape[0]} rows for {n} particles")
            if key in ("kind", "particle_id"):
                value = value.astype(np.int32, copy=False)
            point_data[key] = _pad3(value, n)
        mesh = meshio.Mesh(
            _pad3(position, n),
            [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
            point_data=point_data,
        )
        file_name = f"{self.name}_{self._next:04d}.vtu"
        path = self.out_dir / file_name
        self._write_vtu(path, mesh, float(time))
        self._next += 1
        self._entries = [e for e in self._entries if e[1] != file_name] + [(float(time), file_name)]
        self._write_pvd()
        return path

    def last(self) -> tuple[float, Path] | None:
        """The (time [s], path) of the last snapshot written (or found on resume), else None."""
        if not self._entries:
            return None
        time, file_name = self._entries[-1]
        return time, self.out_dir / file_name

    # ----------------------------------------------------------------- helpers
    @staticmethod
    def _write_vtu(path: Path, mesh: meshio.Mesh, time: float) -> None:
        raw = path.with_name(f"{path.name}.raw-{os.getpid()}")
        tmp = _tmp_path(path)
        field = (
            '\n<FieldData><DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" '
            f'format="ascii">{_time_text(time)}</DataArray></FieldData>'
        ).encode()
        try:
            meshio.write(str(raw), mesh, file_format="vtu", binary=True, compression="zlib")
            with open(raw, "rb") as src, open(tmp, "wb") as dst:
                head = src.read(4096)
                at = head.find(_GRID_TAG)
                if at < 0:
                    raise RuntimeError(f"{path}: meshio output has no {_GRID_TAG.decode()} tag")
                at += len(_GRID_TAG)
                dst.write(head[:at] + field + head[at:])
                shutil.copyfileobj(src, dst, 1 << 22)
            os.replace(tmp, path)
        finally:
            for p in (raw, tmp):
                if p.exists():
                    p.unlink()

    def _write_pvd(self) -> None:
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
            "  <Collection>",
        ]
        lines += [
            f'    <DataSet timestep="{_time_text(t)}" group="" part="0" file="{f}"/>' for t, f in self._entries
        ]
        lines += ["  </Collection>", "</VTKFile>", ""]
        _write_text_atomic(self.pvd_path, "\n".join(lines))

    def _read_pvd(self) -> list[tuple[float, str]]:
        root = ET.parse(self.pvd_path).getroot()
        entries = []
        for ds in root.iter("DataSet"):
            file_name = ds.get("file", "")
            if (self.out_dir / file_name).exists():
                entries.append((float(ds.get("timestep", "nan")), file_name))
        return sorted(entries)

    def _number(self, file_name: str) -> int:
        match = re.search(r"_(\d+)\.vtu$", file_name)
        return int(match.group(1)) if match else -1
