"""Cheap look-ups in a particle file without decoding its arrays (for sniffing and listing).

The file is memory-mapped and searched: the array names of XML VTK files
(``<DataArray ... Name="...">``) and of legacy VTK files (``SCALARS``/``VECTORS``/``FIELD``
headers). Binary payloads may in principle contain a false match; the names only pick an alias
table, and the full read re-checks everything.
"""

from __future__ import annotations

import mmap
import re

from mpsshear.errors import InputError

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


_COMPONENTS = re.compile(rb"\bNumberOfComponents\s*=\s*[\"']([^\"']*)[\"']")


def xml_point_array_names(path: str) -> list[str]:
    """Names of the DataArrays inside ``<PointData>`` of an XML VTK file."""
    return list(xml_point_arrays(path))


def xml_is_mesh(path: str) -> bool:
    """True when the file is a complete XML VTK dataset with points and no point arrays (a file cut
    short is damaged, not a mesh: its arrays may be in the part that is missing)."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
    return b"<VTKFile" in head and b"<Piece" in head and not xml_point_arrays(path) and xml_ends_complete(path)


def _components(tag: bytes) -> int:
    comps = _COMPONENTS.search(tag)
    if comps is None:
        return 1
    text = comps.group(1).strip()
    return int(text) if text.isdigit() else -1  # -1: not a number (a damaged header)


def check_declared(raw) -> None:
    """Each point array read must have the components its XML header declares (VTK takes one
    component for a damaged NumberOfComponents and reads the first values only)."""
    declared = xml_point_arrays(raw.path)
    for name, value in raw.arrays.items():
        want = declared.get(name)
        have = 1 if value.ndim == 1 else int(value.shape[1])
        if want is not None and want != have:
            what = "is not a number" if want < 0 else f"is {want}"
            raise InputError(
                f"{raw.path}: array {name!r} was read with {have} component(s) but its NumberOfComponents {what}; "
                "the file is damaged, re-export it"
            )


def xml_point_arrays(path: str) -> dict[str, int]:
    """``{name: NumberOfComponents}`` of the DataArrays inside ``<PointData>`` of an XML VTK file
    (-1 where the attribute is not a number)."""
    fh, data = _mapped(path)
    try:
        start = data.find(b"<PointData")
        if start < 0:
            return {}
        arrays: dict[str, int] = {}
        pos = start
        while True:  # tag to tag: payloads (base64, ASCII numbers) hold no '<', so this is one pass
            pos = data.find(b"<", pos + 1)
            if pos < 0 or data[pos : pos + 11] == b"</PointData" or data[pos : pos + 13] == b"<AppendedData":
                break
            if data[pos : pos + 10] != b"<DataArray":
                continue
            close = data.find(b">", pos)
            tag = data[pos : close + 1 if close > 0 else len(data)]
            match = _XML_ARRAY.match(tag)
            if match:
                arrays.setdefault(match.group(1).decode(errors="replace"), _components(tag))
            if close < 0:
                break
            pos = close
        return arrays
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


_BASE64 = re.compile(rb"[A-Za-z0-9+/=\s]*")
_INLINE_BINARY = re.compile(rb"<DataArray\b[^>]*?\bformat\s*=\s*[\"']binary[\"'][^>]*>([^<]*)<", re.S)
_APPENDED = re.compile(rb"<AppendedData\b[^>]*?\bencoding\s*=\s*[\"']base64[\"'][^>]*>\s*_([^<]*)<", re.S)


def bad_base64_array(path: str) -> str | None:
    """The name of the first base64 payload (inline array, or the appended block) holding a byte that
    is not base64, else None. VTK's XML reader decodes such a payload up to that byte and leaves
    the rest of the array unset, without an error."""
    fh, data = _mapped(path)
    try:
        for match in _INLINE_BINARY.finditer(data):
            if not _BASE64.fullmatch(match.group(1)):
                name = _XML_ARRAY.match(match.group(0))
                return repr(name.group(1).decode(errors="replace")) if name else "a binary DataArray"
        match = _APPENDED.search(data)
        if match and not _BASE64.fullmatch(match.group(1)):
            return "<AppendedData>"
        return None
    finally:
        if fh is not None:
            data.close()
            fh.close()


def xml_ends_complete(path: str) -> bool:
    """True when the file ends with ``</VTKFile>`` (then blanks): an XML VTK file cut short does not,
    and VTK's XML reader can abort the process on one."""
    with open(path, "rb") as fh:
        if b"<VTKFile" not in fh.read(1024):
            return True  # not an XML VTK file at all: the reader says so
        fh.seek(0, 2)
        size = fh.tell()
        fh.seek(max(size - 256, 0))
        return fh.read().rstrip().endswith(b"</VTKFile>")


