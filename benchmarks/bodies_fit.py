"""Error table of every wall-shear method on exact Stokes flows past a 2D cylinder (issue 18 item 3).

Layout as a solver writes it: MPS wall row on the surface r = a, two dummy rows inside (a - l0, a - 2 l0),
fluid rings from r = a + l0 outward (about 2 pi r / l0 particles each, alternate rings shifted by half a
spacing), fluid positions jittered by ``jitter`` l0 (uniform in a disc); velocity and pressure from the
exact flow at the jittered positions. Flows (PHYSICS.md section 7): pure strain u_inf = E (x, -y), simple
shear u_inf = (gamma y, 0), cylinder at rest, surface declared, no body force.

Per method: per-point error / max |tau| (median, max), the share of wall points trusted (status ok),
the integral of |tau| and the torque against the exact. Run:

    .venv/bin/python benchmarks/bodies_fit.py [--a-over-l0 20] [--jitter 0.15] [--methods ...]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

import mpsshear
from mpsshear.datamodel import DUMMY, FLUID, WALL, snapshot_dataset

MU, RHO = 1.412, 1260.0


def strain(x, y, a, rate=1.0):
    """Velocity (N, 2), pressure (N,) and the exact wall stress along t = (n_y, -n_x) of theta."""
    r, th = np.hypot(x, y), np.arctan2(y, x)
    ur = rate * (r - 2 * a ** 2 / r + a ** 4 / r ** 3) * np.cos(2 * th)
    ut = -rate * (r - a ** 4 / r ** 3) * np.sin(2 * th)
    p = -4 * MU * rate * a ** 2 * np.cos(2 * th) / r ** 2
    return ur, ut, p, lambda theta: 4 * MU * rate * np.sin(2 * theta)  # t = -e_theta: -sigma_r_theta


def shear(x, y, a, rate=1.0):
    r, th = np.hypot(x, y), np.arctan2(y, x)
    ur = rate / 2 * (r - 2 * a ** 2 / r + a ** 4 / r ** 3) * np.sin(2 * th)
    ut = rate / 4 * (2 * r - 2 * a ** 4 / r ** 3) * np.cos(2 * th) - rate / 2 * r + rate / 2 * a ** 2 / r
    p = -2 * MU * rate * a ** 2 * np.sin(2 * th) / r ** 2
    return ur, ut, p, lambda theta: -MU * rate * (2 * np.cos(2 * theta) - 1)


FLOWS = {"strain": strain, "shear": shear}


def cylinder_scene(flow: str, a_over_l0: float = 20, jitter: float = 0.15, rings: int = 14, seed: int = 0):
    """The snapshot Dataset (2D) and the exact stress function of theta (along t = (n_y, -n_x))."""
    l0 = 1.0 / a_over_l0
    a = 1.0
    rng = np.random.default_rng(seed)
    pos, kind = [], []
    for k in range(-2, rings + 1):
        r = a + k * l0
        n = int(round(2 * np.pi * r / l0))
        th = (np.arange(n) + 0.5 * (k % 2)) * 2 * np.pi / n
        pts = np.column_stack([r * np.cos(th), r * np.sin(th)])
        if k >= 1 and jitter:
            ang, rad = rng.uniform(0, 2 * np.pi, n), jitter * l0 * np.sqrt(rng.uniform(0, 1, n))
            pts = pts + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
        pos.append(pts)
        kind.append(np.full(n, FLUID if k >= 1 else (WALL if k == 0 else DUMMY), np.int8))
    pos, kind = np.concatenate(pos), np.concatenate(kind)
    ur, ut, p, exact = FLOWS[flow](pos[:, 0], pos[:, 1], a)
    th = np.arctan2(pos[:, 1], pos[:, 0])
    vel = np.column_stack([ur * np.cos(th) - ut * np.sin(th), ur * np.sin(th) + ut * np.cos(th)])
    solid = kind != FLUID
    vel[solid] = 0.0
    p = np.where(solid, np.nan, p)
    case = {"schema": "mpsshear-case/1", "dimension": 2, "fluid": {"density": RHO, "viscosity": MU},
            "spacing": l0, "periodic": {}, "kinds": None, "body_force": [0.0, 0.0], "reference": None,
            "walls": [{"name": "cylinder", "surface": {"cylinder": {"center": [0.0, 0.0], "radius": a}},
                       "motion": {"velocity": [0.0, 0.0], "angular_velocity": 0.0, "center": [0.0, 0.0]}}]}
    ds = snapshot_dataset(pos, vel, kind, np.inf, attrs={"source_format": "synthetic", "files": []}, case=case)
    ds["pressure"] = (("time", "particle"), p[None])
    return ds, exact


def measure(ds, exact, method=None, **kw):
    """Per-point error / max |tau| (median, max), trusted share, integral |tau| and torque errors."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        res = mpsshear.wall_shear(ds, **({"method": method} if method else {}), **kw).isel(time=0)
        seconds = time.perf_counter() - t0
    sel = res["body"].values == "cylinder"
    pos = res["position"].values[sel]
    theta = np.arctan2(pos[:, 1], pos[:, 0])
    tau = res["wall_shear_stress"].values[sel]
    status = res["status"].values[sel]
    ref = exact(theta)
    scale = np.abs(ref).max()
    err = np.abs(tau - ref) / scale
    ds_el = res["surface_element"].values[sel]
    r = np.linalg.norm(pos, axis=1)
    # torque about the centre of the traction along t = -e_theta: (x F_y - y F_x) = r (F . e_theta) = -r tau dS
    good = np.isfinite(tau)
    integral = np.sum(np.abs(tau[good]) * ds_el[good]) / np.sum(np.abs(ref) * ds_el) - 1
    torque_exact = -np.sum(r * ref * ds_el)
    torque = -np.sum((r * tau * ds_el)[good])
    return {"median": float(np.nanmedian(err)), "max": float(np.nanmax(err)), "ok": float(np.mean(status == 0)),
            "integral": float(integral), "torque": float(torque / torque_exact - 1) if abs(torque_exact) > 1e-12 * scale else float("nan"),
            "seconds": seconds, "n": int(sel.sum())}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--a-over-l0", type=float, default=20)
    parser.add_argument("--jitter", type=float, default=0.15)
    parser.add_argument("--methods", nargs="*", default=["default", "quadratic", "lsq2d", "weighted", "paper", "linear"])
    args = parser.parse_args(argv)
    print(f"a/l0 = {args.a_over_l0:g}, jitter {args.jitter:g} l0")
    print(f"{'flow':8s} {'method':10s} {'median':>8s} {'max':>8s} {'ok':>6s} {'int|tau|':>9s} {'torque':>8s}")
    for flow in FLOWS:
        ds, exact = cylinder_scene(flow, args.a_over_l0, args.jitter)
        for method in args.methods:
            m = measure(ds, exact, None if method == "default" else method)
            print(f"{flow:8s} {method:10s} {100 * m['median']:7.2f}% {100 * m['max']:7.2f}% {100 * m['ok']:5.1f}% "
                  f"{100 * m['integral']:+8.2f}% {100 * m['torque']:+7.2f}%")


if __name__ == "__main__":
    main()
