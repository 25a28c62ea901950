"""Issue 20: the finite-element reference of the periodic cylinder array, its mesh convergence and
its checks against Sangani & Acrivos (1982, Table 1) and the exact momentum balance.

Per solid fraction and O-grid (n_theta x n_radial quads, 2 triangles each): the Stokes drag
``K = rho g L^2 / (mu U)`` (Sangani & Acrivos' F/(mu U), see docs/cylinder_array.md) and its
relative difference from their table; the boundary-integral total force (viscous + pressure)
and the residual force against the balance ``rho g (L^2 - pi a^2)``; the viscous share; the
solve time. Then Navier-Stokes (Picard) at Re about 10, c = 0.2, on the same meshes.

Run: ``.venv/bin/python benchmarks/measure_cylinder_array_fem.py [--quick]`` (quick: 3 meshes, c = 0.2).
Nothing is cached here: every row is solved.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys  # noqa: E402
import time  # noqa: E402

from mpsshear.references.cylinder_array import SANGANI_ACRIVOS, cell_for, solve  # noqa: E402

MESHES = [(32, 8), (64, 16), (128, 32), (192, 48)]


def row(c: float, mesh: tuple, inertia: bool = False, accel: float = 1.0) -> dict:
    a = 1.0
    L = cell_for(c, a)
    t0 = time.process_time()
    s = solve(radius=a, length=L, accel=accel, density=1.0, viscosity=1.0, inertia=inertia, n_theta=mesh[0], n_radial=mesh[1])
    return {"s": s, "cpu": time.process_time() - t0}


def main(quick: bool) -> None:
    meshes = MESHES[:3] if quick else MESHES
    fractions = [0.2] if quick else list(SANGANI_ACRIVOS)[:5]
    print("Stokes, body force g = 1, rho = mu = a = 1 (dimensionless)")
    print(f"{'c':>5} {'mesh':>8} {'dofs':>7} {'K=F/(mu U)':>12} {'S&A':>8} {'K/S&A-1':>10} {'F_tot/bal-1':>12} {'F_res/bal-1':>12} {'F_v/F_tot':>9} {'cpu s':>6}")
    for c in fractions:
        for m in meshes:
            r = row(c, m)
            s = r["s"]
            print(f"{c:5.2f} {m[0]:>4}x{m[1]:<3} {s.dofs:7d} {s.drag_sa:12.5f} {SANGANI_ACRIVOS[c]:8.2f} {s.drag_sa / SANGANI_ACRIVOS[c] - 1:10.2e} "
                  f"{s.force_total[0] / s.balance - 1:12.2e} {s.force_residual[0] / s.balance - 1:12.2e} "
                  f"{s.force_viscous[0] / s.force_total[0]:9.5f} {r['cpu']:6.1f}")
    # Navier-Stokes at Re about 10: g from the Stokes drag for U = Re nu / (2a) = 5
    c = 0.2
    g = SANGANI_ACRIVOS[c] * 5.0 / cell_for(c) ** 2
    print(f"\nNavier-Stokes (Picard), c = {c}, g = {g:.4g} (Stokes would give Re = 10), rho = mu = a = 1")
    print(f"{'mesh':>8} {'Re':>9} {'K':>10} {'F_tot/bal-1':>12} {'F_res/bal-1':>12} {'F_v/F_tot':>9} {'Picard':>6} {'cpu s':>6}")
    for m in meshes[:3]:
        r = row(c, m, inertia=True, accel=g)
        s = r["s"]
        print(f"{m[0]:>4}x{m[1]:<3} {s.reynolds:9.5f} {s.drag_sa:10.5f} {s.force_total[0] / s.balance - 1:12.2e} "
              f"{s.force_residual[0] / s.balance - 1:12.2e} {s.force_viscous[0] / s.force_total[0]:9.5f} {s.iterations:6d} {r['cpu']:6.1f}")


if __name__ == "__main__":
    main("--quick" in sys.argv[1:])
