"""Speed of the wall-shear estimators on a body (issue 18, "Speed"): a 3D sphere and a 2D strip.

Side by side in one run, on each scene: (a) a bare cKDTree build over the fluid plus one
fixed-radius ball query of the wall points at the default method's radius, (a1) the same at the
default's one search reach, (b) ``wall_shear(method="quadratic")``, (c) the default method, (c1) the
default on the snapshot without its pressure field; printed as CPU ratios.
Then (c) on the sphere is profiled (cProfile, the top 15 by cumulative time) and run again on the
same sphere in a larger box (the same near-wall fluid, 2.5x the far fluid): the functions whose
own time grows with the far fluid are those that scan the whole snapshot rather than the fluid
near the walls. The profile and that list go to ``docs/benchmarks/bench_bodies_profile.txt``.

Scenes:

- sphere: a/l0 = 20, the fluid a cubic lattice (59 points a side, the sphere at its centre) kept at
  r >= a + l0 and jittered by +-0.15 l0 (uniform per axis), the wall row on the sphere (a
  Fibonacci lattice of 4 pi a^2 / l0^2 points) and 2 dummy rows inside at a - l0, a - 2 l0; Stokes
  flow past the sphere at rest (velocity and pressure), no surface declared, and the same declared as
  a sphere: about 181k particles, 5k wall points.
- strip: the steady Poiseuille strip of ``bench_estimators.py`` section 1 (resolution 20, 5e4
  columns: 9.5e5 fluid, 1e5 wall points), the README's "1.64x a bare cKDTree" figure.

Latest, 2026-12-25 on main after the speed work of issue 18 (two rounds of three helpers: the fits, the
scene build, the search and samples), the sphere rows of ``timed`` (CPU, best of 5 interleaved calls, two
runs, load average 0.6 on 2 cores):

    scene                      (a) s   (a1) s  (b) s   (c) s   (c1) s   a1/a  b/a   c/a   c1/a  c/a1
    sphere a/l0 = 20, 3D       0.088   0.119   0.379   0.353   0.261    1.35  4.29  4.00  2.96  2.96
                               0.090   0.122   0.377   0.355   0.270    1.35  4.18  3.93  2.99  2.92
    sphere, declared           0.086   0.116   0.341   0.324   0.228    1.34  3.96  3.77  2.65  2.80
                               0.090   0.118   0.350   0.332   0.259    1.31  3.88  3.68  2.86  2.81

(a) the bare search at the shear fit's radius (3.6 spacings), (a1) at the default's one search reach (4.6
spacings: the cubic pressure fit needs four wall-normal layers, docs/bodies.md "One pressure fit"), (c1) the
default on the snapshot without its pressure field. At the start of that work: c/a 7.3-8.6x undeclared,
6.4-7.0x declared; the issue's figure 14.9x. The default is within 3x
of the neighbour query it needs (c/a1), not of the narrower one (c/a). Every result equal to round-off
(wall shear stress within 1e-12, wall pressure within 1e-11 of its maximum, statuses equal on 7 scenes:
``benchmarks/sphere_speed.py --save DIR`` before, ``--compare DIR`` after). The dated records of each step,
what was tried and left out: docs/benchmarks/bodies_speed_history.md.
The full run that day (``--repeat 3``): the sphere 4.13x / 3.72x (c/a), 3.01x / 2.72x (c/a1); the strip
(no pressure field) default 2.63x, ``quadratic`` 2.10x; against the box the default 0.34 / 0.39 / 0.48 s at
1.8e5 / 6.8e5 / 1.6e6 particles, the bare search 0.09 / 0.27 / 0.64 s (``box_growth`` alone, again: 0.37 /
0.35 / 0.46 s against 0.10 / 0.25 / 0.59 s; the start-of-day code 0.81 / 0.87 / 0.93 s).

Asserts nothing; times are the best of ``--repeat`` calls (the machine is shared), the ratios are
what to compare. Run: ``.venv/bin/python benchmarks/bench_bodies.py [--quick]`` (``--quick``: a/l0
= 10 and a 5e3-column strip).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import mpsshear
from mpsshear import estimators, synthetic
from mpsshear.estimators import resolution, wall_pressure
from mpsshear.estimators.status import FAILED, FLAGS
from mpsshear.datamodel import DUMMY, FLUID, WALL, case_of, snapshot_dataset
from timing import best_of  # benchmarks/timing.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
PROFILE = ROOT / "docs" / "benchmarks" / "bench_bodies_profile.txt"
GLYCERIN = synthetic.GLYCERIN


def cpu_of(fn, repeat):
    """Smallest process CPU time [s] of ``repeat`` calls of ``fn`` (steadier than the wall clock on a
    machine with more runnable processes than cores)."""
    return best_of(fn, repeat, clock=time.process_time)[0]


# ----------------------------------------------------------------------------------------------
# Scenes


def fibonacci_sphere(radius: float, spacing: float) -> np.ndarray:
    """About 4 pi radius^2 / spacing^2 points (n, 3) [m] spread evenly on a sphere about the origin."""
    n = max(int(round(4 * np.pi * radius**2 / spacing**2)), 1)
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    rho = np.sqrt(1 - z**2)
    return radius * np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def stokes_sphere(x: np.ndarray, radius: float, speed: float, viscosity: float) -> tuple[np.ndarray, np.ndarray]:
    """Stokes flow past a sphere of ``radius`` [m] at rest at the origin, uniform stream ``speed``
    [m/s] along x far away: velocity (n, 3) [m/s] and pressure (n,) [Pa] at ``x`` (n, 3) [m]."""
    r = np.linalg.norm(x, axis=1)[:, None]
    e = x / r
    u_inf = np.array([speed, 0.0, 0.0])
    ue = (e @ u_inf)[:, None]
    a = radius
    u = u_inf - 0.75 * a / r * (u_inf + ue * e) - 0.25 * a**3 / r**3 * (u_inf - 3 * ue * e)
    p = -1.5 * viscosity * a * (x @ u_inf) / r[:, 0] ** 3
    return u, p


def sphere_scene(a_over_l0: float = 20, *, half_width: int = 29, jitter: float = 0.15, spacing: float = 1e-3,
                 speed: float = 1e-3, seed: int = 0):
    """The sphere scene of the module docstring: a snapshot Dataset (fluid, wall, dummy; velocity and
    pressure) with its case (one undeclared wall ``sphere``). ``half_width``: the fluid lattice spans
    -half_width..half_width spacings along each axis."""
    rng = np.random.default_rng(seed)
    a = a_over_l0 * spacing
    g = np.arange(-half_width, half_width + 1) * spacing
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    fluid = lattice[np.linalg.norm(lattice, axis=1) >= a + spacing - 1e-12]
    fluid = fluid + rng.uniform(-jitter, jitter, fluid.shape) * spacing
    rows = [fibonacci_sphere(a - k * spacing, spacing) for k in range(3)]
    position = np.concatenate([fluid, *rows])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(rows[0]), WALL),
                           np.full(len(rows[1]) + len(rows[2]), DUMMY)]).astype(np.int8)
    u, p = stokes_sphere(fluid, a, speed, GLYCERIN["viscosity"])
    velocity = np.zeros_like(position)
    pressure = np.zeros(len(position))
    velocity[: len(fluid)], pressure[: len(fluid)] = u, p
    case = {"schema": "mpsshear-case/1", "dimension": 3, "fluid": dict(GLYCERIN), "spacing": spacing,
            "periodic": {}, "kinds": None, "walls": [{"name": "sphere", "surface": None, "motion": None}],
            "reference": None}
    attrs = {"source_format": "synthetic", "solver": "mpsshear-synthetic", "time_source": "file", "skipped": [],
             "files": [], "wall_surface_offset_spacings": 0.0}
    return snapshot_dataset(position, velocity, kind, 0.0, arrays={"pressure": pressure}, attrs=attrs, case=case)


def declared_sphere(ds):
    """``ds`` (a :func:`sphere_scene`) with its wall declared: ``{"sphere": {"center": 0, "radius": a}}``, a
    the radius of the wall row (the surface the particles stand on)."""
    case = dict(case_of(ds))
    wall = ds["position"].values[0][ds["kind"].values[0] == WALL]
    radius = float(np.median(np.linalg.norm(wall, axis=1)))
    case["walls"] = [{"name": "sphere", "surface": {"sphere": {"center": [0.0, 0.0, 0.0], "radius": radius}},
                      "motion": None}]
    out = ds.copy()
    out.attrs["case"] = json.dumps(case)
    return out


def strip_scene(columns: int):
    """The steady Poiseuille strip of bench_estimators.py section 1 (resolution 20, ``columns`` l0 long)."""
    return synthetic.poiseuille_channel(20, strip_length=columns * 0.2 / 20)


# ----------------------------------------------------------------------------------------------
# (a) the bare search


def bare_inputs(ds, points: np.ndarray):
    """(a)'s inputs: the fluid positions, ``points`` and the tree's ``boxsize``; with periodic axes
    (the strip) the tree is periodic in them as in bench_estimators.py (positions shifted into the box)."""
    pos = ds["position"].values[0]
    fluid = pos[ds["kind"].values[0] == FLUID]
    periodic = case_of(ds).get("periodic") or {}
    boxsize = None
    if periodic:
        shift, boxsize = np.zeros(pos.shape[1]), np.zeros(pos.shape[1])
        for k, axis in enumerate("xyz"[: pos.shape[1]]):
            if axis in periodic:
                start, end = periodic[axis]
                shift[k], boxsize[k] = -start, end - start
            else:  # not periodic: shifted to positive coordinates, in a box far larger than the scene
                shift[k], boxsize[k] = 1.0 - min(fluid[:, k].min(), points[:, k].min()), 1e6
        fluid, points = np.mod(fluid + shift, boxsize), np.mod(points + shift, boxsize)

    return fluid, points, boxsize


def bare_search(fluid: np.ndarray, points: np.ndarray, boxsize, radius: float):
    """(a): a cKDTree build over ``fluid`` plus a ball query of ``points`` at ``radius`` [m]."""
    return cKDTree(fluid, boxsize=boxsize).query_ball_point(points, radius, return_sorted=False)


# ----------------------------------------------------------------------------------------------
# Runs


def search_reach(ds, radius: float) -> float:
    """The radius [m] of the default's one neighbour search per scene (``wall_shear``'s ``gather_reach``):
    the largest of the shear fit's ``radius``, the resolution indicator's and the wall pressure's reach."""
    spacing = float(case_of(ds)["spacing"])
    dim = int(ds.sizes["axis"])
    reach = max(radius, resolution.RADIUS * spacing)
    return max(reach, wall_pressure.largest_reach(dim, radius, spacing)) if "pressure" in ds else reach


