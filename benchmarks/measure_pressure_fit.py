"""Issue 18 speed item 1: which one pressure fit (form, reach) serves both the wall pressure and the wall
momentum balance's tangential pressure gradient, by its accuracy on the exact body flows.

Per case (:mod:`mpsshear.synthetic_bodies`: MPS wall rows, fluid jittered by 0.15 l0, seeds 0-4; the 2D
cylinder in strain and in simple shear, declared; the 3D Stokes sphere, declared and undeclared; a/l0 =
10 and 20) the default method (``wall_shear(ds)`` as a user calls it) and: wall pressure error / max |p|
(median, max over the points with a number), wall shear stress error / max |tau| (median, max), trusted
(status below the hard flags) %, integral of |tau| (2D) %, torque (2D shear, against 2 pi mu gamma a^2) or
viscous / pressure / total force (3D, against 4 pi / 2 pi / 6 pi mu a U) %; the range over the seeds.

The pressure fit's configuration comes from the environment (so one script measures every variant):
``MPSSHEAR_PRESSURE_BASIS`` (``cubic``: every monomial of degree <= 3 in d, s; ``quadratic``: <= 2) and
``MPSSHEAR_PRESSURE_REACH`` (times the shear fit's radius), read by this script only (it sets
:data:`mpsshear.estimators.wall_pressure.PRESSURE_REACH` / ``PRESSURE_BASIS``).

Run: ``.venv/bin/python benchmarks/measure_pressure_fit.py [--seeds 0-4] [--quick]`` (about 5 min;
``--quick``: a/l0 = 10 and 20 cylinders and the a/l0 = 10 sphere, seeds 0-1). Asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

import numpy as np

from mpsshear import analytic_bodies as exact
from mpsshear import synthetic_bodies as sb
from mpsshear.estimators import status as st
from mpsshear.forces import drag
from mpsshear.study.bodies import exact_abs_integral
import mpsshear


def configure():
    """Apply the environment's pressure-fit configuration; returns its label."""
    from mpsshear.estimators import wall_pressure as wp

    basis = os.environ.get("MPSSHEAR_PRESSURE_BASIS")
    reach = os.environ.get("MPSSHEAR_PRESSURE_REACH")
    if basis and hasattr(wp, "PRESSURE_BASIS"):
        wp.PRESSURE_BASIS = basis
    if reach:
        wp.PRESSURE_REACH = {2: float(reach), 3: float(reach)}
    reach = ", ".join(f"{d}D {f:g}" for d, f in wp.PRESSURE_REACH.items())
    floor = f", at least {wp.CUBIC_MIN_SPACINGS:g} spacings" if getattr(wp, "CUBIC_MIN_SPACINGS", None) else ""
    return f"{getattr(wp, 'PRESSURE_BASIS', 'cubic (before)')} at {reach} radii{floor}"


def figures(ds) -> dict:
    """The default's figures on one body snapshot (fractions)."""
    spec = json.loads(ds.attrs["body_flow"])
    dim = int(ds.sizes["axis"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.process_time()
        res = mpsshear.wall_shear(ds)
        cpu = time.process_time() - t0
        forces = drag(res)
    pos = res["position"].values[0]
    status = res["status"].values[0]
    tau = res["wall_shear_stress"].values[0]
    tau_vec = tau[:, None] * res["tangent"].values[0] if dim == 2 else tau
    trac = exact.body_flow_traction(spec, pos)
    finite = (status < st.FAILED) & np.isfinite(tau_vec).all(axis=1)
    err = np.linalg.norm(tau_vec - trac, axis=1)[finite] / np.linalg.norm(trac, axis=1).max()
    bg = float(ds.attrs.get("background_pressure", 0.0))
    # the exact pressure at the wall point's foot on the surface
    centre = np.asarray(spec["center"], dtype=float)
    rel = pos - centre
    foot = centre + spec["radius"] * rel / np.linalg.norm(rel, axis=1, keepdims=True)
    p_exact = exact.body_flow_field(spec, "pressure", foot) + bg
    p = res["wall_pressure"].values[0]
    p_err = np.abs(p - p_exact)[np.isfinite(p)] / np.abs(p_exact - bg).max()
    element = res["surface_element"].values[0]
    out = {"tau_median": np.median(err), "tau_max": err.max(), "trusted": np.mean(status < st.FAILED),
           "p_median": np.median(p_err), "p_max": p_err.max(), "p_finite": np.mean(np.isfinite(p)), "cpu": cpu}
    want = exact.body_flow_field(spec, "forces")
    if dim == 2:
        integral = np.nansum(np.where(finite, np.abs(np.nan_to_num(tau)) * element, 0.0))
        out["abs_integral"] = integral / exact_abs_integral(spec) - 1.0
        key = "strain_rate" if "strain_rate" in spec else "shear_rate"
        t_scale = 2 * np.pi * spec["mu"] * spec[key] * spec["radius"] ** 2
        out["torque"] = (float(forces["total_torque"].values[0, 0]) - float(want["torque"])) / t_scale
    else:
        along = np.asarray(spec["stream"], dtype=float)
        along = along / np.linalg.norm(along)
        for part in ("viscous", "pressure", "total"):
            out[part] = float(forces[f"{part}_force"].values[0, 0] @ along) / float(want[f"{part}_force"] @ along) - 1
    return out


CASES = {
    "cylinder strain": lambda res, seed: sb.cylinder_in_strain(res, seed=seed),
    "cylinder shear": lambda res, seed: sb.cylinder_in_shear(res, seed=seed),
    "sphere declared": lambda res, seed: sb.sphere_in_stream(res, seed=seed),
    "sphere undeclared": lambda res, seed: sb.sphere_in_stream(res, seed=seed, declare_surface=False),
}
COLUMNS = ("p_median", "p_max", "p_finite", "tau_median", "tau_max", "trusted", "abs_integral", "torque", "viscous", "pressure",
           "total", "cpu")


def _cell(values, key):
    v = np.asarray([x[key] for x in values if key in x], dtype=float)
    if not v.size:
        return ""
    if key == "cpu":
        return f"{np.median(v):.2f}"
    if key in ("trusted", "p_finite"):
        return f"{100 * v.min():.1f}"
    lo, hi = 100 * v.min(), 100 * v.max()
    signed = key in ("abs_integral", "torque", "viscous", "pressure", "total")
    f = "+.2f" if signed else ".2f"
    return f"{lo:{f}}" if len(v) == 1 else f"{lo:{f}} .. {hi:{f}}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-4", help="jitter seeds, a range lo-hi (default 0-4)")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--resolutions", default="10,20")
    args = parser.parse_args(argv)
    lo, _, hi = args.seeds.partition("-")
    seeds = range(int(lo), int(hi or lo) + 1)
    label = configure()
    print(f"pressure fit: {label}; seeds {seeds.start}-{seeds.stop - 1}; ranges over the seeds, %")
    print("| case | a/l0 | p median | p max | p finite min | tau median | tau max | trusted min | int abs(tau) | torque | viscous "
          "| pressure | total | CPU s |")
    print("|---|---|" + "---|" * 12)
    for name in args.cases.split(","):
        for res in [int(r) for r in args.resolutions.split(",")]:
            if args.quick and name.startswith("sphere") and res > 10:
                continue
            values = [figures(CASES[name](res, seed)) for seed in (seeds if not args.quick else range(2))]
            print(f"| {name} | {res} | " + " | ".join(_cell(values, k) for k in COLUMNS) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
