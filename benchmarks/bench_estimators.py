"""Speed and accuracy of the wall-shear estimators. Prints figures; asserts nothing about time.

1. Estimator time for 1e4..1e6 fluid and 1e3..1e5 wall particles (steady Poiseuille strips), as
   ratios against a bare cKDTree build + query over the same points, against a per-wall-particle
   Python loop with np.polyfit on the same data, and against reading the snapshot from a VTU.
2. Error against cost for every method on five exact-field scenes (table + PNG).
1b. ``compatible`` (the default) against ``quadratic``, alternated in one run (1.0e6 fluid / 1.05e5 walls).
3. The measurements behind the defaults of ``quadratic``: free vs no-slip intercept against a
   shifted no-slip point, and the radius against truncation error, noise and fallbacks.
4. The reference solver's Poiseuille runs (the paper's matrix, both schemes): condition number
   against error (the ``rank_deficient`` threshold, ``profile.MAX_CONDITION``) and the wall-mean
   errors of ``quadratic`` and ``compatible``.

Measured 2026-12-16, second session (``--sections 1b``, two runs, load average 5 / 4): at 1.0e6
fluid / 1.05e5 walls quadratic 3.85 / 2.25 s, compatible 4.38 / 2.30 s (1.14 / 1.02 x), compatible
fitting the pressure field 14.1 / 5.9 s (3.67 / 2.63 x).
Sections 1 and 3 time and measure ``quadratic`` by name (the per-wall polyfit loops they compare with are
quadratic fits); section 2 prints every method, ``compatible`` included.

Measured 2026-12-16 (load average 8-10, so the times are loose; the ratios side by side):
section 1b at 9.5e5 fluid / 1e5 walls, quadratic 3.87 s, compatible 3.80 s (0.98 x), compatible
fitting the pressure field 18.6 s (4.8 x); at 9.5e4 / 1e4 1.25 x and 4.3 x. Section 4 (the same
runs through the command line): 18,480 fits; every fit with three fluid layers has condition
33-54, every two-layer fit 3,353 or more, and every estimate more than 50 % off 3,353 or more.
Section 2 (and its PNG) re-made the same day at that load, with ``compatible``: rms error 3.6e-4
(quadratic 3.8e-2) on the start-up channel, 5.8e-5 (3.1e-3) Taylor-Couette, 5.3e-3 (8.5e-2) Stokes,
5.4e-2 (9.9e-2) under 1 % noise, round-off on the SPH rows; its times per wall are within the
load's scatter of quadratic's.

Run: ``.venv/bin/python benchmarks/bench_estimators.py [--quick]`` (the PNG goes to
docs/benchmarks/estimators_error_vs_cost.png).

Measured (section 1, 2 cores; before = commit 3947828, after = this pass: the same numbers bit for
bit, with fewer passes and temporaries: near_mask by grid dilation, CSR-of-ones sums and reused
buffers in the fit, per-wall decisions and zero-axis skips in gather, leaner pair post-processing).
"before, quiet" is one run at load average 0.9; "before / after, loaded": of four runs each,
alternated while another engineer's solver benchmark kept the load average at 2.5-3.5, the run with
the smallest time (its ratios beside it):

    fluid / walls      us per wall              x bare tree              tree loop x        x read
                   before  before  after     before  before  after    before  before after  before  after
                   quiet   loaded  loaded    quiet   loaded  loaded   quiet   loaded loaded loaded  loaded
    9.5e3 / 1e3      9.9     8.8    8.7       3.31    2.98    2.83     4.0     4.8   4.7      -      -
    9.5e4 / 1e4      7.2     6.8    5.8       2.22    2.14    1.80     5.6     6.1   7.2      -      -
    9.5e5 / 1e5      7.7     7.5    5.9       2.02    1.80    1.54     5.9     5.5   6.9     0.97   0.77
    1.0e6 / 2e3     19.4    17.6   15.9       0.17    0.16    0.14     2.0     2.3   2.4     0.07   0.06

After, quiet (2026-12-15, load average 0.6, one run): 9.0 / 6.0 / 6.1 / 18.8 us per wall; 3.02 /
1.84 / 1.55 / 0.16 x bare tree; tree loop 4.5 / 6.7 / 7.3 / 2.1 x; brute loop 21 / 292 / 4,917 /
1,244 x; x read 0.79 (9.5e5 / 1e5) and 0.08 (1e6 / 2e3, a 1000 x 1000 channel). Two special cases
of the pass were then dropped for simpler code (a fused relative-velocity projection with zero-axis
skips, and np.mod skipped for in-range coordinates): quiet, 9.5 / 6.4 / 6.6 / 18.6 us per wall,
1.64 x bare tree, tree loop 6.2 x and x read 0.83 at 9.5e5 / 1e5, 0.07 at 1e6 / 2e3.

At 9.5e5 / 1e5 the call now takes (cProfile, loaded, 635 ms in all; before 799 ms): gather 265 ms
(before 344: its pair search 197, of which the cKDTree builds and dual-tree search 125 (their pair
order fixes the order of every sum, so they stay), the near-fluid cut 18, the samples 49), the
batched fit 172 ms (before 200: np.linalg.eigh of the 1e5 3x3 normal matrices 87, the sums, solve
and covariances 85), the rest of fit_once 20 ms, the scene 163 ms (before 210: the facing-row and
surface-element searches 89, the near-fluid cut 15, geometry and the rest 59) and the result
Dataset 6 ms (before 12). near_mask was 90 ms of the before (now 33).
Timings move by up to 2x with the load; the ratios are more stable. The "tree loop" (a prebuilt
cKDTree queried per wall particle + np.polyfit) costs about 40-50 us per wall particle here. Against
the plain per-particle loop (distances to all fluid + np.polyfit, "brute loop x") it is 20x faster
at 1e4 fluid and 250-4700x from 1e5 on. At 1e4 fluid the call takes about 9 ms, of which case
validation and the xarray result took about 4 ms when last measured (not re-measured in this pass).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import FLUID, case_of
from mpsshear.estimators import METHODS
from mpsshear.estimators import status as st
from timing import best_of  # benchmarks/timing.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
PNG = ROOT / "docs" / "benchmarks" / "estimators_error_vs_cost.png"


def rel_error(ds, res, walls=None):
    """Per-wall-particle relative error of the shear rate against the case's reference flow."""
    case = case_of(ds)
    t = ds["time"].values[0]
    body = res["body"].values[0]
    err = np.full(len(body), np.nan)
    for wall in (walls or sorted(set(body) - {""})):
        sel = body == wall
        err[sel] = res["shear_rate"].values[0][sel] / analytic.wall_shear_rate(case, wall, t) - 1
    return err