_NUMBER = rb"[-+]?(?:(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?|nan|inf|infinity)"
_NUMBERS = re.compile(rb"\s*(?:" + _NUMBER + rb"\s+)*(?:" + _NUMBER + rb"\s*)?", re.I)
_ASCII_ARRAY = re.compile(rb"<DataArray\b([^>]*?\bformat\s*=\s*[\"']ascii[\"'][^>]*)>([^<]*)<", re.S)
_SECTIONS = re.compile(rb"<(PointData|Points|/PointData|/Points)\b")


def bad_ascii_count(path: str, n_points: int) -> str | None:
    """The first ASCII DataArray of ``<Points>``/``<PointData>`` whose number of values is not
    ``n_points`` times its components (VTK's XML reader takes the first values and ignores the
    rest, so a split or merged number shifts every value after it); None when all fit."""
    fh, data = _mapped(path)
    try:
        inside = []
        for match in _ASCII_ARRAY.finditer(data):
            opened = [m.group(1) for m in _SECTIONS.finditer(data, 0, match.start())][-1:]
            if not opened or opened[0].startswith(b"/"):
                continue
            want = n_points * max(_components(match.group(1)), 1)
            have = len(match.group(2).split())
            if not _NUMBERS.fullmatch(match.group(2)):
                have = -1  # a token that is not one number ("0+897"): VTK would read two
            if have != want:
                name = _XML_ARRAY.match(b"<DataArray" + match.group(1) + b">")
                count = "a value that is not a number" if have < 0 else f"{have} values"
                inside.append(f"{name.group(1).decode(errors='replace') if name else 'Points'!r} has {count}, "
                              f"{want} declared")
                break
        return inside[0] if inside else None
    finally:
        if fh is not None:
            data.close()
            fh.close()


_OFFSET = re.compile(rb"<DataArray\b[^>]*?\bformat\s*=\s*[\"']appended[\"'][^>]*?\boffset\s*=\s*[\"']\s*(-?\d+)", re.S)
_HEADER_TYPE = re.compile(rb"\bheader_type\s*=\s*[\"'](UInt32|UInt64)[\"']")
_ENCODING = re.compile(rb"<AppendedData\b[^>]*?\bencoding\s*=\s*[\"'](\w+)[\"']")


