"""CPU of the scene's neighbour searches and samples inside one default ``wall_shear`` (issue 18, speed).

On the a/l0 = 20 sphere of ``bench_bodies.py`` (181k particles, 5,027 wall points; undeclared and declared as
a sphere), the CPU seconds (``time.process_time``, best of ``--repeat`` calls) spent in ``gather`` (the one
surface search of the fits and its per-sample distances, tangential coordinates and velocity components,
and the subsets later fits take of it) and in ``pairs_within`` outside it (build_scene's searches: normals,
their refinement, osculating surfaces, facing rows, surface elements), beside the whole ``wall_shear``.
Nested calls are counted once. To compare two versions, run this script with each, one after the other
(``PYTHONPATH=<other checkout>/src .venv/bin/python benchmarks/bench_gather.py``), a few times: the machine
is shared, the best of the runs is the figure.

Asserts nothing. Run: ``.venv/bin/python benchmarks/bench_gather.py [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_bodies  # noqa: E402  (beside this script)

import mpsshear  # noqa: E402
from mpsshear.estimators import gather as gather_module  # noqa: E402
from mpsshear.neighbors import pairs as pairs_module  # noqa: E402


def _timed(function, spent: dict):
    """``function`` that adds its CPU seconds to ``spent["t"]`` (calls nested in a timed one not again)."""
    def call(*args, **kwargs):
        if spent["depth"]:
            return function(*args, **kwargs)
        spent["depth"] += 1
        start = time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            spent["t"] += time.process_time() - start
            spent["depth"] -= 1
    return call


def _instrument(spent: dict) -> None:
    """Every module's ``pairs_within`` and ``gather`` name replaced by its timed version."""
    search, gather = pairs_module.pairs_within, gather_module.gather
    timed_search, timed_gather = _timed(search, spent), _timed(gather, spent)
    for module in [m for name, m in list(sys.modules.items()) if name.startswith("mpsshear") and m is not None]:
        if getattr(module, "pairs_within", None) is search:
            module.pairs_within = timed_search
        if getattr(module, "gather", None) is gather:
            module.gather = timed_gather


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    undeclared = bench_bodies.sphere_scene(20, half_width=29)
    declared = bench_bodies.declared_sphere(undeclared)
    spent = {"t": 0.0, "depth": 0}
    _instrument(spent)
    for name, ds in (("undeclared", undeclared), ("declared", declared)):
        part = whole = float("inf")
        for _ in range(args.repeat):
            spent["t"] = 0.0
            start = time.process_time()
            mpsshear.wall_shear(ds)
            whole = min(whole, time.process_time() - start)
            part = min(part, spent["t"])
        print(f"sphere a/l0 = 20, {name:10s}  gather + pairs_within {part:.3f} s   wall_shear {whole:.3f} s", flush=True)


if __name__ == "__main__":
    main()
