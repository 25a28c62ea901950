"""Errors of mpsshear on the real solver output in this folder, against the analytic flow and the run's momentum balance.

Usage (from the repository root)::

    python tests/data/external/measure.py              # every dataset, methods quadratic, paper (compatible if present)
    python tests/data/external/measure.py --radii 3.1 3.6 5.1 --per-snapshot

For every dataset of ``datasets.json`` and every method it prints, per snapshot and wall, the mean
wall shear stress [Pa] over the wall points in the dataset's window and its relative error against
``mpsshear.analytic.wall_shear_stress`` at the file's time, and the window's drag (bottom + top,
along the flow) against the body force on the fluid in the window, ``rho * a * (window length *
channel height)`` per unit depth (2D). The files are analysed as the solvers wrote them
(``mpsshear.analyze`` on the folder, no conversion); the test ``tests/test_external_real.py`` uses
the same functions.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATASETS = HERE / "datasets.json"


def datasets() -> dict:
    """name -> dataset dict of ``datasets.json`` with absolute ``folder`` and ``case`` paths."""
    table = json.loads(DATASETS.read_text())
    out = {}
    for name, entry in table.items():
        if name.startswith("_"):
            continue
        entry = dict(entry)
        entry["folder"] = HERE / entry["folder"]
        entry["case"] = HERE / entry["case"]
        out[name] = entry
    return out


def case_dict(entry: dict) -> dict:
    return json.loads(Path(entry["case"]).read_text())


@dataclass
class Measurement:
    """One snapshot of one dataset analysed with one method and radius."""

    time: float              # [s] the file's time (datasets.json)
    wall_mean: dict          # wall name -> mean wall shear stress [Pa] over the window's wall points
    wall_points: dict        # wall name -> number of wall points in the window
    wall_bad: dict           # wall name -> points in the window whose status is not 0
    analytic: dict           # wall name -> analytic wall shear stress [Pa] at ``time``
    drag: float              # [N/m] sum over the window's wall points of tau * t_flow * ds (2D)
    body_force: float        # [N/m] rho * a * window length * channel height
    exact_drag: float        # [N/m] the same drag from the analytic wall shear (below the body force while the flow develops)

    def error(self, wall: str) -> float:
        """Relative error of the wall's window mean against the analytic value."""
        return self.wall_mean[wall] / self.analytic[wall] - 1.0

    @property
    def balance_error(self) -> float:
        """Relative error of the window's drag against the body force on its fluid."""
        return self.drag / self.body_force - 1.0


def _in_window(position: np.ndarray, window: dict | None) -> np.ndarray:
    axes = {"x": 0, "y": 1, "z": 2}
    keep = np.isfinite(position[:, 0])
    for axis, (lo, hi) in (window or {}).items():
        keep &= (position[:, axes[axis]] >= lo) & (position[:, axes[axis]] < hi)
    return keep


