"""Issue 18 speed check, quick (.venv/bin/python benchmarks/sphere_speed.py [--profile u|d] [--save DIR] [--compare DIR]).

Prints CPU (process_time, best of --repeat) of the default wall_shear on the a/l0 = 20 sphere of
benchmarks/bench_bodies.py (undeclared and declared) beside the bare cKDTree build + ball query, and the ratios.
--save DIR writes the results (.npz) of 7 scenes; --compare DIR checks the current code's results
against them (max abs difference of wall_shear_stress / wall_pressure relative to the field's max, status
equality)."""
import sys, time, warnings, cProfile, pstats, argparse, os
sys.path.insert(0, "benchmarks")
import numpy as np
import bench_bodies as bb
import mpsshear
from mpsshear import synthetic_bodies as sb
warnings.simplefilter("ignore")
ap = argparse.ArgumentParser()
ap.add_argument("--profile", choices=["u", "d"])
ap.add_argument("--repeat", type=int, default=3)
ap.add_argument("--save"); ap.add_argument("--compare")
ap.add_argument("--no-time", action="store_true")
a = ap.parse_args()
ds = bb.sphere_scene(20, half_width=29)
dec = bb.declared_sphere(ds)
def best(f, n):
    t = 1e9
    for _ in range(n):
        t0 = time.process_time(); f(); t = min(t, time.process_time() - t0)
    return t
if not a.no_time:
    for name, d in (("undeclared", ds), ("declared", dec)):
        res = mpsshear.wall_shear(d)
        radius = float(res.attrs["radius"])
        fluid, pts, box = bb.bare_inputs(d, res["position"].values[0])
        tb = tc = 1e9
        for _ in range(a.repeat):  # interleaved
            tb = min(tb, best(lambda: bb.bare_search(fluid, pts, box, radius), 1))
            tc = min(tc, best(lambda: mpsshear.wall_shear(d), 1))
        print(f"{name:10s} bare {tb:.3f} s  default {tc:.3f} s  ratio {tc/tb:.2f}", flush=True)
if a.profile:
    d = ds if a.profile == "u" else dec
    prof = cProfile.Profile(time.process_time); prof.enable(); mpsshear.wall_shear(d); prof.disable()
    pstats.Stats(prof).sort_stats("cumulative").print_stats(50)
scenes = {"sphere20u": lambda: ds, "sphere20d": lambda: dec,
          "sphere10d": lambda: sb.sphere_in_stream(10, seed=0),
          "sphere10u": lambda: sb.sphere_in_stream(10, seed=0, declare_surface=False),
          "sph10u": lambda: sb.sphere_in_stream(10, seed=0, wall_style="sph", declare_surface=False),
          "strain20": lambda: sb.cylinder_in_strain(20, seed=0),
          "strain20u": lambda: sb.cylinder_in_strain(20, seed=0, declare_surface=False)}
for key in ("save", "compare"):
    if getattr(a, key):
        os.makedirs(getattr(a, key), exist_ok=True)
        for name, make in scenes.items():
            try:
                res = mpsshear.wall_shear(make())
            except TypeError:
                continue
            path = os.path.join(getattr(a, key), name + ".npz")
            arrs = {v: res[v].values for v in ("wall_shear_stress", "wall_pressure", "status", "pressure_status") if v in res}
            if key == "save":
                np.savez(path, **arrs); print("saved", path)
            else:
                ref = np.load(path)
                line = [name]
                for v in ("wall_shear_stress", "wall_pressure"):
                    x, y = arrs[v], ref[v]
                    if x.shape != y.shape:
                        line.append(f"{v} SHAPE {x.shape} vs {y.shape}"); continue
                    scale = np.nanmax(np.abs(y))
                    diff = np.nanmax(np.abs(x - y)) / scale if np.isfinite(x).any() else np.nan
                    line.append(f"{v} maxdiff/max {diff:.2e} nan-same {np.array_equal(np.isnan(x), np.isnan(y))}")
                for v in ("status", "pressure_status"):
                    line.append(f"{v} equal {np.array_equal(arrs[v], ref[v])} ({int(np.sum(arrs[v] != ref[v]))} differ)")
                print(" | ".join(line))
