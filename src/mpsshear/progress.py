"""Progress bars for snapshot loops and solver runs, in one place.

A bar is shown only when it can help: on a terminal (``sys.stderr.isatty()``), and not after
``set_quiet(True)`` (the ``--quiet`` flag) or with the environment variable ``MPSSHEAR_QUIET``
set to a non-empty value. Everything else (pipes, CI logs, tests) gets no bar at all.
"""

from __future__ import annotations

import os
import sys
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")

_QUIET = False


def set_quiet(quiet: bool) -> bool:
    """Silence (``True``) or allow (``False``) every progress bar of this process; return the old setting."""
    global _QUIET
    previous, _QUIET = _QUIET, bool(quiet)
    return previous


def enabled(quiet: bool | None = None) -> bool:
    """Whether a bar would be drawn now: not quiet, not ``MPSSHEAR_QUIET`` and stderr a terminal."""
    if quiet or (quiet is None and _QUIET) or os.environ.get("MPSSHEAR_QUIET"):
        return False
    stream = sys.stderr
    return bool(getattr(stream, "isatty", lambda: False)())


def progress(
    iterable: Iterable[T], *, total: int | None = None, desc: str | None = None, quiet: bool | None = None
) -> Iterator[T]:
    """Iterate over ``iterable`` with a tqdm bar on stderr when :func:`enabled`, plainly otherwise.

    ``total`` is the number of items when ``iterable`` has no ``len``; ``desc`` labels the bar.
    """
    if not enabled(quiet):
        yield from iterable
        return
    from tqdm.auto import tqdm

    with tqdm(iterable, total=total, desc=desc, unit="snap", leave=False, file=sys.stderr, dynamic_ncols=True) as bar:
        yield from bar


def bar(*, total: int, desc: str | None = None, quiet: bool | None = None):
    """A manual bar (``.update(n)``, ``.close()``) for loops driven by futures; a no-op when disabled."""
    if not enabled(quiet):
        return _NullBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="snap", leave=False, file=sys.stderr, dynamic_ncols=True)


class _NullBar:
    """The do-nothing stand-in for a tqdm bar."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
