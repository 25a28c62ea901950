"""Cheap look-ups in a particle file without decoding its arrays (for sniffing and listing).

The file is memory-mapped and searched: the array names of XML VTK files
(``<DataArray ... Name="...">``) and of legacy VTK files (``SCALARS``/``VECTORS``/``FIELD``
headers). Binary payloads may in principle contain a false match; the names only pick an alias
table, and the full read re-checks everything.
"""

from __future__ import annotations

import mmap
import re

_XML_ARRAY = re.compile(rb"<DataArray\b[^>]*?\bName\s*=\s*[\"']([^\"']+)[\"']", re.S)
_LEGACY_ATTR = re.compile(rb"\n(?:SCALARS|VECTORS|NORMALS|TENSORS)[ \t]+(\S+)")
_LEGACY_FIELD = re.compile(
    rb"\n(\S+)[ \t]+(\d+)[ \t]+(\d+)[ \t]+(?:float|double|int|unsigned_int|short|unsigned_short|char|"
    rb"unsigned_char|long|unsigned_long|vtktypeint64|vtktypeuint64|bit)[ \t]*\r?\n"
)


def _mapped(path: str):
    fh = open(path, "rb")
    try:
        return fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    except ValueError:  # empty file
        fh.close()
        return None, b""


def xml_point_array_names(path: str) -> list[str]:
    """Names of the DataArrays inside ``<PointData>`` of an XML VTK file."""
    fh, data = _mapped(path)
    try:
        start = data.find(b"<PointData")
        if start < 0:
            return []
        end = data.find(b"</PointData", start)
        end = len(data) if end < 0 else end
        names, pos = [], start
        while True:  # bytes.find skips the (large) payloads far faster than a regex scan
            pos = data.find(b"<DataArray", pos, end)
            if pos < 0:
                break
            close = data.find(b">", pos, end)
            match = _XML_ARRAY.match(data[pos : close + 1 if close > 0 else end])
            if match:
                names.append(match.group(1).decode(errors="replace"))
            pos = close if close > pos else pos + 10
        return list(dict.fromkeys(names))
    finally:
        if fh is not None:
            data.close()
            fh.close()


def legacy_array_names(path: str) -> list[str]:
    """Names of the point arrays of a legacy VTK file (SCALARS, VECTORS, FIELD entries)."""
    fh, data = _mapped(path)
    try:
        at = data.find(b"POINT_DATA")
        if at < 0:
            return []
        cells = data.find(b"\nCELL_DATA", at)  # cell arrays after the point arrays are not particle data
        stop = len(data) if cells < 0 else cells
        names = [m.group(1).decode(errors="replace") for m in _LEGACY_ATTR.finditer(data, at, stop)]
        names += [m.group(1).decode(errors="replace") for m in _LEGACY_FIELD.finditer(data, at, stop)]
        return list(dict.fromkeys(n for n in names if n != "FieldData"))
    finally:
        if fh is not None:
            data.close()
            fh.close()


def legacy_header(path: str) -> tuple[str, str]:
    """(``ASCII``|``BINARY``, dataset type) from the first lines of a legacy VTK file."""
    with open(path, "rb") as fh:
        lines = fh.read(1024).split(b"\n")
    if len(lines) < 4 or not lines[0].startswith(b"# vtk DataFile"):
        return "", ""
    encoding = lines[2].strip().upper().decode(errors="replace")
    dataset = ""
    for line in lines[3:6]:
        if line.upper().startswith(b"DATASET"):
            dataset = line.split()[1].upper().decode(errors="replace") if len(line.split()) > 1 else ""
            break
    return encoding, dataset
