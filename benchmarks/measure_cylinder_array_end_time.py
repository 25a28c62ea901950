"""Issue 20 item 1: when is the cylinder_array scene's start-up from rest steady to 0.5 %?

The finite-element reference's cell stepped in time from rest, Stokes flow
(:mod:`mpsshear.references.startup`: BDF2, constant step): the superficial velocity U(t) against
the steady solve's U on the same mesh. Printed per cell: the steady U, the time after which
|U(t)/U_steady - 1| stays below 0.5 % (and 0.1 %), the slowest decay rate seen in the tail
(``-d ln|1 - U/U_steady| / dt`` over the last decade above 1e-6), all in seconds and in the
scene's time constant ``tau`` (``reference_solver.cylinder_array.cylinder_tau``) and the channel's
``H^2 / (pi^2 nu)``; the same with the step halved (the time-stepping error).

Cells: the built geometry of the scene at ``--resolution`` (default 10) for the default array
(c = 0.2, glycerin) and PySPH's ``periodic_cylinders`` channel (L = 0.12, H = 0.08, a = 0.02,
rho = 1000, mu = 0.1, fx = 2.5e-4). The Reynolds number of both is below 0.2, so Stokes is the
start-up's linearisation; ``--run`` also runs the reference solver to the scene's default end
time with 40 snapshots and prints the solver's U(t) at the end and at 0.8 of it (the solver's own
approach to steady, noise included).

Run: ``.venv/bin/python benchmarks/measure_cylinder_array_end_time.py [--resolution R] [--mesh NT NR] [--run]``.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from mpsshear.references.startup import settle_time, startup as fem_startup, tail_rate  # noqa: E402
from reference_solver import cylinder_array as scene  # noqa: E402

ARRAY = {"solid_fraction": 0.2, "reynolds": 0.1, "radius": 0.02, "channel": False, "accel": None,
         "length": None, "height": None, "density": 1260.0, "viscosity": 1.412}
CHANNEL = {"solid_fraction": 0.2, "reynolds": 0.1, "radius": 0.02, "channel": True, "accel": 2.5e-4,
           "length": 0.12, "height": 0.08, "density": 1000.0, "viscosity": 0.1}


def startup(a, L, H, g, rho, mu, channel, t_end, steps, mesh=(64, 16)):
    """(times, U(t), U_steady): :func:`mpsshear.references.startup.startup` of the cell."""
    return fem_startup(radius=a, length=L, height=H, accel=g, density=rho, viscosity=mu, channel=channel,
                       t_end=t_end, steps=steps, n_theta=mesh[0], n_radial=mesh[1])


def measure(name, p, resolution, mesh, run):
    g = scene._geometry(resolution, p)
    accel = scene.cylinder_accel(p, g)
    rho, mu = p["density"], p["viscosity"]
    nu = mu / rho
    tau = scene.cylinder_tau(p, g)
    tau_channel = g["H"] ** 2 / (math.pi ** 2 * nu)
    t_default = scene.cylinder_t_end(resolution, p)
    horizon = 1.5 * t_default
    print(f"== {name}: a = {g['a']} L = {g['L']:.4g} H = {g['H']:.4g} c = {g['c']:.4f} g = {accel:.4g} m/s2 nu = {nu:.4g}; "
          f"tau = {tau:.4g} s, H^2/(pi^2 nu) = {tau_channel:.4g} s, default t_end = {t_default:.4g} s")
    for steps in (1500, 3000):
        t, U, Us = startup(g["a"], g["L"], g["H"], accel, rho, mu, g["channel"], horizon, steps, mesh)
        t5, t1 = settle_time(t, U, Us, 5e-3), settle_time(t, U, Us, 1e-3)
        lam = tail_rate(t, U, Us)
        print(f"  dt = {horizon / steps:.4g} s: U_steady = {Us:.6g} m/s (Re = {Us * 2 * g['a'] / nu:.3g}); "
              f"steady to 0.5 % at t = {t5:.4g} s = {t5 / tau:.3f} tau = {t5 / tau_channel:.3f} H^2/(pi^2 nu); "
              f"to 0.1 % at {t1:.4g} s; slowest rate {lam:.4g} 1/s = 1/({1 / lam:.4g} s) "
              f"= {1 / (lam * tau):.3f} tau; U(t_default)/U - 1 = {np.interp(t_default, t, U) / Us - 1:+.2e} "
              f"(if within the horizon), U(0.8 t_default)/U - 1 = {np.interp(0.8 * t_default, t, U) / Us - 1:+.2e}")
        for frac in (0.25, 0.5, 0.75, 1.0):
            tt = frac * horizon
            print(f"     t = {tt:.4g} s: U/U_steady - 1 = {np.interp(tt, t, U) / Us - 1:+.3e}")
    if run:
        solver_run(name, p, resolution, t_default, Us)


def solver_run(name, p, resolution, t_end, U_fem):
    import reference_solver
    from mpsshear.io import list_snapshots, read_snapshot

    out = Path(tempfile.gettempdir()) / f"mpsshear-cyl-end-{name}-{resolution:g}"
    params = {k: v for k, v in p.items() if v is not None}
    reference_solver.run_scene("cylinder_array", resolution=resolution, params=params, t_end=t_end,
                               dt_out=t_end / 40, out_dir=out, progress=False, force=True)
    g = scene._geometry(resolution, p)
    frac = 1 - math.pi * g["a"] ** 2 / (g["L"] * g["H"])
    rows = []
    for ref in list_snapshots(out):
        ds = read_snapshot(ref)
        fluid = ds["kind"].values[0] == 0
        rows.append((float(ds["time"].values[0]), frac * float(np.mean(ds["velocity"].values[0, fluid, 0]))))
    t, U = np.array(rows).T
    U_end, U_08 = U[-1], float(np.interp(0.8 * t_end, t, U))
    last = U[t >= 0.8 * t_end - 1e-12]
    print(f"  solver a/l0 = {resolution:g}: U(t_end) = {U_end:.5g}, U(0.8 t_end) = {U_08:.5g}: change {U_end / U_08 - 1:+.3%}; "
          f"U over [0.8, 1] t_end: mean {last.mean():.5g} +- {last.std():.2g} (std), against the FEM {last.mean() / U_fem - 1:+.2%}")
    for tt, uu in zip(t, U):
        print(f"     t = {tt:.4g} s U = {uu:.5g} ({uu / U_fem - 1:+.2%} of the FEM)")


def sweep(mesh):
    """The 0.5 % time over the array's solid fractions and the channel's a/H (L/H = 1.5 and 3), Stokes,
    in the scene's tau (array) and in H^2/(pi^2 nu) (channel); dimensionless cells (a = 1, nu = 1)."""
    print("array: c, t_0.5% / tau, t_0.1% / tau, slowest time / tau")
    for c in (0.05, 0.1, 0.2, 0.3, 0.4):
        L = math.sqrt(math.pi / c)
        p = dict(ARRAY, radius=1.0, density=1.0, viscosity=1.0, solid_fraction=c)
        g = {"L": L, "H": L, "c": c, "channel": False}
        tau = scene.cylinder_tau(p, g)
        t, U, Us = startup(1.0, L, L, 1.0, 1.0, 1.0, False, 20 * tau, 2000, mesh)
        print(f"  {c:.2f} {settle_time(t, U, Us, 5e-3) / tau:.3f} {settle_time(t, U, Us, 1e-3) / tau:.3f} "
              f"{1 / (tail_rate(t, U, Us) * tau):.3f}", flush=True)
    print("channel: a/H, L/H, t_0.5% / (H^2/(pi^2 nu)), t_0.1% / (H^2/(pi^2 nu)), slowest time / (H^2/(pi^2 nu))")
    for LH in (1.5, 3.0):
        for aH in (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35):
            H = 1.0 / aH
            tau = H * H / math.pi ** 2
            t, U, Us = startup(1.0, LH * H, H, 1.0, 1.0, 1.0, True, 6 * tau, 2000, mesh)
            print(f"  {aH:.2f} {LH:.1f} {settle_time(t, U, Us, 5e-3) / tau:.3f} {settle_time(t, U, Us, 1e-3) / tau:.3f} "
                  f"{1 / (tail_rate(t, U, Us) * tau):.3f}", flush=True)


def main(argv):
    if "--sweep" in argv:
        return sweep((64, 16))
    resolution, mesh, run = 10.0, (64, 16), False
    it = iter(argv)
    for arg in it:
        if arg == "--resolution":
            resolution = float(next(it))
        elif arg == "--mesh":
            mesh = (int(next(it)), int(next(it)))
        elif arg == "--run":
            run = True
        elif arg in ("array", "channel"):
            pass
        else:
            raise SystemExit(f"unknown argument {arg!r}")
    which = [a for a in argv if a in ("array", "channel")] or ["array", "channel"]
    for name in which:
        measure(name, ARRAY if name == "array" else CHANNEL, resolution, mesh, run)
        sys.stdout.flush()


if __name__ == "__main__":
    main(sys.argv[1:])
