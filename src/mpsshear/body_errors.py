"""Errors of a wall-shear estimate on a synthetic body in an exact flow (:mod:`mpsshear.synthetic_bodies`).

:func:`measure` runs one estimator on one body snapshot and compares with the exact flow the Dataset
names in ``attrs['body_flow']`` (:mod:`mpsshear.analytic_bodies`). The figures (all plain floats):

- ``median``, ``max``: per-point error of the wall shear stress over the largest exact magnitude on
  the surface, ``|tau - tau_exact| / max|tau_exact|`` (2D: signed along the result's tangent; 3D: the
  vector's norm), over the points with a number (status below ``too_few_neighbors``);
- ``ok``: fraction of the wall points with status ``ok``; ``finite``: fraction with a number;
- ``abs_integral``: relative error of the integral of ``|tau|`` over the surface (the result's
  surface elements; points without a number count 0);
- ``torque`` (2D): ``(T - T_exact) / T_scale`` with ``T_scale = 2 pi mu rate a^2`` (the simple-shear
  torque's magnitude; the strain flow's exact torque is 0), from :func:`mpsshear.drag`;
- ``drag`` (3D): relative error of the viscous force along the stream against ``4 pi mu a U``;
- ``seconds``: wall time of the ``wall_shear`` call (one snapshot), ``tree_seconds``: a bare
  ``cKDTree`` build over the fluid plus a ball query of the wall points at the same radius.

Errors are fractions (0.01 = 1 %). A method or case the library refuses gives ``error`` (the
one-line message) and no figures.
"""

from __future__ import annotations

import json
import time
import warnings

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from mpsshear import analytic_bodies as exact
from mpsshear.datamodel import FLUID
from mpsshear.errors import MpsshearError
from mpsshear.estimators import status as st
from mpsshear.estimators import wall_shear
from mpsshear.forces import drag
from mpsshear.synthetic_bodies import fibonacci_sphere

__all__ = ["measure", "exact_abs_integral", "FIGURES"]

#: the figures :func:`measure` returns, in table order
FIGURES = ("median", "max", "ok", "finite", "abs_integral", "torque", "drag", "seconds", "tree_seconds")
#: surface quadrature for the exact integral of |tau|: points on the circle / sphere
_QUADRATURE = {2: 4096, 3: 40000}


def exact_abs_integral(spec: dict) -> float:
    """Integral of ``|tau_exact|`` over the body's surface [N/m in 2D, N in 3D], by a fine quadrature
    (a uniform ring of 4096 points: exact to round-off for these trigonometric polynomials' moduli up to
    their kinks, ~1e-6; a 4e4-point Fibonacci sphere, ~1e-5)."""
    dim = exact.BODY_FLOWS[spec["flow"]][1]
    n = _QUADRATURE[dim]
    a = spec["radius"]
    if dim == 2:
        t = (np.arange(n) + 0.5) * 2 * np.pi / n
        pts = a * np.column_stack([np.cos(t), np.sin(t)])
        element = 2 * np.pi * a / n
    else:
        pts = fibonacci_sphere(n, a)
        element = 4 * np.pi * a * a / n
    pts = pts + np.asarray(spec["center"], dtype=float)
    return float(np.linalg.norm(exact.body_flow_traction(spec, pts), axis=1).sum() * element)


def _bare_tree_seconds(ds: xr.Dataset, result: xr.Dataset, radius: float) -> float:
    pos = ds["position"].values[0]
    fluid = pos[ds["kind"].values[0] == FLUID]
    walls = pos[result["particle"].values[0][result["particle"].values[0] >= 0]]
    start = time.perf_counter()
    cKDTree(fluid).query_ball_point(walls, radius)
    return time.perf_counter() - start


def measure(ds: xr.Dataset, method: str, **kwargs) -> dict:
    """Figures (see the module doc) of ``wall_shear(ds, method=method, **kwargs)`` against the exact flow."""
    spec = json.loads(ds.attrs["body_flow"])
    dim = int(ds.sizes["axis"])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            start = time.perf_counter()
            res = wall_shear(ds, method=method, **kwargs)
            seconds = time.perf_counter() - start
            forces = drag(res)
    except MpsshearError as err:
        return {"error": str(err).splitlines()[0]}
    pos = res["position"].values[0]
    status = res["status"].values[0]
    tau = res["wall_shear_stress"].values[0]
    trac = exact.body_flow_traction(spec, pos)
    scale = np.linalg.norm(trac, axis=1).max()
    if dim == 2:
        tau_vec = tau[:, None] * res["tangent"].values[0]
    else:
        tau_vec = tau
    finite = (status < st.FAILED) & np.isfinite(tau_vec).all(axis=1)
    err = np.linalg.norm(tau_vec - trac, axis=1)[finite] / scale
    element = res["surface_element"].values[0]
    integral = np.nansum(np.where(finite, np.linalg.norm(np.nan_to_num(tau_vec), axis=1) * element, 0.0))
    out = {
        "median": float(np.median(err)) if err.size else np.nan,
        "max": float(err.max()) if err.size else np.nan,
        "ok": float(np.mean(status == st.FLAGS["ok"])),
        "finite": float(np.mean(finite)),
        "abs_integral": float(integral / exact_abs_integral(spec) - 1.0),
        "torque": np.nan,
        "drag": np.nan,
        "seconds": seconds,
        "tree_seconds": _bare_tree_seconds(ds, res, float(np.nanmax(res["radius"].values))),
    }
    want = exact.body_flow_field(spec, "forces")
    if dim == 2:
        key = "strain_rate" if "strain_rate" in spec else "shear_rate"
        t_scale = 2 * np.pi * spec["mu"] * spec[key] * spec["radius"] ** 2
        out["torque"] = float((forces["torque"].values[0, 0] - want["torque"]) / t_scale)
    else:
        stream = np.asarray(spec["stream"], dtype=float)
        along = stream / np.linalg.norm(stream)
        got = forces["drag_force"].values[0, 0] @ along
        out["drag"] = float(got / (want["viscous_force"] @ along) - 1.0)
    return out
