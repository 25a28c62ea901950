"""Measure candidate per-particle criteria for an ``under_resolved`` flag on the study's cached runs.

Issue 11 asks that no ``ok`` estimate of the study be more than 50 % off. A soft flag for an
under-resolved wall profile, decided from the data at each wall particle, would have to separate
the ``ok`` estimates more than 50 % off from the good ones (error < 10 %). This script reads the
solver snapshots and the per-method analyses that ``mpsshear study`` left in its work folder
(``<work>/<case>/run``, ``<work>/<case>/<method>/shear.nc`` and ``errors.csv``; nothing is
written there), re-fits ``quadratic`` without fallback at 3.1, 3.6, 4.6 and 5.4 spacings, and
prints, for each candidate indicator, its quantiles over the bad and the good ``ok`` estimates
(counted as the study counts them: t > 0, reference at least 10 % of the wall's largest).

Candidates: ``d36_46`` / ``d31_54`` the relative disagreement of the slopes at two radii,
``|b1 - b2| / max(|b1|, |b2|)``; ``se36`` / ``se54`` the slope's standard error over |slope|;
``spread`` the range of the four slopes over the largest.

Usage: ``python benchmarks/measure_under_resolved.py WORK [CASE ...]`` (default: every case
folder of WORK except the ``_t8`` Fig. 6 runs). About 40 s on the full study's 53 cases.
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from mpsshear.estimators import resolution, wall_shear
from mpsshear.io.series import open_series

METHODS = ("paper", "quadratic", "linear", "weighted", "lsq2d", "wall_force", "compatible")
RADII = (3.1, 3.6, 4.6, 5.4)  # spacings
indicator = resolution.indicator
resolution.THRESHOLD = np.inf  # measure, flag nothing
FLOOR = 0.1  # as study.REFERENCE_FLOOR
THRESHOLDS = {"cubic": (0.1, 0.2, 0.3, 0.5, 0.75, 1.0)}


def _errors(m: xr.Dataset, ref: pd.DataFrame) -> np.ndarray:
    """(T, W) relative error of every estimate against its wall's analytic value (NaN where not counted)."""
    time, tau, body = m["time"].values, m["wall_shear_stress"].values, m["wall_body"].values
    err = np.full(tau.shape, np.nan)
    for b, rows in ref.groupby("body"):
        r = np.full(len(time), np.nan)
        for t, a in zip(rows["time"], rows["analytic"]):
            k = np.flatnonzero(np.isclose(time, t))
            r[k] = a
        scale = np.nanmax(np.where(time > 0, np.abs(r), np.nan))
        use = np.isfinite(r) & (np.abs(r) >= FLOOR * scale) & (time > 0)
        with np.errstate(all="ignore"):
            e = np.abs(tau - r[:, None]) / np.abs(r)[:, None]
        sel = use[:, None] & (body == b)
        err[sel] = e[sel]
    return err


def measure(work: Path, cases: list[str]):
    rows = []
    for cid in cases:
        folder = work / cid
        ds = open_series(folder / "run", case=folder / "run" / "case.json")
        seen = []
        resolution.indicator = lambda scene, _f=indicator: seen.append(_f(scene)) or seen[-1]
        fits = {r: wall_shear(ds, method="quadratic", radius_spacings=r, fallback=()) for r in RADII}
        resolution.indicator = indicator
        nt, nw = fits[3.6]["status"].shape
        cubic = np.full((nt, nw), np.nan)
        for it, v in enumerate(seen[:nt]):
            cubic[it, :len(v)] = v
        b = {r: f["shear_rate"].values for r, f in fits.items()}
        stacked = np.stack(list(b.values()))
        with np.errstate(all="ignore"):
            def dis(x, y):
                return np.abs(b[x] - b[y]) / np.maximum(np.abs(b[x]), np.abs(b[y]))
            ind = {"cubic": cubic, "d36_46": dis(3.6, 4.6), "d31_54": dis(3.1, 5.4),
                   "se36": fits[3.6]["std_error"].values / np.abs(b[3.6]),
                   "se54": fits[5.4]["std_error"].values / np.abs(b[5.4]),
                   "spread": (np.nanmax(stacked, 0) - np.nanmin(stacked, 0)) / np.nanmax(np.abs(stacked), 0)}
        for method in METHODS:
            path = folder / method / "shear.nc"
            if not path.is_file():
                continue
            with xr.open_dataset(path) as m:
                assert np.array_equal(m["particle"].values, fits[3.6]["particle"].values), (cid, method)
                ref = pd.read_csv(folder / method / "errors.csv")
                err = _errors(m, ref[ref["quantity"] == "wall_shear_stress"])
                ok = (m["status"].values == 0) & np.isfinite(err)
                times = np.broadcast_to(m["time"].values[:, None], err.shape)
                for i in np.flatnonzero(ok.ravel()):
                    rows.append((cid, method, str(m["wall_body"].values.ravel()[i]), float(times.ravel()[i]),
                                 float(err.ravel()[i]), *[float(v.ravel()[i]) for v in ind.values()]))
        print(cid, file=sys.stderr, flush=True)
    return rows, list(ind)


def main(argv):
    work = Path(argv[0])
    cases = argv[1:] or sorted(p.name for p in work.iterdir() if (p / "run").is_dir() and not p.name.endswith("_t8"))
    rows, names = measure(work, cases)
    err = np.array([r[4] for r in rows])
    x = np.array([r[5:] for r in rows], float)
    bad, good = err > 0.5, err < 0.1
    print(f"ok estimates {len(rows)}, more than 50 % off {bad.sum()}, under 10 % off {good.sum()}")
    for j, name in enumerate(names):
        q95 = np.nanquantile(x[good, j], 0.95)
        missed = bad & ~(x[:, j] > q95)
        where = collections.Counter((rows[i][0], rows[i][2], rows[i][3]) for i in np.flatnonzero(missed))
        for t in THRESHOLDS.get(name, ()):
            flagged = x[:, j] > t
            print(f"  {name} > {t}: flags {flagged[good].mean():.3f} of the good, {flagged.mean():.3f} of all; "
                  f"largest unflagged error {np.nanmax(np.where(flagged, np.nan, err)):.3f}")
        print(f"{name}: bad q0/q01/q05/q50 {np.round(np.nanquantile(x[bad, j], [0, .01, .05, .5]), 3)}, "
              f"good q95/q99 {np.round(np.nanquantile(x[good, j], [.95, .99]), 3)}; "
              f"bad at or below the good q95 (a threshold flagging 5 % of good estimates would miss): "
              f"{missed.sum()}, most at {where.most_common(3)}")


if __name__ == "__main__":
    main(sys.argv[1:])
