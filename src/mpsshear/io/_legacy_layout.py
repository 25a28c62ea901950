"""The section layout of a legacy VTK file, checked against its declared sizes (no array decoded).

VTK's legacy reader fills an array cut short by the end of a BINARY file with whatever memory
held, without an error (a truncated last point-data array reads as garbage). This walk reads only
the ASCII section headers (``POINTS n type``, ``CELLS n size``, ``POINT_DATA n``, ``SCALARS``,
``VECTORS``, ``FIELD`` ...), skips each binary payload by its declared size, and raises an
:class:`InputError` naming the file and the section when a payload runs past the end of the file,
or when a point array declares another count than ``POINTS``. It covers file versions up to 5.1
(``OFFSETS``/``CONNECTIVITY`` cell arrays, ``METADATA`` blocks).

ASCII files are walked the same way, counting the values (tokens) of each section up to the next
section header: VTK reads an ASCII array cut by the end of the file without complaint too.
"""

from __future__ import annotations

import mmap
import re
from dataclasses import dataclass, field

import numpy as np

from mpsshear.errors import InputError

#: bytes per value of each legacy type name
SIZES = {"float": 4, "double": 8, "int": 4, "unsigned_int": 4, "long": 8, "unsigned_long": 8,
         "vtktypeint64": 8, "vtktypeuint64": 8, "short": 2, "unsigned_short": 2,
         "char": 1, "unsigned_char": 1, "signed_char": 1}
_CELL_SECTIONS = (b"VERTICES", b"LINES", b"POLYGONS", b"TRIANGLE_STRIPS", b"CELLS")
_NEXT_SECTION = re.compile(
    rb"\n[ \t]*(?:POINTS|VERTICES|LINES|POLYGONS|TRIANGLE_STRIPS|CELLS|CELL_TYPES|POINT_DATA|CELL_DATA|SCALARS|"
    rb"VECTORS|NORMALS|TENSORS6?|TEXTURE_COORDINATES|COLOR_SCALARS|LOOKUP_TABLE|FIELD|METADATA|OFFSETS|CONNECTIVITY)[ \t\r\n]"
)
_KNOWN = (b"DATASET", b"POINTS", b"CELL_TYPES", b"POINT_DATA", b"CELL_DATA", b"SCALARS", b"VECTORS", b"NORMALS",
          b"TENSORS", b"TENSORS6", b"TEXTURE_COORDINATES", b"COLOR_SCALARS", b"LOOKUP_TABLE", b"FIELD") + _CELL_SECTIONS


@dataclass
class Layout:
    """What the walk found: counts and the point arrays with their component counts.

    ``complete`` is False when the walk stopped early at a section it cannot size (string
    arrays, structured grids); what was walked up to there was checked.
    """

    version: tuple[int, int] = (0, 0)
    dataset: str = ""
    n_points: int | None = None
    n_point_data: int | None = None
    n_cells: int = 0
    point_arrays: dict[str, int] = field(default_factory=dict)
    complete: bool = True


