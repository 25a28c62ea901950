"""The study's body-flow rows: every estimator on exact Stokes flows around bodies, error and speed.

:func:`measure` runs one estimator on one synthetic body snapshot (:mod:`mpsshear.synthetic_bodies`)
and compares with the exact flow the Dataset names in ``attrs['body_flow']``
(:mod:`mpsshear.analytic_bodies`); :func:`body_table` does it for the quick or the full list of
:data:`BODY_CASES` (one row per case and method), :func:`bodies_markdown` writes it for ``study.md``;
``benchmarks/measure_bodies.py`` runs the whole grid. The figures (all plain floats):

- ``median``, ``max``: per-point error of the wall shear stress over the largest exact magnitude on
  the surface, ``|tau - tau_exact| / max|tau_exact|`` (2D: signed along the result's tangent; 3D: the
  vector's norm), over the points with a number (status below ``too_few_neighbors``);
- ``ok``: fraction of the wall points with status ``ok``; ``finite``: fraction with a number;
- ``abs_integral``: relative error of the integral of ``|tau|`` over the surface (the result's
  surface elements; points without a number count 0);
- ``force``, ``force_exact``: the torque per unit length [N] (2D) or the viscous force along the
  stream [N] (3D), estimated (:func:`mpsshear.drag`) and exact;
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

from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr
from scipy.spatial import cKDTree

from mpsshear import analytic_bodies as exact
from mpsshear.datamodel import FLUID
from mpsshear.errors import MpsshearError
from mpsshear.estimators import status as st
from mpsshear.estimators import method_module, wall_shear
from mpsshear.forces import drag
from mpsshear.synthetic_bodies import BODY_SCENES, fibonacci_sphere

__all__ = ["measure", "exact_abs_integral", "FIGURES", "BODY_CASES", "BodyCase", "body_cases", "body_table",
           "bodies_markdown"]

#: the figures :func:`measure` returns, in table order
FIGURES = ("median", "max", "ok", "finite", "abs_integral", "force", "force_exact", "torque", "drag", "seconds",
           "tree_seconds")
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
    method_module(method)  # imported before the clock starts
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
        "force": np.nan,
        "force_exact": np.nan,
        "torque": np.nan,
        "drag": np.nan,
        "seconds": seconds,
        "tree_seconds": _bare_tree_seconds(ds, res, float(np.nanmax(res["radius"].values))),
    }
    want = exact.body_flow_field(spec, "forces")
    if dim == 2:
        key = "strain_rate" if "strain_rate" in spec else "shear_rate"
        t_scale = 2 * np.pi * spec["mu"] * spec[key] * spec["radius"] ** 2
        out["force"], out["force_exact"] = float(forces["torque"].values[0, 0]), float(want["torque"])
        out["torque"] = (out["force"] - out["force_exact"]) / t_scale
    else:
        stream = np.asarray(spec["stream"], dtype=float)
        along = stream / np.linalg.norm(stream)
        out["force"] = float(forces["drag_force"].values[0, 0] @ along)
        out["force_exact"] = float(want["viscous_force"] @ along)
        out["drag"] = out["force"] / out["force_exact"] - 1.0
    return out


# ----------------------------------------------------------------------------------------------
# The study's rows


@dataclass(frozen=True)
class BodyCase:
    """One synthetic body snapshot: flow (a key of :data:`mpsshear.synthetic_bodies.BODY_SCENES`),
    wall style, a / l0, surface declared or not."""

    flow: str
    style: str
    resolution: int
    declared: bool

    @property
    def case_id(self) -> str:
        return f"{self.flow}_{self.style}_r{self.resolution}_{'declared' if self.declared else 'undeclared'}"

    def dataset(self) -> xr.Dataset:
        return BODY_SCENES[self.flow](self.resolution, wall_style=self.style, declare_surface=self.declared)


def body_cases(kind: str) -> list[BodyCase]:
    """``"quick"``: the 2D cylinders at a / l0 = 10 (MPS walls, declared) and the sphere at a / l0 = 5
    (MPS walls, undeclared: the case schema may not know spheres), a few seconds per method;
    ``"full"``: every flow x wall style x a / l0 in (5, 10, 20) x declared or not (the a / l0 = 20 sphere
    has 1.73e5 particles); anything else: none."""
    if kind == "quick":
        return [BodyCase("cylinder_strain", "mps", 10, True), BodyCase("cylinder_shear", "mps", 10, True),
                BodyCase("sphere_stokes", "mps", 5, False)]
    if kind == "full":
        return [BodyCase(f, s, r, d) for f in BODY_SCENES for s in ("mps", "sph") for r in (5, 10, 20)
                for d in (True, False)]
    return []


#: body_table's columns (errors as fractions; force the torque per length [N] in 2D, the viscous drag [N] in 3D)
COLUMNS = ("case", "flow", "walls", "resolution", "surface", "method", "particles", "median_error", "max_error",
           "ok_fraction", "abs_integral_error", "force", "force_exact", "force_error", "seconds", "tree_ratio",
           "refused")


def body_table(kind: str, methods, *, cases: list[BodyCase] | None = None) -> pd.DataFrame:
    """One row per body case (:func:`body_cases`, or ``cases``) and method: errors against the exact flow
    and the time per snapshot (see the module doc; ``force_error`` is the torque's error relative to
    ``2 pi mu rate a^2`` in 2D, the viscous drag's relative error in 3D; ``refused`` the library's message
    where it refused the case)."""
    rows = []
    for case in (body_cases(kind) if cases is None else cases):
        ds = case.dataset()
        for method in methods:
            fig = measure(ds, method)
            row = {"case": case.case_id, "flow": case.flow, "walls": case.style, "resolution": case.resolution,
                   "surface": "declared" if case.declared else "none", "method": method,
                   "particles": int(ds.sizes["particle"]), "refused": fig.get("error", "")}
            if "error" not in fig:
                force_error = fig["torque"] if np.isfinite(fig["torque"]) else fig["drag"]
                row.update(median_error=fig["median"], max_error=fig["max"], ok_fraction=fig["ok"],
                           abs_integral_error=fig["abs_integral"], force=fig["force"], force_exact=fig["force_exact"],
                           force_error=force_error, seconds=fig["seconds"],
                           tree_ratio=fig["seconds"] / fig["tree_seconds"] if fig["tree_seconds"] > 0 else np.nan)
            rows.append(row)
    return pd.DataFrame(rows, columns=list(COLUMNS))


def bodies_markdown(table: pd.DataFrame) -> str:
    """The body rows as a markdown section of ``study.md`` (errors in %)."""
    if table is None or not len(table):
        return ""
    lines = ["## Bodies in exact Stokes flows: error against speed", "",
             "Synthetic snapshots (`mpsshear.synthetic_bodies`: fluid lattice jittered by 0.15 spacing, wall rows "
             "along the surface) of the exact flows of `mpsshear.analytic` (PHYSICS.md section 7). Per-point error of "
             "the wall shear stress over the largest exact value (median, max), wall points `ok`, integral of "
             "|tau|, and the torque (2D, relative to 2 pi mu rate a^2) or the viscous drag (3D); time per snapshot "
             "and its ratio to a bare cKDTree build + ball query. The full grid: `benchmarks/measure_bodies.py`, "
             "docs/bodies.md.", "",
             "| case | method | median % | max % | ok % | int abs(tau) % | torque/drag % | s/snapshot | x tree |",
             "|---|---|---|---|---|---|---|---|---|"]

    def pct(v, fmt=".1f"):
        return "" if not np.isfinite(v) else format(100 * v, fmt)

    for r in table.itertuples(index=False):
        if r.refused:
            lines.append(f"| {r.case} | {r.method} | refused: {str(r.refused)[:120].replace('|', '/')} | | | | | | |")
            continue
        lines.append(f"| {r.case} | {r.method} | {pct(r.median_error, '.2f')} | {pct(r.max_error)} "
                     f"| {pct(r.ok_fraction, '.0f')} | {pct(r.abs_integral_error, '+.2f')} | {pct(r.force_error, '+.2f')} "
                     f"| {r.seconds:.3f} | {r.tree_ratio:.1f} |")
    return "\n".join(lines) + "\n"