def timed(ds, repeat: int) -> dict:
    """(a), (a1) (the bare search at the default's search reach), (b), (c) and (c1) (the default on the
    snapshot without its pressure field: no wall pressure, no balance) on ``ds``, wall clock and CPU,
    interleaved per repeat so that a change of load hits them alike; the best of ``repeat``."""
    default = estimators.DEFAULT_METHOD
    bare_ds = ds.drop_vars("pressure") if "pressure" in ds else ds
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # the default as a user calls it (no method: a balance term unknown is said once per wall, status ok);
        # method="compatible" by name would flag every such point balance_unknown
        results = {"quadratic": mpsshear.wall_shear(ds, method="quadratic"), default: mpsshear.wall_shear(ds)}  # warm
        mpsshear.wall_shear(bare_ds)
        res = results[default]
        radius = float(res.attrs["radius"])
        reach = search_reach(ds, radius)
        fluid, points, boxsize = bare_inputs(ds, res["position"].values[0])
        calls = {"quadratic": lambda: mpsshear.wall_shear(ds, method="quadratic"),
                 default: lambda: mpsshear.wall_shear(ds),
                 "no_pressure": lambda: mpsshear.wall_shear(bare_ds),
                 "bare": lambda: bare_search(fluid, points, boxsize, radius),
                 "bare_reach": lambda: bare_search(fluid, points, boxsize, reach)}
        wall = {k: np.inf for k in calls}
        cpu = dict(wall)
        for _ in range(repeat):
            for key, call in calls.items():
                wall[key] = min(wall[key], best_of(call, 1)[0])
                cpu[key] = min(cpu[key], cpu_of(call, 1))
    status = res["status"].values[0]
    return {"wall": wall, "cpu": cpu, "default": default, "walls": int(res.sizes["wall"]), "radius": radius,
            "reach": reach, "particles": int(ds.sizes["particle"]), "fluid": int((ds["kind"].values[0] == FLUID).sum()),
            "ok": float(np.mean(status == 0)), "trusted": float(np.mean(status < FAILED)),
            "flags": {name: int(np.sum(status == code)) for name, code in FLAGS.items() if np.any(status == code)},
            "radius_q": float(results["quadratic"].attrs["radius"])}