class _Walk:
    def __init__(self, path: str, data):
        self.path, self.data, self.pos, self.end = path, data, 0, len(data)
        self.ascii = False

    def line(self) -> bytes | None:
        """The next non-blank line (stripped), or None at the end of the file."""
        while self.pos < self.end and self.data[self.pos : self.pos + 1] in b" \t\r\n":
            self.pos += 1
        if self.pos >= self.end:
            return None
        stop = self.data.find(b"\n", self.pos)
        stop = self.end if stop < 0 else stop
        text = self.data[self.pos : stop].strip()
        self.pos = stop + 1
        return text

    def peek(self) -> bytes | None:
        saved = self.pos
        text = self.line()
        self.pos = saved
        return text

    def skip(self, n_values: int, vtype: bytes, what: str) -> None:
        """Skip the payload of ``n_values`` values of ``vtype`` (binary: by size; ASCII: by tokens)."""
        name = vtype.decode(errors="replace").lower()
        if self.ascii:
            self._skip_tokens(n_values, name, what)
            return
        if name == "bit":
            nbytes = (n_values + 7) // 8
        elif name == "vtkidtype":  # 4 or 8 bytes, as the writing VTK was built: the one a header follows
            nbytes = next((n_values * size for size in (8, 4) if self._header_at(self.pos + n_values * size)),
                          n_values * 8)
        elif name in SIZES:
            nbytes = n_values * SIZES[name]
        elif name in _UNSIZED:
            raise _Unsized
        else:
            raise _unknown_type(self.path, what, name)
        if self.pos + nbytes > self.end:
            have = max(self.end - self.pos, 0)
            raise InputError(
                f"{self.path}: the file is truncated inside {what} ({n_values} {name} values declared, "
                f"{have} of {nbytes} bytes present); re-export it"
            )
        self.pos += nbytes


    def values(self, n_values: int, vtype: bytes, what: str) -> np.ndarray:
        """Skip a payload like :meth:`skip` and return its values as int64 (for cell arrays)."""
        start = self.pos
        self.skip(n_values, vtype, what)
        chunk = self.data[start : self.pos]
        if self.ascii:
            try:
                return np.array(chunk.split()[:n_values], dtype=np.int64)
            except ValueError:
                raise InputError(f"{self.path}: {what} holds a value that is not an integer; re-export the file") from None
        size = (self.pos - start) // max(n_values, 1)
        return np.frombuffer(chunk[: n_values * size], dtype=f">i{size}" if size in (4, 8) else ">i4").astype(np.int64)

    def _header_at(self, pos: int) -> bool:
        """True when a section header (or the end of the file) follows ``pos`` after whitespace."""
        if pos >= self.end:
            return pos == self.end
        return _NEXT_SECTION.match(b"\n" + self.data[pos : pos + 40].lstrip(b" \t\r\n")) is not None

    def _skip_tokens(self, n_values: int, name: str, what: str) -> None:
        if name in _UNSIZED:
            raise _Unsized
        if name not in SIZES and name != "bit":
            raise _unknown_type(self.path, what, name)
        match = _NEXT_SECTION.search(self.data, self.pos)
        stop = match.start() if match else self.end
        buf = np.frombuffer(self.data[self.pos : stop], np.uint8)  # a copy: the map can close
        space = (buf == 32) | (buf == 9) | (buf == 10) | (buf == 13)
        starts = np.flatnonzero(~space & np.concatenate(([True], space[:-1])))
        if starts.size < n_values:
            raise InputError(
                f"{self.path}: the file is truncated inside {what} ({n_values} values declared, "
                f"{starts.size} present); re-export it"
            )
        self.pos += int(starts[n_values]) if starts.size > n_values else buf.size


_UNSIZED = ("string", "utf8_string", "variant")


def _unknown_type(path: str, what: str, name: str) -> InputError:
    return InputError(f"{path}: {what} has the unknown data type {name[:20]!r}, so the file is damaged; re-export it")


class _Unsized(Exception):
    """A section whose binary size cannot be known from its header (string arrays and the like)."""


def _int(token: bytes, path: str, line: bytes) -> int:
    try:
        value = int(token)
    except ValueError:
        raise InputError(f"{path}: the header line {line.decode(errors='replace')!r} has no valid count; re-export the file") from None
    if value < 0:
        raise InputError(f"{path}: the header line {line.decode(errors='replace')!r} declares a negative count; re-export the file")
    return value


def _bad_cells(path: str, section: str, why: str) -> InputError:
    return InputError(f"{path}: {section} is inconsistent ({why}), so the file is damaged; re-export it")


def _check_ids(path: str, section: str, ids: np.ndarray, n_points: int | None) -> None:
    if ids.size and (ids.min() < 0 or (n_points is not None and ids.max() >= n_points)):
        raise _bad_cells(path, section, f"a point index outside 0..{(n_points or 0) - 1}")


