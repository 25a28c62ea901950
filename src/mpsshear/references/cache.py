"""On-disk cache of computed references: one ``.npz`` per parameter set, keyed by a hash.

The folder: ``cache_dir`` if given, else ``$MPSSHEAR_CACHE``, else ``~/.cache/mpsshear``, with a
``references/`` subfolder. A file is written atomically (temporary name, then ``os.replace``), so
a killed run never leaves a partial entry; an unreadable entry is recomputed.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

#: bump when the computation changes, so that old entries are not reused
VERSION = 1


def folder(cache_dir: str | Path | None = None) -> Path:
    """The cache folder (created)."""
    base = Path(cache_dir) if cache_dir is not None else Path(os.environ.get("MPSSHEAR_CACHE", Path.home() / ".cache" / "mpsshear"))
    out = base / "references"
    out.mkdir(parents=True, exist_ok=True)
    return out


def path_for(kind: str, params: dict, cache_dir: str | Path | None = None) -> Path:
    """The entry of reference ``kind`` with ``params`` (JSON-serialisable)."""
    text = json.dumps({"kind": kind, "version": VERSION, **params}, sort_keys=True)
    return folder(cache_dir) / f"{kind}-{hashlib.sha1(text.encode()).hexdigest()[:16]}.npz"


def load(path: Path) -> dict | None:
    """The arrays of an entry, or None if it is missing or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, KeyError):
        return None


def save(path: Path, arrays: dict) -> None:
    """Write ``arrays`` (name -> array or scalar) to ``path`` atomically."""
    tmp = path.with_name(f"{path.stem}.tmp-{os.getpid()}.npz")
    try:
        np.savez(tmp, **arrays)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
