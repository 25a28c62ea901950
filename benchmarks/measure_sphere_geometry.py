"""Viscous drag on a Stokes sphere: what the geometry alone achieves (declared sphere, true distances and
foot frames) against the undeclared wall, at a/l0 = 5, 10, 20, default method and ``quadratic``.

Layout (a small local one, unjittered; the jittered layouts are in mpsshear.synthetic_bodies): a cubic fluid lattice
of spacing l0 outside the sphere, from one spacing out to 8 spacings out; an MPS wall row on the surface
(equal-area points, :func:`mpsshear.geometry.sphere.sphere_points`) and 2 dummy rows inside. The exact
flow (PHYSICS.md section 7): uniform flow U e_x past a sphere at rest, viscous drag 4 pi mu a U.

Run: ``.venv/bin/python benchmarks/measure_sphere_geometry.py [a/l0 ...]``.

Measured 2026-12-25 (viscous drag error, %, at a/l0 = 5 / 10 / 20; ``compatible`` equals ``quadratic``
here: without a pressure field its balance is unknown and it falls back to ``quadratic``):

- declared sphere (true distances, frames at each sample's foot, Voronoi elements): -35.2 / -15.6 / -5.5
- undeclared, estimated osculating spheres (issue 18 item 2):                        -33.9 / -13.3 / -2.6
- undeclared before (fitted flat, soft no_curvature only):                           -65.5 / -37.2 / -13.4

The wall stress itself is the same declared or estimated (sum of tau_x over sum of the exact, equal
weights: 0.648 / 0.844 / 0.946 declared, 0.642 / 0.841 / 0.945 estimated); the estimated walls' drag is
closer only because their neighbour-distance surface elements sum 2.9-3.3 % above 4 pi a^2 (the
declared sphere's Voronoi cells sum to it exactly). What remains is the profile: a quadratic in the
true distance follows the Stokes profile f(r) = 1 - 3a/(4r) - a^3/(4r^3) poorly over a few spacings at
small a/l0 (in e = 1 - a/r it is 1.5 e - 0.75 e^2 + 0.25 e^3, nearly quadratic).
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

import mpsshear
from mpsshear.datamodel import DUMMY, FLUID, WALL, snapshot_dataset
from mpsshear.estimators.status import FAILED
from mpsshear.geometry.sphere import sphere_points

MU, U, A = 1.0e-3, 1.0e-2, 0.1


def stokes_sphere_velocity(x: np.ndarray, a: float = A, u: float = U) -> np.ndarray:
    """Stokes flow (N, 3) [m/s] past a sphere of radius ``a`` at the origin, ``u e_x`` far away."""
    r = np.linalg.norm(x, axis=1)[:, None]
    ex = np.array([1.0, 0.0, 0.0])
    xx = x[:, :1]
    return (u * ex - 0.75 * a * (u * ex / r + u * xx * x / r**3)
            - 0.25 * a**3 * (u * ex / r**3 - 3.0 * u * xx * x / r**5))


def sphere_layout(ratio: float, *, a: float = A, shell: float = 8.0):
    """Positions (N, 3), velocities, kinds of the layout at a / l0 = ``ratio``; and l0."""
    l0 = a / ratio
    n = int(np.ceil((a + shell * l0) / l0)) + 1
    g = (np.arange(-n, n + 1) + 0.5) * l0
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    r = np.linalg.norm(lattice, axis=1)
    fluid = lattice[(r >= a + l0) & (r <= a + shell * l0)]
    rows = []
    for k in range(3):  # the wall row on the surface, 2 dummy rows inside
        rk = a - k * l0
        rows.append(rk * sphere_points(max(1, int(round(2 * np.pi * rk**2 / l0**2)))))
    pos = np.concatenate([fluid] + rows)
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(rows[0]), WALL),
                           np.full(len(rows[1]) + len(rows[2]), DUMMY)]).astype(np.int8)
    vel = np.zeros_like(pos)
    vel[: len(fluid)] = stokes_sphere_velocity(fluid, a)
    return pos, vel, kind, l0


def case_for(l0: float, declared: bool, a: float = A) -> dict:
    wall = {"name": "sphere"}
    if declared:
        wall["surface"] = {"sphere": {"center": [0.0, 0.0, 0.0], "radius": a}}
    return {"schema": "mpsshear-case/1", "dimension": 3, "fluid": {"viscosity": MU, "density": 1000.0},
            "spacing": l0, "walls": [wall]}


def measure(ratio: float, method: str, declared: bool) -> dict:
    pos, vel, kind, l0 = sphere_layout(ratio)
    case = case_for(l0, declared)
    ds = snapshot_dataset(pos, vel, kind, 0.0, case=case)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpsshear.wall_shear(ds, case=case, method=method)
        forces = mpsshear.drag(res, case)
    wall_time = time.perf_counter() - t0
    fx = float(forces["drag_force"].values[0, 0, 0])
    exact = 4.0 * np.pi * MU * A * U
    status = res["status"].values[0]
    return {"a/l0": ratio, "method": method, "declared": declared, "walls": int(status.size),
            "trusted": float(np.mean(status < FAILED)), "error_%": 100.0 * (fx / exact - 1.0),
            "coverage": float(forces["coverage"].values[0, 0]), "seconds": wall_time}


def main(argv: list[str]) -> int:
    ratios = [float(a) for a in argv] or [5.0, 10.0, 20.0]
    print(f"{'a/l0':>5} {'method':>11} {'surface':>9} {'walls':>6} {'viscous drag err %':>19} {'coverage':>9} {'s':>6}")
    for ratio in ratios:
        for method in ("compatible", "quadratic"):
            for declared in (True, False):
                m = measure(ratio, method, declared)
                print(f"{ratio:5.0f} {method:>11} {'sphere' if declared else 'none':>9} {m['walls']:6d} "
                      f"{m['error_%']:19.2f} {m['coverage']:9.3f} {m['seconds']:6.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