def report(name: str, row: dict) -> str:
    d = row["default"]
    t = row["cpu"]
    return (f"{name:<28s} {row['particles']:>9,d} {row['walls']:>7,d} | {t['bare']:>7.3f} {t['bare_reach']:>7.3f} "
            f"{t['quadratic']:>7.3f} {t[d]:>7.3f} {t['no_pressure']:>7.3f} | {t['bare_reach'] / t['bare']:>5.2f} "
            f"{t['quadratic'] / t['bare']:>5.2f} {t[d] / t['bare']:>5.2f} {t['no_pressure'] / t['bare']:>5.2f} "
            f"{t[d] / t['bare_reach']:>5.2f} | wall clock c/a {row['wall'][d] / row['wall']['bare']:>5.2f}")


def profile_default(ds, top: int = 15, runs: int = 2) -> tuple[str, dict]:
    """cProfile (CPU time) of the default method on ``ds``: the text of the top ``top`` by cumulative
    time of the first of ``runs`` calls, and per function the smallest cumulative time over them."""
    texts, own = [], {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mpsshear.wall_shear(ds)  # warm: imports and caches out of the profile
        for _ in range(runs):
            prof = cProfile.Profile(time.process_time)
            prof.enable()
            mpsshear.wall_shear(ds)
            prof.disable()
            text = io.StringIO()
            stats = pstats.Stats(prof, stream=text)
            stats.sort_stats("cumulative").print_stats(top)
            texts.append(text.getvalue())
            for key, (t, calls) in own_times(stats).items():
                own[key] = (min(t, own.get(key, (np.inf, 0))[0]), calls)
    return texts[0], own


def own_times(stats: pstats.Stats) -> dict:
    """Per function ``file:line(name)``: (cumulative time [s], calls)."""
    out = {}
    for (path, line, name), (_, calls, _, cumtime, _) in stats.stats.items():
        out[f"{Path(path).name}:{line}({name})"] = (cumtime, calls)
    return out


def growth(a: dict, b: dict, n_small: int, n_large: int, top: int = 25) -> list[str]:
    """The functions whose cumulative time (:func:`profile_default`) grows most from the small box
    ``a`` to the large ``b`` (the same near-wall fluid; the whole snapshot ``n_small`` -> ``n_large``
    particles), with their growth ratio (the callers of a growing function grow with it)."""
    rows = []
    for key, (t_large, calls) in b.items():
        t_small = a.get(key, (0.0, 0))[0]
        if t_large - t_small > 0.01:
            rows.append((t_large - t_small, key, t_small, t_large, calls))
    rows.sort(reverse=True)
    out = [f"growth of cumulative CPU time (the smaller of two profiled calls), whole snapshot {n_small:,d} -> {n_large:,d} particles ({n_large / n_small:.2f}x), "
           "the same near-wall fluid; a ratio near the particles' grows with the whole snapshot:",
           f"{'added s':>8} {'small s':>8} {'large s':>8} {'ratio':>6} {'calls':>6}  function"]
    for added, key, t_small, t_large, calls in rows[:top]:
        ratio = t_large / t_small if t_small > 0 else float("inf")
        out.append(f"{added:8.3f} {t_small:8.3f} {t_large:8.3f} {ratio:6.2f} {calls:6d}  {key}")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a/l0 = 10 and a 5e3-column strip")
    parser.add_argument("--repeat", type=int, default=3, help="calls per timing, the best kept (default 3)")
    parser.add_argument("--profile-only", action="store_true", help="skip the timing table: the profile only")
    parser.add_argument("--profile", type=Path, default=PROFILE, help=f"the profile's text file (default {PROFILE})")
    args = parser.parse_args(argv)
    a_l0, half, columns = (10, 15, 5000) if args.quick else (20, 29, 50000)
    t0 = time.perf_counter()
    sphere = sphere_scene(a_l0, half_width=half)
    strip = strip_scene(columns)
    print(f"scenes built in {time.perf_counter() - t0:.1f} s; default method {estimators.DEFAULT_METHOD!r}")
    print(f"CPU [s], the best of {args.repeat} interleaved calls each; ratios of CPU")
    print(f"{'scene':<28s} {'particles':>9s} {'walls':>7s} | {'(a)':>7s} {'(a1)':>7s} {'(b)':>7s} {'(c)':>7s} {'(c1)':>7s} | "
          f"{'a1/a':>5s} {'b/a':>5s} {'c/a':>5s} {'c1/a':>5s} {'c/a1':>5s} |")
    rows = {}
    scenes = ((f"sphere a/l0 = {a_l0:g}, 3D", sphere), (f"sphere a/l0 = {a_l0:g}, declared", declared_sphere(sphere)),
              (f"strip res 20, {columns} l0, 2D", strip))
    for name, ds in () if args.profile_only else scenes:
        rows[name] = timed(ds, args.repeat)
        print(report(name, rows[name]), flush=True)
    print("(a) cKDTree build over the fluid + ball query of the wall points at the default's radius; (a1) the same at "
          "the default's search reach (its one search per scene: the cubic pressure fit's and the resolution indicator's "
          "4.6 spacings in 3D); (b) wall_shear(method='quadratic'); (c) the default; (c1) the default on the snapshot "
          "without its pressure field (no wall pressure, no momentum balance)")
    for name, row in rows.items():
        print(f"  {name}: radius {row['radius']:.4g} m, search reach {row['reach']:.4g} m (quadratic {row['radius_q']:.4g} m); "
              f"{100 * row['ok']:.1f} % of "
              f"the default's wall points ok, {100 * row['trusted']:.1f} % trusted; statuses {row['flags']}")

    if not args.profile_only:
        print(*box_growth(a_l0, half, args.repeat), sep="\n")
    text, small = profile_default(sphere)
    big = sphere_scene(a_l0, half_width=int(round(half * 1.5)))  # 3.3x the lattice volume, the same sphere
    _, large = profile_default(big)
    t_small = cpu_of(lambda: _quiet_default(sphere), args.repeat)
    t_large = cpu_of(lambda: _quiet_default(big), args.repeat)
    n_small, n_large = int(sphere.sizes["particle"]), int(big.sizes["particle"])
    growth_lines = growth(small, large, n_small, n_large)
    lines = [f"bench_bodies.py{' --quick' if args.quick else ''}: cProfile (CPU time) of the default method "
             f"({estimators.DEFAULT_METHOD}) on the sphere a/l0 = {a_l0:g} ({n_small:,d} particles), "
             "top 15 by cumulative time", "", text.rstrip(), "",
             f"the same sphere in a larger box ({n_large:,d} particles, {n_large / n_small:.2f}x; the near-wall fluid "
             f"the same): the default takes {t_large:.3f} s of CPU against {t_small:.3f} s ({t_large / t_small:.2f}x)", "",
             *growth_lines]
    args.profile.parent.mkdir(parents=True, exist_ok=True)
    args.profile.write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-(len(growth_lines) + 2):]))
    print(f"profile: {args.profile}")
    return 0


