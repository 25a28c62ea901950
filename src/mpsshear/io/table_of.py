"""Which solver table each group of files of a listing takes, from that group's own files (cheap header
scans, no array decoded): the first file never types the others."""

from __future__ import annotations

from pathlib import Path

from mpsshear.errors import InputError
from mpsshear.io import registry, solvers


def names_of(files: tuple[str, ...]) -> list[str]:
    """The point-array names of ``files`` (first seen first); a file that cannot be scanned adds none."""
    names: list[str] = []
    for path in files:
        try:
            names += registry.reader_for(path).array_names(path)
        except (OSError, ValueError, InputError):
            continue
    return list(dict.fromkeys(names))


def components_of(files: tuple[str, ...]) -> dict[str, int]:
    """``{point array name: components}`` of ``files``; a file that cannot be scanned adds none."""
    out: dict[str, int] = {}
    for path in files:
        try:
            out.update(registry.reader_for(path).array_components(path))
        except (OSError, ValueError, InputError):
            continue
    return out


def tables_of(groups, kinds: dict | None, prefix) -> list[dict | None]:
    """The solver table of each group, from its own files' array names (cheap scans, one choice per
    distinct layout and stream): the first file never types the others. None where a group's files
    cannot be scanned (damaged: named when read) or fit no table while others do; when no group gets
    a table, the first group's reason is raised. ``groups``: ``(files, number, time)`` per time step;
    ``kinds``: the case's; ``prefix``: a file's stream name (a layout is chosen once per stream)."""
    cache: dict[tuple, dict] = {}
    out: list[dict | None] = []
    first_error = None
    for files, _, _ in groups:
        readable = all(Path(f).is_file() for f in files)
        components = components_of(files) if readable else {}
        names = (list(components) or names_of(files)) if readable else []  # one header walk, not two
        if not names:
            out.append(None)
            continue
        key = (tuple(names), tuple(sorted(components.items())), tuple(prefix(f) for f in files))
        if key not in cache:
            try:
                cache[key] = solvers.choose_table(names, Path(files[0]).name, files[0], schema=None,
                                                  case_kinds=kinds, components=components)
            except InputError as error:
                first_error = first_error or error
                cache[key] = None
        out.append(cache[key])
    if first_error is not None and all(t is None for t in out):
        raise first_error
    return out