# ----------------------------------------------------------------------------------------------
# 1. speed


def polyfit_loop(ds, res, sample):
    """The naive estimator: per wall particle, a tree query and np.polyfit (tree prebuilt: generous)."""
    pos = ds["position"].values[0]
    vel = ds["velocity"].values[0]
    fluid = ds["kind"].values[0] == FLUID
    case = case_of(ds)
    length = case["periodic"]["x"][1]
    fpos, fvel = pos[fluid], vel[fluid]
    tree = cKDTree(np.column_stack([np.mod(fpos[:, 0], length), fpos[:, 1] + 1.0]), boxsize=[length, 1e6])
    r = res.attrs["radius"]
    pts = res["position"].values[0][sample]
    normals = res["normal"].values[0][sample]
    t0 = time.perf_counter()
    out = np.empty(len(sample))
    for k in range(len(sample)):  # the loop this project replaces
        idx = tree.query_ball_point([np.mod(pts[k, 0], length), pts[k, 1] + 1.0], r)
        disp = fpos[idx] - pts[k]
        disp[:, 0] -= length * np.round(disp[:, 0] / length)
        d = disp @ normals[k]
        u = fvel[idx] @ np.array([normals[k, 1], -normals[k, 0]])
        out[k] = np.polyfit(d, u, 2)[1]
    return time.perf_counter() - t0, out


