"""ParaView collections (``.pvd``): the list of (time [s], file) of a series, read as data."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from mpsshear.errors import InputError

NAME = "pvd"
EXTENSIONS = (".pvd",)


def sniff(path: str) -> bool:
    with open(path, "rb") as fh:
        head = fh.read(512)
    return b"Collection" in head


def entries(path: str) -> list[tuple[float | None, str, str]]:
    """``(time, part, absolute file path)`` for every DataSet, in file order.

    ``time`` comes from the ``timestep`` attribute (None if absent); ``part`` from ``part``
    (several parts at one time form one snapshot).
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as error:
        raise InputError(f"{path}: the collection is not valid XML ({error}); rewrite the .pvd or open the folder") from None
    base = Path(path).parent
    out = []
    for ds in root.iter():
        if not ds.tag.endswith("DataSet"):
            continue
        file_name = ds.get("file")
        if not file_name:
            raise InputError(f"{path}: a <DataSet> has no 'file' attribute; fix the .pvd or open the folder")
        raw_time = ds.get("timestep")
        try:
            time = float(raw_time) if raw_time not in (None, "") else None
        except ValueError:
            raise InputError(f"{path}: timestep={raw_time!r} is not a number; fix the .pvd") from None
        out.append((time, ds.get("part", "0"), str((base / file_name).resolve())))
    if not out:
        raise InputError(f"{path}: the collection lists no DataSet; open the folder of snapshots instead")
    return out
