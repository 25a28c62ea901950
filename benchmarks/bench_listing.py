"""What listing a folder costs now that each file is judged alone (issue 19.3), side by side in one run.

For a DualSPHysics-like folder (PartFluid_<n>.vtk + PartBound_<n>.vtk, legacy binary, M frames of N
particles) prints, best of ``--repeat``:
- ``list_snapshots`` (every file scanned: is it a mesh, which table fits it);
- the old way's scan, emulated: the mesh check and the table choice on the first frame only;
- ``read_snapshot`` of one frame;
and the ratios: listing per frame / reading one frame (the cost the listing adds to an analysis).

Measured 2026-12-25 (load average 12-15 on 2 cores, loose): 100 frames x 2e4 particles, listing 0.65-0.79 s
(6.5-7.9 ms per frame: two header walks per legacy file, the mesh check and the arrays), the first frame's
scan alone 0.9 ms, reading one frame 30-53 ms: the listing adds 12-27 % of one frame's read per frame,
well under the estimator's time per snapshot.

Usage: python benchmarks/bench_listing.py [--frames 200] [--n 20000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path

import numpy as np

from mpsshear.io import list_snapshots, read_snapshot, registry, solvers
from mpsshear.io import testing as T
from mpsshear.io.table_of import components_of, names_of
from timing import best_of  # benchmarks/timing.py, beside this script


def _write(folder: Path, frames: int, n: int) -> None:
    rng = np.random.default_rng(0)
    nf, nb = int(n * 0.8), n - int(n * 0.8)
    for k in range(frames):
        parts = {}
        for name, m, kind in (("Fluid", nf, 3), ("Bound", nb, 0)):
            pos = rng.random((m, 3))
            pos[:, 1] = 0.0
            parts[name] = {"position": pos, "velocity": rng.normal(size=(m, 3)), "type": np.full(m, kind),
                           "idp": np.arange(m), "rhop": np.full(m, 1000.0), "press": np.zeros(m)}
        T.write_dualsphysics(folder, k, parts)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--n", type=int, default=20000, help="particles per frame")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        _write(folder, args.frames, args.n)
        refs = list_snapshots(folder)

        def first_only():
            files = refs[0].files
            for f in files:
                registry.reader_for(f).is_mesh(f)
            solvers.choose_table(names_of(files), Path(files[0]).name, files[0], schema=None, case_kinds=None,
                                 components=components_of(files))

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            listing = best_of(lambda: list_snapshots(folder), args.repeat)[0]
            old = best_of(first_only, args.repeat)[0]
            read = best_of(lambda: read_snapshot(refs[0]), args.repeat)[0]
    per_frame = listing / args.frames
    print(f"{args.frames} frames x {args.n} particles (2 files per frame)")
    print(f"list_snapshots (each file judged):   {listing:.4f} s ({per_frame * 1e3:.3f} ms per frame)")
    print(f"the first frame's scan (the old way): {old:.4f} s")
    print(f"read_snapshot of one frame:          {read:.4f} s")
    print(f"listing per frame / reading a frame: {per_frame / read:.3f}")
    print(f"listing / the first frame's scan:    {listing / old:.1f}")


if __name__ == "__main__":
    main()
