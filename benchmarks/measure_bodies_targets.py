"""Issue 18's accuracy targets, one line each, on the exact body flows (default method, seeds 0..N-1).

2D cylinder in strain and in simple shear at a/l0 = 20 (per-point error / max |tau| median and max, ok
and trusted shares, integral of |tau|, torque); the Stokes sphere declared (a/l0 = 5, 10, 20; a/l0 = 10
with a background pressure of 10 x max(1/2 rho U^2, mu U / a)), undeclared, and with SPH wall rows:
viscous, pressure and total force against 4 pi / 2 pi / 6 pi mu a U. Asserts nothing; about a minute.

Run: ``.venv/bin/python benchmarks/measure_bodies_targets.py [N]`` (N seeds, default 3). Measured on
2026-12-25 (main after issues 18/20's second round): strain median 0.11 %, max 0.19-0.20 %, 98.4 % ok,
int |tau| -0.17 to -0.18 %; shear 0.08 / 0.13-0.18 %, torque +0.00 to +0.01 %; sphere a/l0 = 10
declared viscous +1.13 to +1.20 %, pressure -1.06 to -1.08 %, total +0.39 to +0.44 % (the same with the
background); a/l0 = 20 +0.04 / -0.10 / -0.01 %; undeclared a/l0 = 10 +0.80 to +0.88 %, a/l0 = 20
-0.01 %; SPH rows a/l0 = 10 declared +0.65 to +0.72 %, undeclared +0.40 to +0.48 %; a/l0 = 5 declared
+5.7 to +9.5 % viscous, -9.1 to -9.4 % pressure (no target there).
"""
import json, sys, warnings
import numpy as np
import mpsshear
from mpsshear import synthetic_bodies as sb, analytic_bodies as exact
from mpsshear.study.bodies import measure

seeds = range(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
for flow, builder in (("strain", sb.cylinder_in_strain), ("shear", sb.cylinder_in_shear)):
    for seed in seeds:
        m = measure(builder(20, seed=seed), "compatible")
        print(f"2D {flow} a/l0=20 seed {seed}: median {100*m['median']:.2f} % max {100*m['max']:.2f} % ok {100*m['ok']:.1f} % "
              f"trusted {100*m['finite']:.1f} % int|tau| {100*m['abs_integral']:+.2f} % torque {100*m['torque']:+.2f} %", flush=True)

def forces(ds):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = mpsshear.wall_shear(ds); f = mpsshear.drag(r)
    spec = json.loads(ds.attrs["body_flow"]); want = exact.body_flow_field(spec, "forces")
    out = {}
    for k in ("viscous_force", "pressure_force", "total_force"):
        out[k] = float(f[k].values.reshape(-1, 3)[0, 0] / np.asarray(want[k])[0] - 1)
    return out

for label, kw, res in (("declared", {}, 10), ("declared bg10", {"background_pressure": None}, 10),
                       ("declared", {}, 20), ("undeclared", {"declare_surface": False}, 10),
                       ("undeclared", {"declare_surface": False}, 20), ("sph declared", {"wall_style": "sph"}, 10),
                       ("sph undeclared", {"wall_style": "sph", "declare_surface": False}, 10),
                       ("declared", {}, 5), ("undeclared", {"declare_surface": False}, 5)):
    for seed in seeds if res < 20 else [0]:
        kw2 = dict(kw)
        if "background_pressure" in kw2:
            kw2["background_pressure"] = 10 * max(0.5 * sb.GLYCERIN["density"] * sb.STREAM_SPEED ** 2, sb.GLYCERIN["viscosity"] * sb.STREAM_SPEED / sb.RADIUS)
        o = forces(sb.sphere_in_stream(res, seed=seed, **kw2))
        print(f"sphere {label} a/l0={res} seed {seed}: viscous {100*o['viscous_force']:+.2f} % pressure {100*o['pressure_force']:+.2f} % "
              f"total {100*o['total_force']:+.2f} %", flush=True)