def box_growth(a_l0: float, half: int, repeat: int, factors=(1.0, 1.5, 2.0)) -> list[str]:
    """CPU time of the default and of quadratic on the undeclared sphere in boxes ``factors`` x wider (the
    same sphere, the same near-wall fluid; the whole snapshot grows as factor^3), beside (a) over the
    whole fluid: the lines of a table."""
    lines = ["the same sphere in larger boxes (the near-wall fluid fixed): CPU [s], best of "
             f"{repeat}; a bare search over the whole fluid grows with the box, the estimators should not",
             f"{'box':>5} {'particles':>10} {'(a) s':>8} {'(b) s':>8} {'(c) s':>8} {'(b)/(b)1':>9} {'(c)/(c)1':>9}"]
    first = None
    for f in factors:
        ds = sphere_scene(a_l0, half_width=int(round(half * f)))
        radius = float(_quiet_default(ds).attrs["radius"])
        fluid, points, boxsize = bare_inputs(ds, ds["position"].values[0][ds["kind"].values[0] == WALL])
        t = {"bare": cpu_of(lambda: bare_search(fluid, points, boxsize, radius), repeat),
             "quadratic": cpu_of(lambda: _quiet_default(ds, "quadratic"), repeat),
             "default": cpu_of(lambda: _quiet_default(ds), repeat)}
        first = first or t
        lines.append(f"{f:5.2f} {int(ds.sizes['particle']):>10,d} {t['bare']:8.3f} {t['quadratic']:8.3f} "
                     f"{t['default']:8.3f} {t['quadratic'] / first['quadratic']:9.2f} {t['default'] / first['default']:9.2f}")
    return lines


def _quiet_default(ds, method=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mpsshear.wall_shear(ds, method=method) if method else mpsshear.wall_shear(ds)


if __name__ == "__main__":
    raise SystemExit(main())