def brute_loop(ds, res, sample):
    """The plainest loop: per wall particle, distances to every fluid particle, then np.polyfit."""
    pos = ds["position"].values[0]
    vel = ds["velocity"].values[0]
    fluid = ds["kind"].values[0] == FLUID
    length = case_of(ds)["periodic"]["x"][1]
    fpos, fvel = pos[fluid], vel[fluid]
    r = res.attrs["radius"]
    pts = res["position"].values[0][sample]
    normals = res["normal"].values[0][sample]
    t0 = time.perf_counter()
    for k in range(len(sample)):
        disp = fpos - pts[k]
        disp[:, 0] -= length * np.round(disp[:, 0] / length)
        near = np.hypot(disp[:, 0], disp[:, 1]) < r
        d = disp[near] @ normals[k]
        u = fvel[near] @ np.array([normals[k, 1], -normals[k, 0]])
        np.polyfit(d, u, 2)
    return time.perf_counter() - t0


def bare_tree(ds, res):
    """A bare cKDTree build over all fluid plus one fixed-radius query at every estimate point."""
    pos = ds["position"].values[0]
    fluid = ds["kind"].values[0] == FLUID
    length = case_of(ds)["periodic"]["x"][1]
    fp = np.column_stack([np.mod(pos[fluid, 0], length), pos[fluid, 1] + 1.0])
    qp = res["position"].values[0]
    qp = np.column_stack([np.mod(qp[:, 0], length), qp[:, 1] + 1.0])

    def run():
        tree = cKDTree(fp, boxsize=[length, 1e6])
        return tree.query_ball_point(qp, res.attrs["radius"], return_sorted=False)

    return best_of(run, 3)[0]


def read_time(ds, folder):
    """Seconds to read the snapshot back from a binary VTU (mpsshear.io.open_snapshot)."""
    import meshio

    path = Path(folder) / "snap_0000.vtu"
    pos = ds["position"].values[0]
    pts = np.column_stack([pos, np.zeros(len(pos))])
    vel = np.column_stack([ds["velocity"].values[0], np.zeros(len(pos))])
    mesh = meshio.Mesh(pts, [("vertex", np.arange(len(pos))[:, None])],
                       point_data={"velocity": vel, "kind": ds["kind"].values[0].astype(np.int32),
                                   "pressure": np.zeros(len(pos))})
    meshio.write(path, mesh, binary=True, compression=None)
    case = case_of(ds)
    try:
        from mpsshear.io import open_snapshot

        t, _ = best_of(lambda: open_snapshot(path, case=case), 2)
        how = "mpsshear.io.open_snapshot"
    except Exception as error:  # the reader may reject a bare file: fall back to meshio itself
        t, _ = best_of(lambda: meshio.read(path), 2)
        how = f"meshio.read ({type(error).__name__})"
    path.unlink()
    return t, how


