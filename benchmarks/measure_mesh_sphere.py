"""Forces on a Stokes sphere whose wall is declared as a triangle mesh (STL), against the declared sphere
and the undeclared wall (osculating spheres from the wall particles), on the jittered layouts of
:func:`mpsshear.synthetic_bodies.sphere_in_stream` (MPS wall rows, jitter 0.15, seeds 0-2), default method.

Run: ``.venv/bin/python benchmarks/measure_mesh_sphere.py [a/l0 ...] [--mesh N ...] [--seeds K] [--walls W,...]
[--style mps|sph]``
(``--mesh N``: ``pyvista.Sphere`` with N x N theta/phi resolution; default a/l0 = 10, meshes 200 and 40).
Prints per row the viscous, pressure and total force error (%) against 4 pi, 2 pi and 6 pi mu a U, the
fraction of wall points ok, the fitted curvature (osculating spheres and cylinders, unestimated) and the
facets' largest sag in spacings. The numbers of docs/bodies.md ("3D meshes") come from here.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import mpsshear
from mpsshear import synthetic_bodies as sb


def _args(argv):
    res, meshes, seeds, walls, style, key = [], [], 3, ["mesh", "none", "sphere"], "mps", None
    for a in argv:
        if a.startswith("--"):
            key = a
        elif key == "--mesh":
            meshes.append(int(a))
        elif key == "--seeds":
            seeds = int(a)
        elif key == "--walls":
            walls = a.split(",")
        elif key == "--style":
            style = a
        else:
            res.append(float(a))
    return res or [10.0], meshes or [200, 40], seeds, walls, style


def _mesh_case(ds, path: str):
    case = json.loads(ds.attrs["case"])
    case["walls"][0]["surface"] = {"mesh": path}
    ds.attrs["case"] = json.dumps(case)
    return ds


def main(argv=None) -> int:
    import pyvista as pv

    res_list, meshes, seeds, walls, style = _args(sys.argv[1:] if argv is None else argv)
    tmp = Path(tempfile.mkdtemp())
    for res in res_list:
        rows = []
        for label in walls:
            for n in (meshes if label == "mesh" else [None]):
                path = None
                if n is not None:
                    path = str(tmp / f"sphere{n}.stl")
                    pv.Sphere(radius=sb.RADIUS, theta_resolution=n, phi_resolution=n).triangulate().save(path)
                errs, oks, secs, curv = [], [], [], {}
                for seed in range(seeds):
                    ds = sb.sphere_in_stream(res, seed=seed, declare_surface=(label == "sphere"), wall_style=style)
                    if path is not None:
                        ds = _mesh_case(ds, path)
                    case = json.loads(ds.attrs["case"])
                    mu = case["fluid"]["viscosity"]
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        t0 = time.perf_counter()
                        r = mpsshear.wall_shear(ds)
                        f = mpsshear.drag(r)
                        secs.append(time.perf_counter() - t0)
                    scale = np.pi * mu * sb.RADIUS * sb.STREAM_SPEED
                    errs.append([100 * (f[k].values.ravel()[0] / (c * scale) - 1)
                                 for k, c in (("viscous_force", 4), ("pressure_force", 2), ("total_force", 6))])
                    oks.append(float(np.mean(r["status"].values[0] == 0)))
                    curv = json.loads(r.attrs.get("wall_curvature", "{}")).get("body", {})
                e = np.array(errs)
                name = (f"mesh {n}x{n}" if n else label) + ("" if style == "mps" else f" {style}")
                rows.append(f"a/l0 {res:g} {name:14s} viscous {e[:, 0].mean():+6.2f} % (seeds {np.round(e[:, 0], 2)})  "
                            f"pressure {e[:, 1].mean():+6.2f} %  total {e[:, 2].mean():+6.2f} % (max |.| "
                            f"{np.abs(e[:, 2]).max():.2f})  ok {np.mean(oks):.3f}  {np.mean(secs):.1f} s  "
                            f"{ {k: v for k, v in curv.items() if k != 'reason'} }")
                print(rows[-1], flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
