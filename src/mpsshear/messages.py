"""Messages to the user (a flipped normal corrected, files set aside, snapshots skipped...).

:func:`tell` is how ``analyze`` and ``info`` say them. Called from Python, a message is a
``warnings.warn`` (``pytest.warns``, ``warnings.catch_warnings`` and filters apply). Inside
:func:`to_stderr` (the command line), it is printed on stderr as one line, each distinct message
once, whatever the warnings filter says: ``PYTHONWARNINGS=ignore`` in a batch script hides Python's
warnings, not what the command has to tell its user. Imports nothing of mpsshear.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from typing import Callable, Iterator

_listeners: list[Callable[[str], None]] = []


def tell(message, category: type[Warning] = UserWarning, stacklevel: int = 2) -> None:
    """Say ``message`` (str or a Warning) to the user: to the active :func:`to_stderr` printer, else
    as a warning of ``category`` (a Warning instance keeps its own class)."""
    if _listeners:
        _listeners[-1](str(message))
        return
    if isinstance(message, Warning):
        warnings.warn(message, stacklevel=stacklevel + 1)
    else:
        warnings.warn(message, category, stacklevel=stacklevel + 1)


@contextlib.contextmanager
def to_stderr(prefix: str = "mpsshear: warning: ", stream=None) -> Iterator[list[str]]:
    """Print every message :func:`tell` gets meanwhile on ``stream`` (default: the current
    ``sys.stderr``), one line each, a message said again not repeated; yields the list of lines said."""
    said: list[str] = []
    seen: set[str] = set()

    def printer(text: str) -> None:
        if text in seen:
            return
        seen.add(text)
        said.append(text)
        print(f"{prefix}{text}", file=stream or sys.stderr, flush=True)

    _listeners.append(printer)
    try:
        yield said
    finally:
        _listeners.remove(printer)
