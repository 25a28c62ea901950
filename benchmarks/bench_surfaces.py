"""Speed of walls as geometry: surface sampling + estimation against the same count of wall particles.

The scene is bench_estimators' steady Poiseuille strip (2D, resolution 20, periodic along x):
``nx`` fluid columns of 19 rows between two walls. "particles" estimates at the facing wall
particles (the MPS wall rows and their dummies as written); "samples" drops every wall and dummy
particle and declares the two walls as planes, so that ``wall_shear`` places the surface sample
points (one per spacing: as many as facing wall particles) and estimates there. Both are the whole
``mpsshear.wall_shear`` call, timed best of ``--repeat`` runs, alternated in one process (the
machine is shared: ratios are steadier than times). A third column does the same with the walls
given as line meshes (VTP polylines), whose distances VTK measures once per fluid particle.

Run: ``.venv/bin/python benchmarks/bench_surfaces.py [--quick] [--repeat N]``. Asserts nothing.

Measured 2026-12-16 on the shared 2-core machine (load average 8-11 from other engineers' runs, so
times are about twice the quiet ones; best of 3, ``nice -n 10``):

    fluid / walls     particles s  samples s  ratio   mesh s  ratio
    9.5e4 / 1e4          0.212       0.166     0.78    0.866   4.08   (first run)
    9.5e4 / 1e4          0.179       0.281     1.57    1.017   5.67   (second run; 0.187 / 0.189 = 1.01,
                                                                       mesh 3.90, best of 5 in a third)
    9.5e5 / 1e5          2.121       1.845     0.87   10.943   5.16   (first run, before the mesh
                                                                       walls shared one VTK query)
    9.5e5 / 1e5          3.873       3.833     0.99   14.011   3.62   (second run)

At 1e5 samples the goal (within 1.3x of the wall particles) holds: sampling is cheaper than the
facing-row and surface-element searches the particles need, and the fits are the same. At 1e4 the
ratio moves with the load (0.8-1.6; the fixed costs of one scene per wall weigh more). Mesh walls
cost 3.6-5.7x: the VTK distance (vtkDistancePolyDataFilter) of every fluid particle near the walls,
about 1 us each at best here, against the plane's exact arithmetic.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import mpsshear
from mpsshear import synthetic
from mpsshear.datamodel import FLUID, case_of


def fluid_only(ds):
    return ds.isel(particle=np.flatnonzero(ds["kind"].isel(time=0).values == FLUID))


def mesh_case(case, folder: Path):
    """The case with both walls given as polylines along the strip (VTP files in ``folder``)."""
    import pyvista as pv

    lo, hi = case["periodic"]["x"]
    walls = []
    for wall in case["walls"]:
        y = wall["surface"]["plane"]["point"][1]
        path = folder / f"{wall['name']}.vtp"
        pv.lines_from_points(np.array([[lo, y, 0.0], [0.5 * (lo + hi), y, 0.0], [hi, y, 0.0]])).save(path)
        walls.append({**wall, "surface": {"mesh": str(path)}, "motion": {}})
    return {**case, "walls": walls}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1e4 walls only")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-mesh", action="store_true", help="skip the mesh column")
    args = parser.parse_args(argv)
    sizes = [5000] if args.quick else [5000, 50000]
    print(f"{'fluid':>9} {'walls':>7} {'samples':>7} {'particles s':>11} {'samples s':>9} {'ratio':>6}"
          f" {'mesh s':>7} {'ratio':>6} {'max |diff|':>10}")
    for nx in sizes:
        l0 = 0.2 / 20
        ds = synthetic.poiseuille_channel(20, strip_length=nx * l0)
        bare = fluid_only(ds)
        case = case_of(ds)
        planes = {**case, "walls": [{**w, "motion": {}} for w in case["walls"]]}
        with tempfile.TemporaryDirectory() as folder:
            meshes = mesh_case(case, Path(folder))
            runs = {"particles": lambda: mpsshear.wall_shear(ds),
                    "samples": lambda: mpsshear.wall_shear(bare, case=planes)}
            if not args.no_mesh:
                runs["mesh"] = lambda: mpsshear.wall_shear(bare, case=meshes)
            best = {k: np.inf for k in runs}
            out = {}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for _ in range(args.repeat):  # alternated: the load moves both alike
                    for key, fn in runs.items():
                        t0 = time.perf_counter()
                        out[key] = fn()
                        best[key] = min(best[key], time.perf_counter() - t0)
        n_walls = out["particles"].sizes["wall"]
        n_samples = out["samples"].sizes["wall"]
        ref = np.sort(out["particles"]["shear_rate"].values[0])
        diff = np.abs(np.sort(out["samples"]["shear_rate"].values[0]) - ref).max() if n_samples == n_walls else np.nan
        mesh_t = best.get("mesh", np.nan)
        print(f"{int((ds['kind'].values[0] == FLUID).sum()):9d} {n_walls:7d} {n_samples:7d} {best['particles']:11.3f} "
              f"{best['samples']:9.3f} {best['samples'] / best['particles']:6.2f} {mesh_t:7.3f} "
              f"{mesh_t / best['particles']:6.2f} {diff:10.1e}")
    print("ratio: (surface sampling + estimation) / (estimation at the same count of wall particles); goal <= 1.3. "
          "max |diff|: largest difference [1/s] of the sorted shear rates, samples against particles.")


if __name__ == "__main__":
    main()
