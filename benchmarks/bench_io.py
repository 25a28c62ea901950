"""Reading speed and memory of mpsshear.io against a bare meshio.read (figures only, no asserts).

Prints, for an N-particle 2D VTU written by the reference solver's writer (default N = 1e6):
- time of ``open_snapshot`` / time of ``meshio.read`` on the same file (goal: at most 1.15);
- peak traced memory (tracemalloc) of each, relative to the size of the arrays returned;
- for a series of several snapshots, the peak of ``iter_snapshots`` relative to one snapshot
  (lazy reading holds one snapshot at a time, so this stays near 1).

Usage: python benchmarks/bench_io.py [--n 1000000] [--repeat 3] [--series 4]
"""

from __future__ import annotations

import argparse
import gc
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from timing import best_of  # benchmarks/timing.py, beside this script


def _best_time(fn, repeat: int) -> float:
    """Smallest wall-clock time [s] of ``repeat`` calls, a garbage collection before each."""
    return best_of(fn, repeat, collect=True)[0]


def _peak(fn) -> tuple[int, object]:
    gc.collect()
    tracemalloc.start()
    result = fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak, result


def _write(folder: Path, n: int, count: int) -> list[Path]:
    from reference_solver.writer import SeriesWriter

    rng = np.random.default_rng(0)
    writer = SeriesWriter(folder, name="bench", case={"dimension": 2})
    paths = []
    for i in range(count):
        kind = np.zeros(n, np.int32)
        kind[: n // 10] = 1
        kind[n // 10 : n // 5] = 2
        paths.append(writer.write(0.01 * i, rng.random((n, 2)), {
            "velocity": rng.normal(size=(n, 2)), "kind": kind, "pressure": rng.normal(size=n),
            "number_density": rng.random(n), "particle_id": np.arange(n, dtype=np.int32),
        }))
    return paths


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="particles per snapshot")
    parser.add_argument("--repeat", type=int, default=5, help="timing repeats (best of)")
    parser.add_argument("--series", type=int, default=4, help="snapshots in the lazy-series test")
    args = parser.parse_args(argv)

    import meshio

    from mpsshear.io import iter_snapshots, open_snapshot

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        start = time.perf_counter()
        path = _write(folder / "one", args.n, 1)[0]
        print(f"write {args.n} particles (VTU, zlib): {time.perf_counter() - start:.2f} s, {path.stat().st_size / 1e6:.1f} MB")

        open_snapshot(path)  # warm imports (VTK, jsonschema) outside the timing
        meshio.read(path)
        t_meshio, t_ours = np.inf, np.inf
        for _ in range(args.repeat):  # interleaved, best of each: the machine is shared
            t_meshio = min(t_meshio, _best_time(lambda: meshio.read(path), 1))
            t_ours = min(t_ours, _best_time(lambda: open_snapshot(path), 1))
        print(f"meshio.read:    {t_meshio:.3f} s")
        print(f"open_snapshot:  {t_ours:.3f} s")
        print(f"ratio open_snapshot / meshio.read = {t_ours / t_meshio:.3f} (goal <= 1.15)")

        peak_meshio, mesh = _peak(lambda: meshio.read(path))
        size_meshio = mesh.points.nbytes + sum(a.nbytes for a in mesh.point_data.values()) + sum(c.data.nbytes for c in mesh.cells)
        del mesh
        peak_ours, ds = _peak(lambda: open_snapshot(path))
        size_ours = sum(v.nbytes for v in ds.data_vars.values())
        del ds
        print(f"peak memory meshio.read   / its arrays:  {peak_meshio / size_meshio:.2f} ({peak_meshio / 1e6:.0f} MB / {size_meshio / 1e6:.0f} MB)")
        print(f"peak memory open_snapshot / its arrays:  {peak_ours / size_ours:.2f} ({peak_ours / 1e6:.0f} MB / {size_ours / 1e6:.0f} MB)")

        n_series = max(args.n // 4, 1000)
        series_paths = _write(folder / "series", n_series, args.series)
        peak_one, _ = _peak(lambda: open_snapshot(series_paths[0]))

        def walk():
            total = 0.0
            for snap in iter_snapshots(folder / "series"):
                total += float(np.nanmean(snap["velocity"].values))
                del snap  # analysis holds one snapshot at a time
            return total

        peak_iter, _ = _peak(walk)
        print(f"iter_snapshots over {args.series} x {n_series} particles: peak / one snapshot's peak = {peak_iter / peak_one:.2f} (lazy: ~1)")


if __name__ == "__main__":
    main()