def speed(quick):
    print("\n== 1. speed: steady Poiseuille strips (resolution = fluid rows + 1), method quadratic "
          "(compatible, the default, against it: section 1b) ==")
    configs = [(500, 20), (5000, 20), (50000, 20), (1000, 1000)]
    if quick:
        configs = [(500, 20), (5000, 20)]
    header = (f"{'fluid':>9} {'walls':>7} {'estimate s':>10} {'us/wall':>8} {'x bare tree':>11} "
              f"{'tree loop x':>14} {'brute loop x':>14} {'x read':>7}")
    print(header)
    rows = []
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as folder:
        for nx, res_ in configs:
            l0 = 0.2 / res_
            ds = synthetic.poiseuille_channel(res_, strip_length=nx * l0)
            n_fluid = int((ds["kind"].values[0] == FLUID).sum())
            t_est, res = best_of(lambda: mpsshear.wall_shear(ds, method="quadratic"), 3)  # best of 3: the machine is shared
            n_walls = res.sizes["wall"]
            t_tree = bare_tree(ds, res)
            rng = np.random.default_rng(0)
            sample = np.sort(rng.choice(n_walls, min(n_walls, 2000), replace=False))
            t_loop, slopes = polyfit_loop(ds, res, sample)
            agree = np.abs(slopes / res["shear_rate"].values[0][sample] - 1).max()
            t_loop_all = t_loop * n_walls / len(sample)
            t_read, how = read_time(ds, folder) if n_fluid >= 5e5 else (np.nan, "")
            few = sample[:: max(1, len(sample) // 20)]
            t_brute = brute_loop(ds, res, few) * n_walls / len(few)
            rows.append((n_fluid, n_walls, t_est, t_tree, t_loop_all, t_read, t_brute))
            print(f"{n_fluid:9d} {n_walls:7d} {t_est:10.3f} {1e6 * t_est / n_walls:8.1f} {t_est / t_tree:11.2f} "
                  f"{t_loop_all / t_est:14.1f} {t_brute / t_est:14.0f} "
                  f"{t_est / t_read if np.isfinite(t_read) else float('nan'):7.2f}"
                  f"   (loop on {len(sample)} walls, scaled; max |loop/ours - 1| = {agree:.1e}"
                  + (f"; read {t_read:.2f} s by {how}" if how else "") + ")")
    print("x bare tree: estimator / (cKDTree build + query_ball_point at the wall points); tree loop x: "
          "(per-wall Python loop, prebuilt cKDTree query + np.polyfit) / estimator; brute loop x: (per-wall loop, "
          "distances to all fluid + np.polyfit) / estimator; loops timed on samples and scaled to all walls; "
          "x read: estimator / reading the VTU (goal <= 0.25)")
    return rows


def compatible_cost(quick):
    """``compatible`` against ``quadratic`` on one snapshot, timed alternately in one run (best of 3 each)."""
    nx = 5000 if quick else 52632  # 19 fluid rows: 1.0e6 fluid, 1.05e5 wall particles
    print(f"\n== 1b. cost of 'compatible' against 'quadratic' (start-up Poiseuille strip, resolution 20, "
          f"{nx} columns; alternated, best of 3 each) ==")
    l0 = 0.2 / 20
    ds = synthetic.poiseuille_channel(20, t=1.0, strip_length=nx * l0)
    n_fluid = int((ds["kind"].values[0] == FLUID).sum())
    best = {"quadratic": np.inf, "compatible": np.inf, "compatible, pressure field": np.inf}
    with_p = ds.copy()
    with_p["pressure"] = (("time", "particle"), np.zeros((1, ds.sizes["particle"])))
    runs = {"quadratic": (ds, {"method": "quadratic"}), "compatible": (ds, {"method": "compatible"}),
            "compatible, pressure field": (with_p, {"method": "compatible", "pressure_gradient": "field"})}
    for _ in range(3):
        for name, (data, kw) in runs.items():
            t, res = best_of(lambda: mpsshear.wall_shear(data, **kw), 1)
            best[name] = min(best[name], t)
    n_walls = res.sizes["wall"]
    for name, t in best.items():
        print(f"   {name:27s} {t:7.3f} s  {1e6 * t / n_walls:6.1f} us/wall  x quadratic {t / best['quadratic']:5.2f}"
              f"   ({n_fluid} fluid, {n_walls} walls)")
    return best


# ----------------------------------------------------------------------------------------------
# 2. error against cost


def scenes():
    l0 = 0.2 / 20
    noisy = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2, strip_length=64 * l0)
    rng = np.random.default_rng(1)
    fluid = noisy["kind"].values[0] == FLUID
    noisy["velocity"].values[0, fluid] += 0.01 * np.abs(noisy["velocity"].values).max() * rng.standard_normal(
        (fluid.sum(), 2))
    return {
        "Poiseuille start-up, jittered, res 20, t=2 s": synthetic.poiseuille_channel(
            20, t=2.0, layout="jittered", jitter=0.2, strip_length=64 * l0),
        "SPH rows, relaxed, no surfaces, no-slip shift 0.2 l0, res 20": synthetic.poiseuille_channel(
            20, layout="relaxed", wall_style="sph", declare_surfaces=False, slip_shift=0.2 * l0,
            strip_length=64 * l0),
        "Taylor-Couette start-up, rings, res 20, t=1.5 s": synthetic.taylor_couette_annulus(20, t=1.5),
        "Stokes first problem, res 40, t=0.2 s": synthetic.stokes_first_plate(40, t=0.2, strip_length=0.32),
        "Poiseuille steady, jittered, 1% velocity noise, res 20": noisy,
    }


def error_vs_cost(quick):
    print("\n== 2. error against cost, every method (rms / max relative error over wall particles; "
          "time per wall particle) ==")
    table = {}
    for name, ds in scenes().items():
        print(f"-- {name}")
        for method in METHODS:
            t, res = best_of(lambda: mpsshear.wall_shear(ds, method=method), 1 if quick else 5)
            err = rel_error(ds, res)
            good = res["status"].values[0] < st.TOO_FEW
            rms = float(np.sqrt(np.nanmean(err[good] ** 2))) if good.any() else np.nan
            mx = float(np.nanmax(np.abs(err[good]))) if good.any() else np.nan
            us = 1e6 * t / res.sizes["wall"]
            flagged = int((res["status"].values[0] != st.OK).sum())
            table[(name, method)] = (rms, mx, us)
            print(f"   {method:11s} rms {rms:9.2e}  max {mx:9.2e}  {us:8.1f} us/wall  flagged {flagged}/{res.sizes['wall']}")
    plot(table)
    return table


def plot(table):
    """One panel per scene: rms error against time per wall particle, one labelled point per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(k[0] for k in table))
    colors = dict(zip(METHODS, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    floor = 1e-13
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    for ax, name in zip(axes.ravel(), names):
        for method in METHODS:
            rms, _, us = table[(name, method)]
            if not np.isfinite(rms):
                continue
            y = max(rms, floor)
            ax.scatter(us, y, color=colors[method], s=40, zorder=3)
            ax.annotate(method, (us, y), textcoords="offset points", xytext=(4, 3), fontsize=7)
        ax.set_yscale("log")
        ax.set_xlim(left=0)
        ax.set_title(name, fontsize=8.5)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel("us per wall particle", fontsize=8)
        ax.set_ylabel("rms relative error", fontsize=8)
        lo, hi = ax.get_ylim()
        ax.set_ylim(min(lo, 1e-4), max(hi, 1.0))
    ax = axes.ravel()[-1]
    ax.axis("off")
    # short lines: the panel is a third of the figure wide, and text is not clipped to it
    ax.text(0.0, 1.0, "Error against cost of every method\n"
            "on exact fields (errors below 1e-13 are\n"
            "drawn at 1e-13: exact to round-off)\n\n"
            "quadratic: free intercept,\n"
            "  exact surface distance, rigid wall\n"
            "  motion, curvature-aware on cylinders\n"
            "paper: the source paper's fit\n"
            "  (rank-deficient fits flagged)\n"
            "compatible (default): d^2 term from\n"
            "  the wall momentum balance\n"
            "linear: nearest layer, no-slip point\n"
            "weighted: Wendland-weighted quadratic\n"
            "lsq2d: quadratic in normal and\n"
            "  tangential coordinates\n"
            "wall_force: summed MPS viscous-\n"
            "  Laplacian interactions\n\n"
            "time: whole wall_shear call / facing\n"
            "wall particles (small scenes: fixed\n"
            "costs dominate)", fontsize=8.5, va="top", family="monospace", transform=ax.transAxes)
    fig.tight_layout()
    PNG.parent.mkdir(parents=True, exist_ok=True)
    tmp = PNG.with_name(PNG.name + f".tmp-{os.getpid()}.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, PNG)
    print(f"   figure: {PNG.relative_to(ROOT)}")


# ----------------------------------------------------------------------------------------------
# 3. the defaults


def defaults(quick):
    print("\n== 3a. intercept: steady SPH-style channel (relaxed, surfaces declared), effective no-slip point "
          "shifted by delta beyond the surface; max relative error ==")
    print(f"{'res':>4} {'delta/l0':>8} {'free':>10} {'no_slip':>10} {'paper':>10} {'linear':>10} {'wall_force':>10}")
    for res_ in ((20,) if quick else (20, 40)):
        l0 = 0.2 / res_
        for delta in (0.0, 0.1, 0.25, 0.5):
            ds = synthetic.poiseuille_channel(res_, layout="relaxed", wall_style="sph", slip_shift=delta * l0,
                                              accel=1e-8 * 1000 / 1260, fluid={"density": 1000.0, "viscosity": 1e-3})
            cells = []
            for kw in ({"method": "quadratic"}, {"method": "quadratic", "intercept": "no_slip"}, {"method": "paper"},
                       {"method": "linear"},
                       {"method": "wall_force"}):
                cells.append(np.nanmax(np.abs(rel_error(ds, mpsshear.wall_shear(ds, **kw)))))
            print(f"{res_:4d} {delta:8.2f} " + " ".join(f"{c:10.2e}" for c in cells))
    print("   (wall shear stress here ~1e-6 Pa: no absolute tolerance anywhere)")

    print("\n== 3b. radius of 'quadratic' (free intercept): max rel. error on Taylor-Couette start-up (rings, "
          "res 20, t=1.5 s), start-up Poiseuille (jittered, res 20, t=2 s), rms rel. error under 1% noise, "
          "share of fallbacks on a relaxed layout ==")
    l0 = 0.2 / 20
    tc = synthetic.taylor_couette_annulus(20, t=1.5)
    po = synthetic.poiseuille_channel(20, t=2.0, layout="jittered", jitter=0.2, strip_length=64 * l0)
    noisy = scenes()["Poiseuille steady, jittered, 1% velocity noise, res 20"]
    relaxed = synthetic.poiseuille_channel(20, layout="relaxed", strip_length=64 * l0, seed=5)
    print(f"{'radius/l0':>9} {'TC':>10} {'Pois.':>10} {'noise rms':>10} {'fallbacks':>9} {'weighted TC':>11} "
          f"{'weighted noise':>14}")
    for rs in ((2.6, 3.1, 4.1) if quick else (2.6, 3.1, 3.6, 4.1, 5.1)):
        q = {"method": "quadratic", "radius_spacings": rs}
        tc_e = np.nanmax(np.abs(rel_error(tc, mpsshear.wall_shear(tc, **q))))
        po_e = np.nanmax(np.abs(rel_error(po, mpsshear.wall_shear(po, **q))))
        no_e = np.sqrt(np.nanmean(rel_error(noisy, mpsshear.wall_shear(noisy, **q)) ** 2))
        rr = mpsshear.wall_shear(relaxed, **q)
        fb = float(np.mean(rr["status"].values[0] >= st.FALLBACK_RADIUS))
        wtc = np.nanmax(np.abs(rel_error(tc, mpsshear.wall_shear(tc, method="weighted", radius_spacings=rs))))
        wno = np.sqrt(np.nanmean(rel_error(noisy, mpsshear.wall_shear(noisy, method="weighted",
                                                                        radius_spacings=rs)) ** 2))
        print(f"{rs:9.1f} {tc_e:10.2e} {po_e:10.2e} {no_e:10.2e} {fb:9.2f} {wtc:11.2e} {wno:14.2e}")


# ----------------------------------------------------------------------------------------------
# 4. the reference solver's output: the rank-deficiency threshold and compatible against quadratic


def solver_runs(quick):
    """Poiseuille runs of the reference solver (the paper's matrix, both schemes, to t = 1 s), cached
    under $TMPDIR/mpsshear-bench-solver (each a few seconds at 20 and 40, about a minute at 100)."""
    import reference_solver

    cache = Path(os.environ.get("TMPDIR", "/tmp")) / "mpsshear-bench-solver"
    specs = [(r, a, sch) for r in ((20,) if quick else (20, 40, 100)) for a in (0.5, 5.0, 10.0)
             for sch in ("default", "paper") if not (r == 100 and a == 5.0)]
    out = {}
    for r, a, sch in specs:
        folder = cache / f"p_r{r}_a{a}_{sch}"
        if not (folder / "done").exists():
            params = {"accel": a, **({"scheme": "paper"} if sch == "paper" else {})}
            reference_solver.run_scene("poiseuille", resolution=r, params=params, t_end=1.0, dt_out=0.25,
                                       out_dir=folder, progress=False)
            (folder / "done").write_text("ok\n")
        out[(r, a, sch)] = folder
    return out


def solver_matrix(quick):
    import json
    import warnings

    print("\n== 4a. condition number against error on the reference solver's Poiseuille runs (paper and quadratic, "
          "no fallback, radii 2.1-4.6 spacings, t = 0.25-1 s) ==")
    rows = []
    runs = solver_runs(quick)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for key, folder in runs.items():
            ds = mpsshear.open_series(str(folder)).isel(time=slice(1, None))
            case = json.loads(ds.attrs["case"])
            for method in ("paper", "quadratic"):
                for rs in np.arange(2.1, 4.61, 0.25):
                    res = mpsshear.wall_shear(ds, method=method, radius_spacings=rs, fallback=(), max_condition=np.inf)
                    for it in range(res.sizes["time"]):
                        for wall in ("bottom", "top"):
                            sel = res["body"].values[it] == wall
                            exact = analytic.wall_shear_rate(case, wall, float(res["time"].values[it]))
                            err = res["shear_rate"].values[it][sel] / exact - 1
                            rows += list(zip(err, res["condition"].values[it][sel]))
        err, cond = np.array(rows).T
        bad = np.abs(err) > 0.5
        print(f"   {len(err)} fits; regular (condition <= 500): {int((cond <= 500).sum())}, largest condition "
              f"{cond[cond <= 500].max():.1f}; smallest condition above 500: {cond[cond > 500].min():.0f}; "
              f"more than 50 % off: {int(bad.sum())}, smallest condition among them "
              f"{cond[bad].min() if bad.any() else float('nan'):.0f}")
        print("   (profile.MAX_CONDITION = 500 lies in the gap)")
        print("\n== 4b. wall-mean error against the start-up solution, both walls (t = 0.5 and 1 s) ==")
        print(f"   {'run':24s} {'t':>4} {'quadratic':>10} {'compatible':>10} {'compat. p-field':>15}")
        for (r, a, sch), folder in runs.items():
            ds = mpsshear.open_series(str(folder)).isel(time=[2, 4])
            case = json.loads(ds.attrs["case"])
            cells = {}
            for name, kw in (("quadratic", {"method": "quadratic"}), ("compatible", {"method": "compatible"}),
                             ("field", {"method": "compatible", "pressure_gradient": "field"})):
                res = mpsshear.wall_shear(ds, **kw)
                for it in range(2):
                    e = np.concatenate([res["shear_rate"].values[it][res["body"].values[it] == w]
                                        / analytic.wall_shear_rate(case, w, float(res["time"].values[it])) - 1
                                        for w in ("bottom", "top")])
                    cells.setdefault(it, []).append(100 * e.mean())
            for it, (q, c, f) in cells.items():
                print(f"   res {r:3d} a {a:4.1f} {sch:8s} {(0.5, 1.0)[it]:4.1f} {q:+9.2f}% {c:+9.2f}% {f:+14.2f}%")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes only (about 20 s)")
    parser.add_argument("--sections", default="1,1b,2,3,4", help="comma-separated sections to run (default all)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    sections = set(args.sections.split(","))
    if "1" in sections:
        speed(args.quick)
    if "1b" in sections:
        compatible_cost(args.quick)
    if "2" in sections:
        error_vs_cost(args.quick)
    if "3" in sections:
        defaults(args.quick)
    if "4" in sections:
        solver_matrix(args.quick)
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