def _b64_chars(nbytes: int) -> int:
    return 4 * ((nbytes + 2) // 3)


_TYPE_SIZES = {b"Int8": 1, b"UInt8": 1, b"Int16": 2, b"UInt16": 2, b"Int32": 4, b"UInt32": 4, b"Int64": 8,
               b"UInt64": 8, b"Float32": 4, b"Float64": 8}
_TYPE = re.compile(rb"\btype\s*=\s*[\"'](\w+)[\"']")
_NPOINTS = re.compile(rb"\bNumberOfPoints\s*=\s*[\"']\s*(\d+)\s*[\"']")


def _expected_point_bytes(head: bytes) -> dict[int, tuple[str, int]]:
    """``{offset: (name, bytes)}`` for the appended arrays of ``<Points>``/``<PointData>`` (one piece)."""
    pieces = _NPOINTS.findall(head)
    if len(pieces) != 1:
        return {}
    n = int(pieces[0])
    out = {}
    for match in _OFFSET.finditer(head):
        opened = [m.group(1) for m in _SECTIONS.finditer(head, 0, match.start())][-1:]
        if not opened or opened[0].startswith(b"/"):
            continue
        tag = match.group(0)
        close = head.find(b">", match.start())
        tag = head[match.start() : close + 1]
        vtype = _TYPE.search(tag)
        size = _TYPE_SIZES.get(vtype.group(1)) if vtype else None
        if size is None:
            continue
        name = _XML_ARRAY.match(tag)
        out[int(match.group(1))] = (name.group(1).decode(errors="replace") if name else "Points",
                                    n * max(_components(tag), 1) * size)
    return out


def require_consistent_appended(path: str) -> None:
    """Check the ``<AppendedData>`` blocks of an uncompressed XML VTK file against the arrays'
    ``offset`` attributes: each block (its size header, then the data) must end where the next
    one starts, and the last at the end of the section. A damaged offset or size otherwise makes
    a reader take an array's values from another array's bytes. Compressed files are left to the
    readers (their block headers are checked by zlib)."""
    import base64
    import struct

    with open(path, "rb") as fh:
        opening = fh.read(4096)
    root = opening.find(b"<VTKFile")
    if root >= 0 and b"compressor" in opening[root : opening.find(b">", root)]:
        return  # compressed (the attribute is on <VTKFile>): no need to scan the file for the section
    fh, data = _mapped(path)
    try:
        start = data.find(b"<AppendedData")
        if start < 0:
            return
        head = data[:start]
        if b"compressor" in head:
            return
        encoding = _ENCODING.search(data, start, start + 200)
        encoding = encoding.group(1).decode() if encoding else "raw"
        wide = (_HEADER_TYPE.search(head) or [None, b"UInt32"])[1] == b"UInt64"
        hsize, fmt = (8, "<Q") if wide else (4, "<I")
        if b'byte_order="BigEndian"' in head or b"byte_order='BigEndian'" in head:
            fmt = ">" + fmt[1]
        under = data.find(b"_", start)
        stop = data.rfind(b"</AppendedData")
        if under < 0 or stop < under:
            raise InputError(f"{path}: the <AppendedData> section is damaged (no '_' start or no end tag); re-export it")
        body = data[under + 1 : stop].rstrip(b" \t\r\n")
        offsets = sorted({int(m.group(1)) for m in _OFFSET.finditer(head)})
        expected = _expected_point_bytes(head)
        for i, offset in enumerate(offsets):
            if offset < 0 or offset >= len(body):
                raise InputError(f"{path}: an appended array's offset {offset} lies outside the appended data; re-export it")
            if encoding == "base64":
                header = base64.b64decode(body[offset : offset + _b64_chars(hsize)] + b"==")[:hsize]
                length = struct.unpack(fmt, header)[0] if len(header) == hsize else -1
                end = offset + _b64_chars(hsize) + _b64_chars(length)
            else:
                header = body[offset : offset + hsize]
                length = struct.unpack(fmt, header)[0] if len(header) == hsize else -1
                end = offset + hsize + length
            want = offsets[i + 1] if i + 1 < len(offsets) else len(body)
            if offset in expected and length != expected[offset][1]:
                raise InputError(
                    f"{path}: appended array {expected[offset][0]!r} holds {length} bytes where its header declares "
                    f"{expected[offset][1]} (points x components x type size); the file is damaged, re-export it"
                )
            if length < 0 or end != want:
                raise InputError(
                    f"{path}: the appended block at offset {offset} declares {length} bytes, which do not end where "
                    "the next block starts; the file is damaged, re-export it"
                )
    except (ValueError, struct.error) as error:
        raise InputError(f"{path}: the <AppendedData> section is damaged ({error}); re-export it") from None
    finally:
        if fh is not None:
            data.close()
            fh.close()


def _padded(text: bytes, nbytes: int) -> bool:
    """True when ``text`` (base64 of ``nbytes`` bytes) holds '=' exactly as its padding."""
    pad = (3 - nbytes % 3) % 3
    return text.count(b"=") == pad and (pad == 0 or text.endswith(b"=" * pad))


_NPOINTS_ANY = re.compile(rb"\bNumberOfPoints\s*=\s*[\"']([^\"']*)[\"']")


def require_consistent_inline(path: str) -> None:
    """Check each uncompressed inline ``format="binary"`` DataArray (base64 of a size header and
    the data, encoded together or one after the other) against what can be checked without a
    checksum: the header's byte count must be the array's (points x components x type size, in
    ``<Points>``/``<PointData>``), and the number of base64 characters must be exactly what that
    count encodes, with ``=`` only as padding. A base64 character lost, added or turned into a
    blank or ``=`` shifts or cuts every value after it; these checks catch that. One character
    turned into another base64 character cannot be detected (it changes at most 2 data bytes).
    Any XML file: ``NumberOfPoints`` must be a whole number."""
    import base64
    import binascii
    import struct

    fh, data = _mapped(path)
    try:
        piece = data.find(b"<Piece")
        head = data[: data.find(b">", piece) + 1] if piece >= 0 else b""
        for value in _NPOINTS_ANY.findall(head):
            if not value.strip().isdigit():  # VTK reads "1=" as 1 point and drops the rest silently
                raise InputError(f"{path}: NumberOfPoints {value.decode(errors='replace')!r} is not a whole "
                                 "number; the file is damaged, re-export it")
        if b"compressor" in data[:piece if piece >= 0 else 0] or not _INLINE_BINARY.search(data):
            return
        wide = (_HEADER_TYPE.search(head) or [None, b"UInt32"])[1] == b"UInt64"
        hsize, fmt = (8, "<Q") if wide else (4, "<I")
        if b'byte_order="BigEndian"' in head or b"byte_order='BigEndian'" in head:
            fmt = ">" + fmt[1]
        points = _NPOINTS.findall(data)
        n = int(points[0]) if len(points) == 1 else None
        for match in _INLINE_BINARY.finditer(data):
            tag = match.group(0)[: match.group(0).find(b">") + 1]
            name = _XML_ARRAY.match(tag)
            name = name.group(1).decode(errors="replace") if name else "Points"
            text = re.sub(rb"\s+", b"", match.group(1))
            hchars = _b64_chars(hsize)
            try:
                header = base64.b64decode(text[:hchars], validate=True)[:hsize]
            except (binascii.Error, ValueError):
                header = b""
            length = struct.unpack(fmt, header)[0] if len(header) == hsize else -1
            opened = [m.group(1) for m in _SECTIONS.finditer(data, 0, match.start())][-1:]
            vtype = _TYPE.search(tag)
            size = _TYPE_SIZES.get(vtype.group(1)) if vtype else None
            if n is not None and opened and not opened[0].startswith(b"/") and size is not None:
                want = n * max(_components(tag), 1) * size
                if length != want:
                    raise InputError(
                        f"{path}: inline array {name!r} declares {length} bytes in its header where it needs "
                        f"{want} (points x components x type size); the file is damaged, re-export it"
                    )
            together, apart = _b64_chars(hsize + length), hchars + _b64_chars(length)
            padded_once = len(text) == together and _padded(text, hsize + length)
            padded_twice = len(text) == apart and _padded(text[:hchars], hsize) and _padded(text[hchars:], length)
            if length >= 0 and len(text) in (together, apart) and not (padded_once or padded_twice):
                raise InputError(f"{path}: inline array {name!r} holds base64 padding '=' inside its data"
                                 "; the file is damaged, re-export it")
            if length < 0 or not (padded_once or padded_twice):
                raise InputError(
                    f"{path}: inline array {name!r} has {len(text)} base64 characters where its header's "
                    f"{length} bytes take {together}" + (f" (or {apart}, header encoded apart)" if apart != together else "")
                    + "; the file is damaged, re-export it"
                )
    finally:
        if fh is not None:
            data.close()
            fh.close()