def _check_cells(path: str, section: str, values: np.ndarray, n: int, n_points: int | None) -> None:
    """A pre-5.0 cell array: ``n`` runs of (count, ids...) filling it exactly, ids in range.

    VTK walks these counts without bounds checks (a damaged count crashes it), so they are
    checked here; vertex-only arrays (particles) take the vectorised path.
    """
    if values.size == 2 * n and np.all(values[0::2] == 1):
        _check_ids(path, section, values[1::2], n_points)
        return
    is_count = np.zeros(values.size, bool)
    at = 0
    for _ in range(n):  # meshes only (particle files are vertices): one step per cell
        if at >= values.size or values[at] < 0 or at + values[at] + 1 > values.size:
            raise _bad_cells(path, section, "the cell sizes do not fill the declared array")
        is_count[at] = True
        at += int(values[at]) + 1
    if at != values.size:
        raise _bad_cells(path, section, "the cell sizes do not fill the declared array")
    _check_ids(path, section, values[~is_count], n_points)


def _check_offsets(path: str, section: str, offsets: np.ndarray, connectivity: np.ndarray, n_points) -> None:
    """A 5.x cell array: offsets from 0 rising to the connectivity's length, ids in range."""
    if offsets.size and (offsets[0] != 0 or offsets[-1] != connectivity.size or np.any(np.diff(offsets) < 0)):
        raise _bad_cells(path, section, "OFFSETS do not rise from 0 to the CONNECTIVITY length")
    _check_ids(path, section, connectivity, n_points)


def _check_point_count(layout: Layout, path: str, name: str, count: int) -> None:
    if layout.n_points is not None and count != layout.n_points:
        raise InputError(
            f"{path}: array {name!r} declares {count} values for {layout.n_points} points (POINTS); "
            "the file is inconsistent, re-export it"
        )


def walk(path: str) -> Layout:
    """Walk a legacy VTK file's sections; raise InputError on a truncated or inconsistent one."""
    with open(path, "rb") as fh:
        try:
            data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        except ValueError:  # empty file: the reader's own check names it
            return Layout(complete=False)
        try:
            return _walk(path, data)
        finally:
            data.close()


