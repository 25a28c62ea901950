"""The benchmarks' one timer: the best of a few calls (the machine is shared, so the smallest time is
the call's own cost). Imported by the scripts beside it (``python benchmarks/x.py`` puts this folder
on the path)."""

from __future__ import annotations

import gc
import time


def best_of(fn, repeat: int = 3, *, clock=time.perf_counter, collect: bool = False):
    """Smallest ``clock`` time [s] of ``repeat`` calls of ``fn`` and the last call's result.
    ``clock``: ``time.perf_counter`` (wall clock) or ``time.process_time`` (the process's CPU, steadier
    on a machine with more runnable processes than cores); ``collect``: a garbage collection before
    each call, outside the timing."""
    best, out = float("inf"), None
    for _ in range(repeat):
        if collect:
            gc.collect()
        start = clock()
        out = fn()
        best = min(best, clock() - start)
    return best, out