def analyse(entry: dict, *, method: str | None = None, radius_spacings=None):
    """``mpsshear.analyze`` on the dataset's folder as it came (no outputs written).

    ``radius_spacings``: None (the method's default), a number of spacings, or ``"auto"``."""
    import mpsshear

    if radius_spacings is None:
        options = {}
    elif radius_spacings == "auto":
        options = {"radius": "auto"}
    else:
        options = {"radius_spacings": float(radius_spacings)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mpsshear.analyze(entry["folder"], case=str(entry["case"]), method=method,
                                estimator_options=options, write=False, figures=False)


def measure(entry: dict, result) -> list[Measurement]:
    """Per snapshot of ``result`` (in time order): window means, analytic values and the balance."""
    from mpsshear import analytic

    case = case_dict(entry)
    flow_axis = {"x": 0, "y": 1, "z": 2}[entry["flow_axis"]]
    accel = float(entry["body_force"][flow_axis])
    (axis, (lo, hi)), = entry["window"].items()
    body = case["fluid"]["density"] * accel * (hi - lo) * entry["channel_height"]
    times = [float(t) for t in entry["times"].values()]
    if result.sizes["time"] != len(times):
        raise AssertionError(f"{entry['folder']}: {result.sizes['time']} snapshots analysed, "
                             f"{len(times)} files listed in datasets.json")
    per_wall = "wall_body" if "wall_body" in result else "body"  # the wall's body name, (time, wall)
    out = []
    for k, t in enumerate(times):
        snap = result.isel(time=k)
        names = np.asarray(snap[per_wall].values).astype(str)
        pos = np.asarray(snap["position"].values, float)
        tau = np.asarray(snap["wall_shear_stress"].values, float)
        tangent = np.asarray(snap["tangent"].values, float)
        ds = np.asarray(snap["surface_element"].values, float)
        status = np.asarray(snap["status"].values)
        window = _in_window(pos, entry["window"])
        means, counts, bad, exact = {}, {}, {}, {}
        drag = exact_drag = 0.0
        for wall in entry["walls"]:
            sel = window & (names == wall)
            counts[wall] = int(sel.sum())
            bad[wall] = int((sel & (status != 0)).sum())
            means[wall] = float(np.nanmean(tau[sel])) if sel.any() else float("nan")
            exact[wall] = float(analytic.wall_shear_stress(case, wall, t))
            drag += float(np.nansum(tau[sel] * tangent[sel, flow_axis] * ds[sel]))
            exact_drag += float(np.sum(exact[wall] * tangent[sel, flow_axis] * ds[sel]))
        out.append(Measurement(t, means, counts, bad, exact, drag, body, exact_drag))
    return out


def methods() -> list[str]:
    from mpsshear.estimators import METHODS

    return [m for m in ("quadratic", "paper", "compatible") if m in METHODS]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radii", nargs="*", default=[None],
                        help="fit radii in spacings, or auto (default: each method's own)")
    parser.add_argument("--methods", nargs="*", default=None)
    parser.add_argument("--datasets", nargs="*", default=None)
    args = parser.parse_args(argv)
    table = datasets()
    print("dataset        method     radius  t[s]     wall    n  bad  tau_mean[Pa]  tau_exact[Pa]  err_exact  "
          "drag/body-1  (exact drag/body-1)")
    for name in args.datasets or table:
        entry = table[name]
        for method in args.methods or methods():
            for radius in args.radii:
                try:
                    result = analyse(entry, method=method, radius_spacings=radius)
                    rows = measure(entry, result)
                except Exception as exc:  # noqa: BLE001 - a script that reports what fails today
                    print(f"{name:14s} {method:10s} {radius!s:6s}  FAILS: {type(exc).__name__}: "
                          f"{str(exc).splitlines()[0][:150]}")
                    continue
                label = str(radius) if radius else "dflt"
                for m in rows:
                    for wall in entry["walls"]:
                        print(f"{name:14s} {method:10s} {label:6s}  {m.time:<8.4g} {wall:7s} {m.wall_points[wall]:4d} "
                              f"{m.wall_bad[wall]:3d}  {m.wall_mean[wall]:12.5g}  {m.analytic[wall]:13.5g}  "
                              f"{m.error(wall):+9.2%}  {m.balance_error:+9.2%}  ({m.exact_drag / m.body_force - 1:+.2%})")
                steady = [m for m in rows if m.time >= entry.get("steady_from", 0.0)]
                if steady:
                    errs = np.array([[m.error(w) for w in entry["walls"]] for m in steady])
                    bal = np.array([m.balance_error for m in steady])
                    print(f"{name:14s} {method:10s} {label:6s}  steady snapshots: |err_exact| max {np.nanmax(np.abs(errs)):.2%}, "
                          f"spread {np.nanmax(errs) - np.nanmin(errs):.2%}; |drag/body-1| max {np.nanmax(np.abs(bal)):.2%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
