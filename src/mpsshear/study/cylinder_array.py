"""The study's cylinder-array rows (issue 20 item 3): the reference solver's ``cylinder_array`` and
every estimator on its snapshots, against the scikit-fem reference of the same built cell.

:func:`cylinder_cases` lists the runs (quick: a/l0 = 5 in Stokes flow; full: a/l0 = 5, 10, 20 at
Re 0.1 and 10); :func:`cylinder_table` runs each (solver once, then each method on the snapshots of
the last third) and gives one row per case and method; :func:`cylinder_markdown` the ``study.md``
section. The figures, as fractions (0.01 = 1 %), all over the snapshots of the last third (the
solver's pressure changes a lot from one snapshot to the next; the wall particles stay put):

- ``u_error``: the solver's superficial velocity (fluid fraction x mean fluid u_x) / the FEM's - 1;
- ``viscous_error``, ``pressure_error``, ``total_error``: the mean force along x of
  :func:`mpsshear.drag` / the FEM's - 1; ``balance_error``: the total / ``rho g (L^2 - pi a^2)`` - 1;
- ``cd_error``: ``C_D = F_x / (rho U^2 a)`` with the solver's own U / the FEM's (its U) - 1;
- ``tau_error``: L2 over the wall points of the mean tau_w along e_theta minus the FEM's, over the
  FEM's max |tau_w|; ``cp_error``: the same for the wall pressure, each with its mean around the
  circle removed (a closed body carries no pressure level);
- ``seconds``: wall time of the estimator per snapshot (``wall_shear`` and ``drag``);
  ``solver_seconds``: the solver's CPU time for the run.

:func:`superficial` and :func:`surface_errors` are what ``benchmarks/measure_cylinder_array_solver.py``
uses as well.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mpsshear.errors import MpsshearError
from mpsshear.estimators import status as st

__all__ = ["CylinderCase", "cylinder_cases", "cylinder_table", "cylinder_markdown", "superficial", "surface_errors",
           "profiles_frame", "splice_section", "HEADING", "COLUMNS", "PROFILE_COLUMNS"]

#: the wall profiles of every row (:func:`measure_run`), drawn against theta by the study's figures:
#: one wall point of one method's time mean (``method`` "fem": a quadrature point of the reference),
#: ``theta_deg`` [deg] in [0, 360), ``tau_w`` [Pa] along e_theta, ``p_w`` [Pa] (any level), ``q`` =
#: rho U_fem^2 / 2 [Pa] (C_p = (p_w - its mean) / q)
PROFILE_COLUMNS = ("case", "resolution", "reynolds", "method", "theta_deg", "tau_w", "p_w", "q")

COLUMNS = ("case", "resolution", "reynolds", "method", "particles", "solver_seconds", "u_error", "viscous_error",
           "pressure_error", "total_error", "balance_error", "cd_error", "tau_error", "cp_error", "seconds", "refused")


@dataclass(frozen=True)
class CylinderCase:
    """One reference-solver run: ``resolution`` spacings per radius, the asked Reynolds number, the
    FEM's O-grid (``n_theta`` x ``n_radial``; 64x16 is within 4e-5 of the finest in K,
    docs/cylinder_array.md)."""
    resolution: int
    reynolds: float
    n_theta: int = 128
    n_radial: int = 32

    @property
    def case_id(self) -> str:
        return f"cylinder_array_r{self.resolution}_re{self.reynolds:g}"


def cylinder_cases(kind: str) -> list[CylinderCase]:
    """``"quick"``: a/l0 = 5, Stokes (385 particles, a few seconds with the 64x16 FEM); ``"full"``:
    a/l0 = 5, 10, 20 at Re 0.1 and 10; anything else: none."""
    if kind == "quick":
        return [CylinderCase(5, 0.1, 64, 16)]
    if kind == "full":
        return [CylinderCase(r, re) for re in (0.1, 10.0) for r in (5, 10, 20)]
    return []


def superficial(snapshots: list, fraction: float) -> float:
    """Mean over the last third of ``snapshots`` (Datasets) of ``fraction`` x the mean fluid u_x [m/s]."""
    speeds = []
    for ds in snapshots[len(snapshots) * 2 // 3:]:
        fluid = ds["kind"].values == 0
        speeds.append(fraction * float(np.mean(ds["velocity"].values[..., 0][fluid])))
    return float(np.mean(speeds))


def surface_errors(result, ref, centre, times=None) -> dict:
    """``tau``, ``cp`` (L2 errors / FEM max) and the forces ``Fv``, ``Fp``, ``Ft`` [N/m] along x, means
    over the snapshots ``times`` (indices; default the last third) of a wall-shear result merged with
    its :func:`mpsshear.drag` totals (dims time, wall / time, body, axis); ``noise`` the
    ``noise_dominated`` points and ``n`` the wall points at the last of them; ``profile`` the
    (theta [rad], mean tau_w along e_theta [Pa], mean wall pressure [Pa]) per wall point."""
    nt = result.sizes["time"]
    ts = list(range(nt * 2 // 3, nt)) if times is None else list(times)
    x = np.nanmean(result["position"].values[ts], axis=0)
    th = np.arctan2(x[:, 1] - centre[1], x[:, 0] - centre[0])
    e_theta = np.stack([-np.sin(th), np.cos(th)], axis=1)
    # the result's tangent is (n_y, -n_x) = -e_theta on a body: the sign per snapshot, then the mean
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a point without a number in every snapshot
        along = np.nanmean([result["wall_shear_stress"].values[t]
                            * np.sign(np.sum(result["tangent"].values[t] * e_theta, axis=1)) for t in ts], axis=0)
        p = (np.nanmean(result["wall_pressure"].values[ts], axis=0) if "wall_pressure" in result
             else np.full(len(th), np.nan))
    ok = np.isfinite(along)
    tau = math.sqrt(float(np.mean((along[ok] - ref.tau_w_at(th[ok])) ** 2))) / float(np.abs(ref.tau_w).max()) if ok.any() else math.nan
    okp = np.isfinite(p)
    cp = math.nan
    if okp.sum() > 2:
        pf = ref.p_w_at(th[okp])
        dp = (p[okp] - p[okp].mean()) - (pf - pf.mean())
        cp = math.sqrt(float(np.mean(dp ** 2))) / float(np.abs(ref.p_w - ref.p_w.mean()).max())
    status = result["status"].values[ts[-1]]
    force = {k: float(np.mean(result[v].values[ts, 0, 0])) for k, v in
             (("Fv", "viscous_force"), ("Fp", "pressure_force"), ("Ft", "total_force"))}
    return {"tau": tau, "cp": cp, **force, "noise": int(np.sum(status == st.NOISE_DOMINATED)),
            "n": int(np.sum(np.isfinite(result["position"].values[ts[-1], :, 0]))),
            "profile": (th, along, p)}


def fem_params(case_dict: dict, reynolds: float, n_theta: int = 128, n_radial: int = 32) -> dict:
    """The FEM's parameters for a cylinder_array run's ``case.json`` (its built cell and body force)."""
    cyl = case_dict["walls"][0]["surface"]["cylinder"]
    per = case_dict["periodic"]
    return dict(radius=cyl["radius"], length=per["x"][1] - per["x"][0], height=per["y"][1] - per["y"][0],
                accel=case_dict["body_force"][0], density=case_dict["fluid"]["density"],
                viscosity=case_dict["fluid"]["viscosity"], inertia=reynolds > 0.1, n_theta=n_theta, n_radial=n_radial)


def _run(case: CylinderCase, work: Path) -> tuple[Path, float]:
    import reference_solver

    run = work / case.case_id
    t0 = time.process_time()
    reference_solver.run_scene("cylinder_array", resolution=case.resolution, params={"reynolds": case.reynolds},
                               out_dir=run, progress=False, force=True)
    return run, time.process_time() - t0


def measure_run(run: Path, case: CylinderCase, methods, solver_seconds: float = math.nan,
                profiles: list | None = None) -> list[dict]:
    """The rows (one per method) of one finished run (see the module doc); with ``profiles`` (a
    list) its :data:`PROFILE_COLUMNS` rows are appended to it: the FEM's wall points and each
    method's time-mean tau_w and wall pressure per wall point."""
    from mpsshear.analysis.combine import combine, merge_totals
    from mpsshear.estimators import wall_shear
    from mpsshear.forces import drag
    from mpsshear.io import list_snapshots, read_snapshot
    from mpsshear.references.cylinder_array import reference

    case_dict = json.loads((run / "case.json").read_text())
    params = fem_params(case_dict, case.reynolds, case.n_theta, case.n_radial)
    ref = reference(**params)
    cyl = case_dict["walls"][0]["surface"]["cylinder"]
    snaps = [read_snapshot(s) for s in list_snapshots(run)]
    a, L, H, rho = params["radius"], params["length"], params["height"], params["density"]
    U = superficial(snaps, 1 - math.pi * a * a / (L * H))
    last = snaps[len(snaps) * 2 // 3:]
    cd_fem = ref.force_total[0] / (rho * ref.superficial_velocity ** 2 * a)
    q = 0.5 * rho * ref.superficial_velocity ** 2
    where = {"case": case.case_id, "resolution": case.resolution, "reynolds": ref.reynolds, "q": q}
    if profiles is not None:
        profiles += _profile_rows(where, "fem", ref.theta, ref.tau_w, ref.p_w)
    rows = []
    for method in methods:
        row = {"case": case.case_id, "resolution": case.resolution, "reynolds": ref.reynolds, "method": method,
               "particles": int(snaps[0].sizes["particle"]), "solver_seconds": solver_seconds,
               "u_error": U / ref.superficial_velocity - 1, "refused": ""}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                start = time.perf_counter()
                shear = combine([wall_shear(ds, case=case_dict, method=method) for ds in last])
                result = merge_totals(shear, drag(shear, case_dict))
                seconds = (time.perf_counter() - start) / len(last)
        except MpsshearError as err:
            row["refused"] = str(err).splitlines()[0]
            rows.append(row)
            continue
        e = surface_errors(result, ref, cyl["center"], times=range(len(last)))
        row.update(viscous_error=e["Fv"] / ref.force_viscous[0] - 1, pressure_error=e["Fp"] / ref.force_pressure[0] - 1,
                   total_error=e["Ft"] / ref.force_total[0] - 1, balance_error=e["Ft"] / ref.balance - 1,
                   cd_error=e["Ft"] / (rho * U * U * a) / cd_fem - 1, tau_error=e["tau"], cp_error=e["cp"],
                   seconds=seconds)
        rows.append(row)
        if profiles is not None:
            profiles += _profile_rows(where, method, *e["profile"])
    return rows


def _profile_rows(where: dict, method: str, theta, tau, p) -> list[dict]:
    """:data:`PROFILE_COLUMNS` rows of one method's wall points (theta [rad] (M,), tau_w, p_w [Pa] (M,))."""
    deg = np.mod(np.degrees(np.asarray(theta, float)), 360.0)
    return [{**where, "method": method, "theta_deg": float(t), "tau_w": float(v), "p_w": float(w)}
            for t, v, w in zip(deg, np.asarray(tau, float), np.asarray(p, float))]


def profiles_frame(profiles: list[dict]) -> pd.DataFrame:
    """The profile rows as a table of :data:`PROFILE_COLUMNS`."""
    return pd.DataFrame(profiles, columns=list(PROFILE_COLUMNS))


def cylinder_table(kind: str, methods, *, cases: list[CylinderCase] | None = None, work=None,
                   profiles: list | None = None) -> pd.DataFrame:
    """One row per cylinder-array case (:func:`cylinder_cases`, or ``cases``) and method; the runs go
    under ``work`` (default a temporary folder, removed); ``profiles``: see :func:`measure_run`."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="mpsshear-cyl-") as tmp:
        base = Path(work) if work is not None else Path(tmp)
        for case in (cylinder_cases(kind) if cases is None else cases):
            run, cpu = _run(case, base)
            rows += measure_run(run, case, methods, cpu, profiles)
    return pd.DataFrame(rows, columns=list(COLUMNS))


#: the heading of the rows' section in ``study.md`` (:func:`splice_section` finds it by this line)
HEADING = "## A body from the reference solver: the periodic cylinder array"


def splice_section(text: str, section: str) -> str:
    """``text`` (a ``study.md``) with its cylinder-array section (from the :data:`HEADING` line to the
    next level-2 heading or the end) replaced by ``section``; appended when it has none."""
    lines = text.split("\n")
    try:
        start = lines.index(HEADING)
    except ValueError:
        return text.rstrip("\n") + "\n" + section
    end = next((k for k in range(start + 1, len(lines)) if lines[k].startswith("## ")), len(lines))
    while start > 0 and not lines[start - 1].strip():
        start -= 1  # the blank lines before it belong to the section (it starts with one)
    rest = "\n".join(lines[end:])
    return "\n".join(lines[:start]) + "\n" + section + ("\n" + rest if rest else "")


def cylinder_markdown(table: pd.DataFrame | None, figures=()) -> str:
    """The cylinder-array rows as a markdown section of ``study.md`` (errors in %), then its
    ``figures`` ([(file, caption)])."""
    if table is None or not len(table):
        return ""
    lines = ["", HEADING, "",
             "`mpsshear run cylinder_array` (c = 0.196 built) per resolution a/l0 and Reynolds number, every estimator "
             "on the snapshots of the last third, against the scikit-fem reference of the same cell "
             "(docs/cylinder_array.md): the solver's superficial velocity U, the viscous, pressure and total force "
             "against the FEM's and the total against the balance rho g (L^2 - pi a^2), C_D with the solver's U, "
             "tau_w(theta) and C_p(theta) L2 errors over the FEM's max; time per snapshot (wall time of `wall_shear` and "
             "`drag` on the machine of the run: compare the methods within one table). The figures below are drawn "
             "from `cylinder_array_table.csv` and `cylinder_array_profiles.csv` alone (`mpsshear study paper --full "
             "--cylinder-only` reruns only these rows, with `--tables-only` only the figures and this section).", "",
             "| case | Re | method | U % | F_v % | F_p % | F_tot % | vs balance % | C_D % | tau_w L2/max | C_p L2/max "
             "| s/snapshot |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def pct(v):
        return "" if not np.isfinite(v) else f"{100 * v:+.1f}"

    def num(v):
        return "" if not np.isfinite(v) else f"{v:.3f}"

    for r in table.itertuples(index=False):
        if isinstance(r.refused, str) and r.refused:
            lines.append(f"| {r.case} | {r.reynolds:.3g} | {r.method} | refused: {r.refused[:120].replace('|', '/')} "
                         "| | | | | | | | |")
            continue
        lines.append(f"| {r.case} | {r.reynolds:.3g} | {r.method} | {pct(r.u_error)} | {pct(r.viscous_error)} "
                     f"| {pct(r.pressure_error)} | {pct(r.total_error)} | {pct(r.balance_error)} | {pct(r.cd_error)} "
                     f"| {num(r.tau_error)} | {num(r.cp_error)} | {r.seconds:.3f} |")
    for name, caption in figures:
        lines += ["", f"### {caption}", "", f"![{caption}]({name})"]
    return "\n".join(lines) + "\n"
