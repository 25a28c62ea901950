"""Issue 20: the reference solver's cylinder_array and mpsshear's default estimator on its snapshots,
against the finite-element reference of the same (built) cell.

Per resolution a/l0: the solver's CPU time, its superficial velocity (fluid fraction times the mean
fluid u_x, averaged over the snapshots of the last third of the run) against the FEM's; from
``mpsshear analyze`` on the last snapshot: the viscous force (``drag_force``) against the FEM's
viscous force, and the L2 error of tau_w(theta) relative to the FEM's largest |tau_w|.

Run: ``.venv/bin/python benchmarks/measure_cylinder_array_solver.py [a/l0 ...] [--t-end T] [--param K=V ...]``
(default 5 10, the scene's default end time; outputs under ``$TMPDIR/mpsshear-cyl``).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import reference_solver  # noqa: E402
from mpsshear import analyze  # noqa: E402
from mpsshear.io import list_snapshots, read_snapshot  # noqa: E402
from mpsshear.references.cylinder_array import reference  # noqa: E402

FEM_MESH = (128, 32)


def superficial(run: Path, fraction: float) -> float:
    snaps = list_snapshots(run)
    speeds = []
    for snap in snaps[len(snaps) * 2 // 3:]:
        ds = read_snapshot(snap)
        fluid = ds["kind"].values == 0
        speeds.append(fraction * float(np.mean(ds["velocity"].values[fluid, 0])))
    return float(np.mean(speeds))


def tau_error(result, ref, centre) -> tuple[float, float]:
    """(L2 error of tau_w along e_theta / max |tau_w|, FEM) at the last snapshot, and the viscous drag."""
    x = result["position"].values[-1]
    tau = result["wall_shear_stress"].values[-1]
    tangent = result["tangent"].values[-1]
    ok = np.isfinite(tau)
    th = np.arctan2(x[:, 1] - centre[1], x[:, 0] - centre[0])
    e_theta = np.stack([-np.sin(th), np.cos(th)], axis=1)
    along = tau * np.sign(np.sum(tangent * e_theta, axis=1))  # mpsshear's tangent is (n_y, -n_x) = -e_theta
    err = math.sqrt(float(np.mean((along[ok] - ref.tau_w_at(th[ok])) ** 2))) / float(np.abs(ref.tau_w).max())
    return err, float(result["drag_force"].values[-1, 0, 0])


def main(argv: list[str]) -> None:
    t_end, params, resolutions = None, {}, []
    it = iter(argv)
    for arg in it:
        if arg == "--t-end":
            t_end = float(next(it))
        elif arg == "--param":
            k, v = next(it).split("=", 1)
            params[k] = float(v) if v.replace(".", "", 1).replace("e-", "", 1).isdigit() else v
        else:
            resolutions.append(float(arg))
    base = Path(tempfile.gettempdir()) / "mpsshear-cyl"
    print(f"{'a/l0':>5} {'particles':>9} {'solver cpu s':>12} {'U solver':>11} {'U FEM':>11} {'U err':>7} "
          f"{'F_v mpsshear':>12} {'F_v FEM':>10} {'F_v err':>7} {'F_p FEM':>10} {'tau L2/max':>10}")
    for res in resolutions or [5.0, 10.0]:
        run = base / f"run_{res:g}"
        t0 = time.process_time()
        reference_solver.run_scene("cylinder_array", resolution=res, params=dict(params), t_end=t_end,
                                   out_dir=run, progress=False)
        cpu = time.process_time() - t0
        case = json.loads((run / "case.json").read_text())
        cyl = case["walls"][0]["surface"]["cylinder"]
        L, H = case["periodic"]["x"][1], case["periodic"]["y"][1]
        ref = reference(radius=cyl["radius"], length=L, height=H, accel=case["body_force"][0],
                        density=case["fluid"]["density"], viscosity=case["fluid"]["viscosity"],
                        inertia=ref_inertia(params), n_theta=FEM_MESH[0], n_radial=FEM_MESH[1])
        U = superficial(run, 1 - math.pi * cyl["radius"] ** 2 / (L * H))
        result = analyze(run, out=base / f"analysis_{res:g}")
        err, drag = tau_error(result, ref, cyl["center"])
        n = int(read_snapshot(list_snapshots(run)[0]).sizes["particle"])
        print(f"{res:5g} {n:9d} {cpu:12.1f} {U:11.5g} {ref.superficial_velocity:11.5g} {U / ref.superficial_velocity - 1:7.2%} "
              f"{drag:12.5g} {ref.force_viscous[0]:10.5g} {drag / ref.force_viscous[0] - 1:7.2%} {ref.force_pressure[0]:10.5g} {err:10.3f}")


def ref_inertia(params: dict) -> bool:
    """Navier-Stokes where the asked Reynolds number is above Stokes (0.1)."""
    return float(params.get("reynolds", 0.1)) > 0.1


if __name__ == "__main__":
    main(sys.argv[1:])
