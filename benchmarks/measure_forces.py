"""Issue 18 items 4-5: wall pressure and the viscous / pressure / total force on exact Stokes flows past
bodies, on layouts like a solver's (MPS wall row on the surface, two dummy rows inside, fluid from one
spacing out, jittered by 0.15 spacings): the layouts of ``tests/body_flows.py``.

Per flow: the wall pressure's median / max error over max |p|, the forces against the exact values
(2D cylinder in strain: pressure force 0 by symmetry, its size against the integral of |p|; in simple
shear: torque -2 pi mu gamma a^2; 3D Stokes sphere: 4 pi / 2 pi / 6 pi mu a U), and the change of the
pressure force when a background pressure of 10 times the dynamic pressure scale 1/2 rho U^2 is added.

Then the same forces on the layouts (:mod:`mpsshear.synthetic_bodies`: the Stokes sphere at a/l0 = 10
and 20, MPS and SPH wall rows, declared or not, with and without a background of 10 x 1/2 rho U^2).

Run: ``.venv/bin/python benchmarks/measure_forces.py [method]`` (default the default method; about 3 min).
Measured (default method): sphere a/l0 = 10 MPS declared viscous -16.8 %, pressure -1.7 %, total -11.8 %
(unchanged with the background); a/l0 = 20 -8.5 / -0.16 / -5.7 %; SPH rows a/l0 = 10 -15.4 / -1.3 / -10.7 %;
undeclared a/l0 = 10 (osculating spheres) -14.5 / +0.7 / -9.5 %. The pressure part meets issue 18's 3 %; the total waits on the
viscous part (the shear fit).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import mpsshear  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from body_flows import MU, RHO, cylinder_flow, sphere_flow  # noqa: E402


def pressure_error(res, exact_p):
    p = res["wall_pressure"].values[0]
    e = np.abs(p - exact_p) / np.abs(exact_p).max()
    return np.nanmedian(e), np.nanmax(e)


def main(method=None):
    kw = {} if method is None else {"method": method}
    print(f"method {method or 'default'}")
    for flow in ("strain", "shear"):
        for per_radius in (10, 20):
            ds, exact = cylinder_flow(flow, per_radius=per_radius, jitter=0.15)
            res = mpsshear.wall_shear(ds, **kw)
            pos = res["position"].values[0]
            med, mx = pressure_error(res, exact["p"](np.arctan2(pos[:, 1], pos[:, 0])))
            out = mpsshear.drag(res)
            scale = float(np.nansum(np.abs(res["wall_pressure"].values[0]) * res["surface_element"].values[0]))
            bg = res.copy(deep=True)
            bg["wall_pressure"] += 10 * 0.5 * RHO
            shift = np.abs(mpsshear.drag(bg)["pressure_force"].values - out["pressure_force"].values).max()
            line = (f"cylinder {flow:6s} a/l0={per_radius:2d}: p err median {med:.2%} max {mx:.2%}; "
                    f"|F_p| / int|p| dS {np.abs(out['pressure_force'].values).max() / scale:.2e}; "
                    f"background shift {shift:.1e} N/m")
            if flow == "shear":
                line += f"; torque {out['total_torque'].item() / exact['torque'] - 1:+.2%}"
            print(line)
    for per_radius, declare in ((10, False), (10, True)):
        ds, exact = sphere_flow(per_radius=per_radius, layers=7, declare=declare)
        res = mpsshear.wall_shear(ds, **kw)
        med, mx = pressure_error(res, exact["p"](res["position"].values[0]))
        out = mpsshear.drag(res)
        bg = res.copy(deep=True)
        bg["wall_pressure"] += 10 * 0.5 * RHO
        out_bg = mpsshear.drag(bg)
        parts = ", ".join(f"{k} {out[k + '_force'].values[0, 0, 0] / exact[k] - 1:+.2%}"
                          for k in ("viscous", "pressure", "total"))
        print(f"sphere ({'declared' if declare else 'undeclared'}) a/l0={per_radius}: p err median {med:.2%} max {mx:.2%}; {parts}; "
              f"with background total {out_bg['total_force'].values[0, 0, 0] / exact['total'] - 1:+.2%}; "
              f"sum dS / 4 pi a^2 {np.nansum(res['surface_element'].values) / (4 * np.pi) - 1:+.2%}; "
              f"closure {out['surface_closure'].item():.1e}")


def bodies(method=None):
    from mpsshear import synthetic_bodies as sb

    kw = {} if method is None else {"method": method}
    rho, mu = sb.GLYCERIN["density"], sb.GLYCERIN["viscosity"]
    U, a = sb.STREAM_SPEED, sb.RADIUS
    exact = {"viscous": 4 * np.pi * mu * a * U, "pressure": 2 * np.pi * mu * a * U, "total": 6 * np.pi * mu * a * U}
    for style, declare, per_radius in (("mps", True, 10), ("mps", True, 20), ("sph", True, 10), ("mps", False, 10)):
        for bg in (0.0, 10 * 0.5 * rho * U**2):
            ds = sb.sphere_in_stream(per_radius, wall_style=style, declare_surface=declare, background_pressure=bg)
            out = mpsshear.drag(mpsshear.wall_shear(ds, **kw))
            parts = ", ".join(f"{k} {out[k + '_force'].values[0, 0, 0] / exact[k] - 1:+.2%}" for k in exact)
            print(f"synthetic_bodies sphere a/l0={per_radius} {style} {'declared' if declare else 'undeclared'} "
                  f"background {bg:g} Pa: {parts}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
    bodies(sys.argv[1] if len(sys.argv) > 1 else None)
