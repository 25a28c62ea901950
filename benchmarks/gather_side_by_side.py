"""CPU in ``gather`` inside one default ``wall_shear``: another checkout's gather and this one's, alternating in one process.

On the a/l0 = 20 sphere of ``bench_bodies.py`` (undeclared and declared), the CPU seconds (``time.process_time``)
spent in ``gather`` (its ``_gather`` search + samples and ``_served`` subsets) inside one default ``wall_shear``,
with the other checkout's ``estimators/gather.py`` and ``geometry/base.sphere_foot_components`` swapped in, and
with this checkout's, the two alternating call by call (best of ``--repeat`` each: the shared machine's load
moves both alike), and whether the two give the same wall shear stress to the bit. The rest of the call (scene,
fits) is this checkout's in both.

Asserts nothing. Run (the start of round 2, say):
``git archive 67191a4 src | tar -x -C /tmp/old && .venv/bin/python benchmarks/gather_side_by_side.py --other /tmp/old/src``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
import types
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import bench_bodies  # noqa: E402  (beside this script)

import mpsshear  # noqa: E402
import mpsshear.geometry as geometry  # noqa: E402
from mpsshear.estimators import gather as gather_module  # noqa: E402


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--other", required=True, help="the other checkout's src directory")
    ap.add_argument("--repeat", type=int, default=8)
    a = ap.parse_args()
    other = Path(a.other) / "mpsshear"
    old_base = _load("other_base", other / "geometry" / "base.py")
    old = _load("other_gather", other / "estimators" / "gather.py")
    old.geometry = types.SimpleNamespace(**{k: getattr(geometry, k) for k in dir(geometry) if not k.startswith("__")})
    old.geometry.sphere_foot_components = old_base.sphere_foot_components
    spent = [0.0]

    def timed(function):
        def call(*args, **kwargs):
            start = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent[0] += time.process_time() - start
        return call

    versions = {"other": (timed(old._gather), timed(old._served)),
                "this": (timed(gather_module._gather), timed(gather_module._served))}
    ds = bench_bodies.sphere_scene(20, half_width=29)
    warnings.simplefilter("ignore")
    for name, d in (("undeclared", ds), ("declared", bench_bodies.declared_sphere(ds))):
        best = {k: [np.inf, np.inf] for k in versions}
        shear = {}
        for i in range(a.repeat):  # a loop over alternating calls
            for k in (("other", "this") if i % 2 == 0 else ("this", "other")):
                gather_module._gather, gather_module._served = versions[k]
                spent[0] = 0.0
                start = time.process_time()
                res = mpsshear.wall_shear(d)
                whole = time.process_time() - start
                best[k] = [min(best[k][0], spent[0]), min(best[k][1], whole)]
                shear[k] = res["wall_shear_stress"].values
        g0, g1 = best["other"][0], best["this"][0]
        print(f"{name:10s} gather other {g0:.4f} s  this {g1:.4f} s  ratio {g1 / g0:.3f} | wall_shear other "
              f"{best['other'][1]:.4f} s  this {best['this'][1]:.4f} s | wall shear stress bit-equal "
              f"{np.array_equal(shear['other'], shear['this'], equal_nan=True)}", flush=True)


if __name__ == "__main__":
    main()