def _walk(path: str, data) -> Layout:
    w = _Walk(path, data)
    layout = Layout()
    first = w.line() or b""
    match = re.search(rb"Version\s+(\d+)\.(\d+)", first)
    if match:
        layout.version = (int(match.group(1)), int(match.group(2)))
    w.line()  # title
    w.ascii = (w.line() or b"").upper() == b"ASCII"
    context = None  # None (dataset level), "point" or "cell"
    context_count = 0
    try:
        while True:
            text = w.line()
            if text is None:
                break
            tokens = text.split()
            key = tokens[0].upper()
            if key == b"DATASET":
                layout.dataset = tokens[1].decode(errors="replace").upper() if len(tokens) > 1 else ""
            elif key == b"POINTS" and len(tokens) >= 3:
                layout.n_points = _int(tokens[1], path, text)
                w.skip(3 * layout.n_points, tokens[2], "POINTS")
            elif key in _CELL_SECTIONS and len(tokens) >= 3:
                n, size = _int(tokens[1], path, text), _int(tokens[2], path, text)
                section = key.decode()
                if layout.version >= (5, 0):
                    arrays = []
                    for sub, count in ((b"OFFSETS", n), (b"CONNECTIVITY", size)):
                        head = (w.line() or b"").split()
                        if len(head) < 2 or head[0].upper() != sub:
                            raise InputError(f"{path}: {section} is not followed by {sub.decode()} (file version 5); re-export the file")
                        arrays.append(w.values(count, head[1], f"{section} {sub.decode()}"))
                    _check_offsets(path, section, *arrays, layout.n_points)
                    layout.n_cells += max(n - 1, 0)
                else:
                    _check_cells(path, section, w.values(size, b"int", section), n, layout.n_points)
                    layout.n_cells += n
            elif key == b"CELL_TYPES" and len(tokens) >= 2:
                types = w.values(_int(tokens[1], path, text), b"int", "CELL_TYPES")
                from vtkmodules.vtkCommonDataModel import VTK_NUMBER_OF_CELL_TYPES

                if types.size and (types.min() < 0 or types.max() >= VTK_NUMBER_OF_CELL_TYPES):
                    raise InputError(f"{path}: CELL_TYPES holds a value outside VTK's cell types, so the file is damaged; re-export it")
            elif key in (b"POINT_DATA", b"CELL_DATA") and len(tokens) >= 2:
                context = "point" if key == b"POINT_DATA" else "cell"
                context_count = _int(tokens[1], path, text)
                if context == "point":
                    layout.n_point_data = context_count
                    _check_point_count(layout, path, "POINT_DATA", context_count)
            elif key in (b"SCALARS", b"VECTORS", b"NORMALS", b"TENSORS", b"TENSORS6") and len(tokens) >= 3:
                name = tokens[1].decode(errors="replace")
                if key == b"SCALARS":
                    comps = _int(tokens[3], path, text) if len(tokens) > 3 else 1
                    following = w.peek() or b""
                    if following.upper().startswith(b"LOOKUP_TABLE"):
                        if len(following.split()) != 2 or not all(32 < c < 127 for c in b"".join(following.split())):
                            # VTK reads the table name as a C string: a damaged byte here shifts the values after it
                            raise InputError(f"{path}: the LOOKUP_TABLE line of array {name!r} is damaged "
                                             f"({following[:40]!r}); re-export it")
                        w.line()
                else:
                    comps = {b"TENSORS": 9, b"TENSORS6": 6}.get(key, 3)
                w.skip(comps * context_count, tokens[2], f"array {name!r}")
                if context == "point":
                    layout.point_arrays[name] = comps
            elif key == b"TEXTURE_COORDINATES" and len(tokens) >= 4:
                name, comps = tokens[1].decode(errors="replace"), _int(tokens[2], path, text)
                w.skip(comps * context_count, tokens[3], f"array {name!r}")
                if context == "point":
                    layout.point_arrays[name] = comps
            elif key == b"COLOR_SCALARS" and len(tokens) >= 3:
                name, comps = tokens[1].decode(errors="replace"), _int(tokens[2], path, text)
                w.skip(comps * context_count, b"unsigned_char", f"array {name!r}")
                if context == "point":
                    layout.point_arrays[name] = comps
            elif key == b"LOOKUP_TABLE" and len(tokens) >= 3:
                w.skip(4 * _int(tokens[2], path, text), b"unsigned_char", "LOOKUP_TABLE")
            elif key == b"FIELD" and len(tokens) >= 3:
                for _ in range(_int(tokens[2], path, text)):
                    head = w.line() or b""
                    parts = head.split()
                    if len(parts) < 4:
                        raise InputError(
                            f"{path}: the file is truncated or damaged inside FIELD {tokens[1].decode(errors='replace')} "
                            f"(array header {head[:40].decode(errors='replace')!r}); re-export it"
                        )
                    name = parts[0].decode(errors="replace")
                    comps, tuples = _int(parts[1], path, head), _int(parts[2], path, head)
                    w.skip(comps * tuples, parts[3], f"array {name!r}")
                    if context == "point":
                        _check_point_count(layout, path, name, tuples)
                        layout.point_arrays[name] = comps
            elif key == b"METADATA":
                _skip_metadata(w)
            elif key in _KNOWN or w.pos >= w.end:
                raise InputError(
                    f"{path}: the file is truncated or damaged at the header {text[:40].decode(errors='replace')!r}; "
                    "re-export it"
                )
            elif re.fullmatch(rb"[A-Z_][A-Z_0-9]*", key):  # a section this walk does not size: checked so far
                layout.complete = False
                break
            else:
                raise InputError(
                    f"{path}: unexpected line {text[:40].decode(errors='replace')!r} after the last complete section; "
                    "the file is damaged or truncated, re-export it"
                )
    except _Unsized:
        layout.complete = False
    if w.ascii and data[-1:] not in (b"\n", b"\r", b" ", b"\t"):
        raise InputError(f"{path}: the file ends inside a value (no line end after the last number), so it "
                         "was cut short; re-export it")
    return layout


def _skip_metadata(w: _Walk) -> None:
    """Skip a version-5 ``METADATA`` block: lines up to the next blank line."""
    while w.pos < w.end:
        stop = w.data.find(b"\n", w.pos)
        stop = w.end if stop < 0 else stop
        blank = not w.data[w.pos : stop].strip()
        w.pos = stop + 1
        if blank:
            return
