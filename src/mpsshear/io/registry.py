"""The explicit registry of file formats: extension -> reader module (no import-time magic).

A reader module provides ``NAME``, ``EXTENSIONS``, ``sniff(path)``, ``read(path) -> RawSnapshot``,
``array_names(path)``, ``array_components(path)`` and ``is_mesh(path)`` (cheap: no array decoded). The ``.pvd``
collection is not a snapshot format but a series index (:mod:`mpsshear.io.pvd`).
"""

from __future__ import annotations

from pathlib import Path

from mpsshear.errors import InputError
from mpsshear.io import legacy_vtk, vtp, vtu

#: snapshot readers, in sniffing order
READERS = (vtu, vtp, legacy_vtk)
#: extension (lower case, with dot) -> reader module
BY_EXTENSION = {ext: module for module in READERS for ext in module.EXTENSIONS}
SERIES_EXTENSIONS = (".pvd",)


def is_snapshot_file(path) -> bool:
    """True when ``path``'s extension names a snapshot format (temporary files excluded)."""
    name = Path(path).name
    return Path(name).suffix.lower() in BY_EXTENSION and ".tmp-" not in name and ".raw-" not in name


def reader_for(path) -> object:
    """The reader module for ``path``: by extension, else by sniffing its first bytes."""
    module = BY_EXTENSION.get(Path(path).suffix.lower())
    if module is not None:
        return module
    from mpsshear.io.raw import require_readable

    require_readable(path)  # sniffing opens the file: never a FIFO
    try:
        for candidate in READERS:
            if candidate.sniff(str(path)):
                return candidate
    except OSError as error:
        raise InputError(f"{path}: cannot be opened ({error.strerror}); check the path and permissions") from None
    known = ", ".join(sorted(BY_EXTENSION) + list(SERIES_EXTENSIONS))
    raise InputError(f"{path}: not a particle file mpsshear reads; give a {known} file or a folder of them")
