"""CPU of ``build_scene`` alone on the a/l0 = 20 sphere of bench_bodies.py (issue 18, building the scene).

The arguments are those ``wall_shear`` passes it (captured from one default call), undeclared and declared;
prints the best of ``--repeat`` CPU times. Asserts nothing. To compare two versions, run this file from
each checkout one after the other, interleaved (the machine is shared: ratios side by side, never one run
against a remembered number). Run: ``.venv/bin/python benchmarks/bench_scene.py [--repeat N] [--profile]``.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib
import pstats
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_bodies  # noqa: E402
from timing import best_of  # noqa: E402

import mpsshear  # noqa: E402


def scene_arguments(ds):
    """The (args, kwargs) of the ``build_scene`` call of ``mpsshear.wall_shear(ds)``."""
    module = importlib.import_module("mpsshear.estimators.wall_shear")
    original, seen = module.build_scene, {}

    def capture(*args, **kwargs):
        seen["call"] = (args, kwargs)
        return original(*args, **kwargs)

    module.build_scene = capture
    try:
        mpsshear.wall_shear(ds)
    finally:
        module.build_scene = original
    return original, seen["call"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--profile", action="store_true", help="a cProfile of one undeclared build")
    opts = parser.parse_args()
    warnings.simplefilter("ignore")
    ds = bench_bodies.sphere_scene(20, half_width=29)
    for name, data in (("undeclared", ds), ("declared", bench_bodies.declared_sphere(ds))):
        build, (args, kwargs) = scene_arguments(data)
        seconds, scene = best_of(lambda: build(*args, **kwargs), opts.repeat, clock=time.process_time)
        print(f"{name:10s} build_scene {seconds:.4f} s CPU  ({scene.n_walls} wall points)", flush=True)
        if opts.profile and name == "undeclared":
            prof = cProfile.Profile(time.process_time)
            prof.runcall(build, *args, **kwargs)
            pstats.Stats(prof).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
