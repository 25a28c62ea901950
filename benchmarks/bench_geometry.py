"""Time and peak memory of the scene's geometry in 3D with estimated normals (no declared surfaces).

1. The whole default estimate (mpsshear.wall_shear) at about 1e6 fluid / 1e5 wall particles in 3D
   with estimated normals: time and peak memory (goal: under 3 GB).
2. Orienting estimated normals toward the fluid: the k-nearest query now used
   (geometry.estimate_normals, ``ORIENT_NEIGHBORS`` nearest fluid within 12 spacings, in chunks)
   against the previous fixed-radius search (every fluid particle within 12 spacings of every wall
   particle, one pair array), at sizes where the previous one can run.

Peak memory is tracemalloc's peak of the call (numpy's buffers are traced) and the process's
maximum resident set (resource.getrusage). Prints figures; asserts nothing.

Run: ``nice .venv/bin/python benchmarks/bench_geometry.py [--quick]`` (quick: about 1e5 fluid).

Measured 2026-12-16 (2 cores, load average 8-10 from other engineers' runs: times move 2x with it):
1e6 fluid / 1e5 wall particles, wall_shear 47-80 s, tracemalloc peak 1.29 GB, max RSS 1.48 GB.
Orientation at 5e4 fluid / 1e4 walls: now 0.4-0.9 s and 55 MB (the whole estimate_normals), the
previous fixed-radius step alone 33-65 s and 3,445 MB; at 1e6 / 1e5 now 8-10 s and 570 MB (the
previous one raised MemoryError there). Both orient every normal alike where both run.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np

import mpsshear
from mpsshear import geometry, synthetic
from mpsshear.datamodel import FLUID, WALL, case_of
from mpsshear.neighbors import make_box, pairs_within


def measured(fn):
    """(seconds, tracemalloc peak [bytes], result) of one call."""
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return seconds, peak, out


def rss_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux


def channel(rows: int, columns: int, layers: int):
    """A 3D Poiseuille strip: ``rows - 1`` fluid rows, ``columns`` along x, ``layers`` along z."""
    l0 = 0.2 / rows
    ds = synthetic.poiseuille_channel(rows, strip_length=columns * l0, dimension=3, depth_layers=layers,
                                      declare_surfaces=False)
    return ds, l0


def previous_orientation(wall, fluid, radius, box):
    """The previous sign step: the summed displacement to EVERY fluid particle within ``radius``."""
    pairs = pairs_within(fluid, wall, radius, box=box)
    return np.stack([np.bincount(pairs.query, pairs.displacement[:, k], len(wall)) for k in range(3)], axis=1)


def orientation(sizes):
    print("\n== 2. orienting estimated normals (3D channel walls), 12-spacing reach ==")
    print(f"{'fluid':>9} {'walls':>7} {'now s':>7} {'now MB':>8} {'before s':>9} {'before MB':>10} {'same sign':>9}")
    for rows, columns, layers, with_previous in sizes:
        ds, l0 = channel(rows, columns, layers)
        kind, pos = ds["kind"].values[0], ds["position"].values[0]
        box = make_box(case_of(ds)["periodic"], 3)
        wall, fluid = pos[kind == WALL], pos[kind == FLUID]
        pca = 4.8 * l0
        t_now, m_now, (normal, _, _) = measured(lambda: geometry.estimate_normals(wall, fluid, pca, box=box,
                                                                                  orient_radius=12 * l0))
        if with_previous:
            t_old, m_old, toward = measured(lambda: previous_orientation(wall, fluid, 12 * l0, box))
            same = float(np.mean(np.einsum("ij,ij->i", toward, normal) > 0))
            before = f"{t_old:9.2f} {m_old / 1e6:10.0f} {same:9.4f}"
        else:
            before = f"{'-':>9} {'-':>10} {'-':>9}"
        print(f"{len(fluid):9d} {len(wall):7d} {t_now:7.2f} {m_now / 1e6:8.0f} {before}")
    print("now: geometry.estimate_normals in full (PCA + k-nearest orientation); before: the previous "
          "orientation step alone (fixed-radius pairs); same sign: fraction of normals the two orient alike")


def whole(rows, columns, layers):
    print("\n== 1. wall_shear, default method, 3D, estimated normals ==")
    ds, l0 = channel(rows, columns, layers)
    kind = ds["kind"].values[0]
    case = dict(case_of(ds))
    t, peak, res = measured(lambda: mpsshear.wall_shear(ds, case=case))
    status = res["status"].values[0]
    print(f"fluid {int((kind == FLUID).sum())}, wall particles {int((kind == WALL).sum())}, estimated "
          f"{res.sizes['wall']}: {t:.1f} s, tracemalloc peak {peak / 1e9:.2f} GB, process max RSS {rss_gb():.2f} GB; "
          f"status ok {np.mean(status == 0):.4f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="about 1e5 fluid only")
    args = parser.parse_args(argv)
    # (rows, columns, layers, run the previous orientation too)
    sizes = [(11, 50, 20, True), (11, 100, 50, True)]
    if not args.quick:
        sizes.append((21, 250, 200, False))
    whole(*((11, 100, 50) if args.quick else (21, 250, 200)))  # first: the process's max RSS is its own
    orientation(sizes)


if __name__ == "__main__":
    main()
