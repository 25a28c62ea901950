"""Issue 20: the reference solver's cylinder_array and mpsshear's default estimator on its snapshots,
against the finite-element reference of the same (built) cell.

Per resolution a/l0 and Reynolds number: the solver's CPU time and its superficial velocity (fluid
fraction times the mean fluid u_x, averaged over the snapshots of the last third of the run)
against the FEM's; from ``mpsshear analyze`` (the pipeline a user runs), averaged over the snapshots of the last third: the
viscous, pressure and total force against the FEM's, the total against the exact balance
rho g (L^2 - pi a^2), C_D = F_x / (rho U^2 a) (U the solver's own superficial velocity; the FEM's
for the FEM) against the FEM's, the L2 error of tau_w(theta) and of C_p(theta) (each with its
circumferential mean removed; closed bodies carry no pressure level) relative to the FEM's largest
value, and the analysis time per snapshot.

Diagnosis (``--diagnose``, default on): the FEM's velocity and zero-mean pressure sampled at the
last snapshot's particle positions (wall and dummy particles: the pressure at their projection onto
the circle; velocity 0), then the default estimator on that snapshot: its own error on the
solver's real layout ("exact field" rows). And the solver's near-wall velocity error: the RMS of
|u_solver - u_FEM| over the fluid particles within 2 spacings of the cylinder, over the RMS |u_FEM|
there.

Run: ``.venv/bin/python benchmarks/measure_cylinder_array_solver.py [a/l0 ...] [--reynolds R ...]
[--t-end T] [--param K=V ...] [--figures DIR] [--no-diagnose]`` (default a/l0 5 10 at Re 0.1 and 10; outputs under
``$TMPDIR/mpsshear-cyl``).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import reference_solver  # noqa: E402
from mpsshear import analyze, drag, wall_shear  # noqa: E402
from mpsshear.io import list_snapshots, read_snapshot  # noqa: E402
from mpsshear.references.cylinder_array import reference, solve  # noqa: E402
from mpsshear.study.cylinder_array import superficial, surface_errors  # noqa: E402

FEM_MESH = (128, 32)


def cell_coordinates(x: np.ndarray, centre, L: float, H: float) -> np.ndarray:
    d = x[:, :2] - np.asarray(centre[:2])
    d[:, 0] = (d[:, 0] + L / 2) % L - L / 2
    d[:, 1] = (d[:, 1] + H / 2) % H - H / 2
    return d


def diagnose(run: Path, case: dict, fem_params: dict, spacing: float):
    """(exact-field surface errors, near-wall velocity error, sampled solution) on the last snapshot."""
    cyl = case["walls"][0]["surface"]["cylinder"]
    a, L, H = cyl["radius"], case["periodic"]["x"][1] - case["periodic"]["x"][0], case["periodic"]["y"][1] - case["periodic"]["y"][0]
    ds = read_snapshot(list_snapshots(run)[-1])
    x = ds["position"].values[0]
    fluid = ds["kind"].values[0] == 0
    d = cell_coordinates(x, cyl["center"], L, H)
    r = np.hypot(d[:, 0], d[:, 1])
    on = np.where((fluid & (r > a * (1 + 1e-6)))[:, None], d, d / np.maximum(r, 1e-300)[:, None] * a * (1 + 1e-6))
    sol = solve(**fem_params, probe=on)
    u_fem, p_fem = sol.probed["velocity"], sol.probed["pressure"]
    near = fluid & (r - a < 2 * spacing)
    u_sol = ds["velocity"].values[0, :, :2]
    near_err = math.sqrt(float(np.mean(np.sum((u_sol[near] - u_fem[near]) ** 2, axis=1))) /
                         float(np.mean(np.sum(u_fem[near] ** 2, axis=1))))
    vel = np.zeros_like(ds["velocity"].values)
    vel[0, fluid, :2] = u_fem[fluid]
    exact = ds.copy()
    exact["velocity"] = (ds["velocity"].dims, vel)
    exact["pressure"] = (ds["pressure"].dims, p_fem[None, :])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = wall_shear(exact, case=case)
        from mpsshear.analysis.combine import merge_totals
        res = merge_totals(res.expand_dims("time") if "time" not in res.dims else res, drag(res, case))
    return res, near_err, int(near.sum())


def main(argv: list[str]) -> None:
    t_end, params, resolutions, reynolds, diag = None, {}, [], [], True
    it = iter(argv)
    for arg in it:
        if arg == "--t-end":
            t_end = float(next(it))
        elif arg == "--reynolds":
            reynolds.append(float(next(it)))
        elif arg == "--figures":
            global FIGURES
            FIGURES = Path(next(it))
        elif arg == "--no-diagnose":
            diag = False
        elif arg == "--param":
            k, v = next(it).split("=", 1)
            params[k] = float(v) if v.replace(".", "", 1).replace("e-", "", 1).isdigit() else v
        else:
            resolutions.append(float(arg))
    base = Path(tempfile.gettempdir()) / "mpsshear-cyl"
    rows = []
    for re_ in reynolds or [0.1, 10.0]:
        for res in resolutions or [5.0, 10.0]:
            rows.append(one(base, res, re_, dict(params), t_end, diag))
            print_table(rows)
    print_table(rows, markdown=True)


def one(base: Path, res: float, re_: float, params: dict, t_end, diag: bool) -> dict:
    params["reynolds"] = re_
    run = base / f"run_{res:g}_re{re_:g}"
    t0 = time.process_time()
    reference_solver.run_scene("cylinder_array", resolution=res, params=dict(params), t_end=t_end,
                               out_dir=run, progress=False, force=True)
    cpu = time.process_time() - t0
    case = json.loads((run / "case.json").read_text())
    cyl = case["walls"][0]["surface"]["cylinder"]
    L, H = case["periodic"]["x"][1] - case["periodic"]["x"][0], case["periodic"]["y"][1] - case["periodic"]["y"][0]
    rho = case["fluid"]["density"]
    fem_params = dict(radius=cyl["radius"], length=L, height=H, accel=case["body_force"][0], density=rho,
                      viscosity=case["fluid"]["viscosity"], inertia=re_ > 0.1,
                      n_theta=FEM_MESH[0], n_radial=FEM_MESH[1])
    ref = reference(**fem_params)
    U = superficial([read_snapshot(s) for s in list_snapshots(run)], 1 - math.pi * cyl["radius"] ** 2 / (L * H))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = analyze(run, out=base / f"analysis_{res:g}_re{re_:g}", figures=False, quiet=True)
    e = surface_errors(result, ref, cyl["center"])
    a = cyl["radius"]
    cd_fem = ref.force_total[0] / (rho * ref.superficial_velocity ** 2 * a)
    row = {"a/l0": res, "Re": ref.reynolds, "n": int(read_snapshot(list_snapshots(run)[0]).sizes["particle"]), "cpu": cpu,
           "U": U / ref.superficial_velocity - 1, "Fv": e["Fv"] / ref.force_viscous[0] - 1,
           "Fp": e["Fp"] / ref.force_pressure[0] - 1, "Ft": e["Ft"] / ref.force_total[0] - 1,
           "Fbal": e["Ft"] / ref.balance - 1, "CD": e["Ft"] / (rho * U ** 2 * a) / cd_fem - 1, "CD_fem": cd_fem,
           "tau": e["tau"], "cp": e["cp"], "noise": f"{e['noise']}/{e['n']}",
           "per_snap": result.attrs["analysis_seconds"] / result.sizes["time"],
           "fem": (ref.superficial_velocity, ref.force_viscous[0], ref.force_pressure[0], ref.balance)}
    if diag:
        dres, near, n_near = diagnose(run, case, fem_params, float(case.get("spacing") or 2 * a / (2 * res)))
        d = surface_errors(dres, ref, cyl["center"])
        row["profiles"] = {"solver": e["profile"], "exact field": d["profile"]}
        row.update({"xFv": d["Fv"] / ref.force_viscous[0] - 1, "xFp": d["Fp"] / ref.force_pressure[0] - 1,
                    "xFbal": d["Ft"] / ref.balance - 1, "xtau": d["tau"], "xcp": d["cp"], "xnoise": f"{d['noise']}/{d['n']}",
                    "near": near, "n_near": n_near})
    row["ref"] = ref
    if FIGURES is not None:
        figure(row, FIGURES / f"cylinder_array_r{res:g}_re{re_:g}.png")
    return row


FIGURES = None  # --figures DIR: tau_w and C_p against theta per case


def figure(row: dict, path: Path) -> None:
    """tau_w(theta) and C_p(theta) (mean removed) of the solver run and of the exact field, with the FEM line."""
    from matplotlib.figure import Figure

    ref = row["ref"]
    q = 0.5 * ref.params["density"] * ref.superficial_velocity ** 2
    fig = Figure(figsize=(9, 3.4), layout="constrained")
    ax_t, ax_p = fig.subplots(1, 2)
    order = np.argsort(np.mod(ref.theta, 2 * np.pi))
    deg = np.degrees(np.mod(ref.theta, 2 * np.pi))[order]
    ax_t.plot(deg, ref.tau_w[order], "k-", lw=1, label="FEM")
    ax_p.plot(deg, ((ref.p_w - ref.p_w.mean()) / q)[order], "k-", lw=1, label="FEM")
    for (name, (th, tau, p)), mark in zip(row.get("profiles", {}).items(), ("o", "x")):
        d = np.degrees(np.mod(th, 2 * np.pi))
        ax_t.plot(d, tau, mark, ms=4, mfc="none", label=name)
        ok = np.isfinite(p)
        ax_p.plot(d[ok], (p[ok] - p[ok].mean()) / q, mark, ms=4, mfc="none", label=name)
    ax_t.set(xlabel="theta [deg]", ylabel="tau_w along e_theta [Pa]",
             title=f"a/l0 = {row['a/l0']:g}, Re = {row['Re']:.3g}")
    ax_p.set(xlabel="theta [deg]", ylabel="C_p - mean")
    ax_t.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


COLUMNS = [("a/l0", "{:g}"), ("Re", "{:.3g}"), ("n", "{:d}"), ("cpu", "{:.1f}"), ("U", "{:+.2%}"), ("Fv", "{:+.2%}"),
           ("Fp", "{:+.2%}"), ("Ft", "{:+.2%}"), ("Fbal", "{:+.2%}"), ("CD", "{:+.2%}"), ("tau", "{:.3f}"), ("cp", "{:.3f}"),
           ("noise", "{}"), ("per_snap", "{:.2f}"), ("near", "{:.3f}"), ("xFv", "{:+.2%}"), ("xFp", "{:+.2%}"),
           ("xFbal", "{:+.2%}"), ("xtau", "{:.3f}"), ("xcp", "{:.3f}"), ("xnoise", "{}")]


def print_table(rows: list[dict], markdown: bool = False) -> None:
    cells = [[fmt.format(r[k]) if k in r else "-" for k, fmt in COLUMNS] for r in rows]
    if markdown:
        print("| " + " | ".join(k for k, _ in COLUMNS) + " |")
        print("|" + "---|" * len(COLUMNS))
        for c in cells:
            print("| " + " | ".join(c) + " |")
        for r in rows:
            print(f"FEM a/l0={r['a/l0']:g} Re={r['Re']:.3g}: U={r['fem'][0]:.5g} F_v={r['fem'][1]:.5g} F_p={r['fem'][2]:.5g} "
                  f"balance={r['fem'][3]:.5g} C_D={r['CD_fem']:.5g}")
    else:
        print(" ".join(f"{k:>8}" for k, _ in COLUMNS))
        for c in cells:
            print(" ".join(f"{v:>8}" for v in c))
    sys.stdout.flush()


if __name__ == "__main__":
    main(sys.argv[1:])
