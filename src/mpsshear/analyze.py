"""``mpsshear analyze``: wall shear and drag for every snapshot of a folder, tables, figures, report.

From Python::

    ds = mpsshear.analyze("run/", out="run-analysis", method="quadratic", jobs=2)

Every snapshot is read and estimated on its own (lazily: one snapshot in memory per worker),
serially or on dask workers (``jobs=N`` starts a LocalCluster on 127.0.0.1, ``scheduler=ADDR``
uses an existing dask.distributed scheduler); the per-snapshot results are concatenated along
``time`` in time order, so a parallel run gives exactly the serial result.

Output folder ``out`` (default ``./mpsshear-out/<name of PATH>``):

- ``shear.nc``: the wall-shear result (dims ``time``, ``wall``, ``axis``) merged with the body
  totals ``drag_force(time, body, axis)`` and ``torque(time, body)``, written with h5netcdf, CF
  attributes;
- ``summary.csv``: per time and body, mean/min/max shear rate [s-1] and stress [Pa] over the
  trusted estimates (status ok or a fallback used), drag force [N m-1], torque [N], the counts of
  wall, ok, flagged and failed particles (see :func:`summary_table`);
- ``errors.csv`` (when the case names a reference flow): per time, body and quantity (wall shear
  stress, and torque or drag), the analytic start-up value at that snapshot's time (the steady
  value when the times are file numbers, with a warning; column ``analytic_time``), the estimate,
  the error and the relative error; walls found from the particles are matched to the reference
  flow's nearest wall, and a wall that cannot be matched is named in a warning and report.md;
- PNG figures and ``report.md``; ``mpsshear-run.json`` is written last and marks the run complete.

Re-runs overwrite cleanly: the new outputs are staged in a hidden folder and moved into place
only when all are written, and files of the previous run that this run does not make are
removed; an interrupted run leaves the previous outputs untouched (see
:class:`mpsshear.report.atomic.RunFolder`). A damaged snapshot among good ones is reported
(warning, ``report.md``, the ``skipped`` attribute) and skipped.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import os
import sys
import time as _time
import types
import warnings
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from mpsshear import case_flags, progress
from mpsshear.errors import CaseError, InputError, MpsshearError

DEFAULT_OUT_ROOT = "mpsshear-out"
#: in the merged results, the per-wall-particle body name (``body(time, wall)`` of the wall-shear
#: result) is renamed to this, because the body totals own the dimension ``body``
WALL_BODY = "wall_body"
#: how long to wait for a dask scheduler given by address
SCHEDULER_TIMEOUT = "20s"
#: how many snapshots the velocity-profile figure shows
PROFILE_TIMES = 4


# ----------------------------------------------------------------------------------------------
# Command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``analyze`` subcommand's arguments."""
    parser.add_argument("path", metavar="PATH", help="a snapshot folder, a .pvd series or one snapshot file")
    parser.add_argument(
        "--out", metavar="DIR",
        help=f"output folder (default ./{DEFAULT_OUT_ROOT}/<name of PATH>); a re-run overwrites its "
             "outputs cleanly, an interrupted run leaves the previous ones untouched",
    )
    parser.add_argument("--case", metavar="FILE", help="case metadata (JSON); default: the case.json next to the snapshots")
    parser.add_argument("--schema", metavar="S", help="solver field-alias table to read with (default: sniffed)")
    parser.add_argument("--method", metavar="M", help="wall-shear estimator (default: the estimators' default, quadratic)")
    parser.add_argument("--radius", type=float, metavar="R", help="search radius, m (default: the method's)")
    parser.add_argument("--jobs", type=int, metavar="N", help="analyse snapshots on N local dask workers")
    parser.add_argument("--scheduler", metavar="ADDR", help="analyse on an existing dask.distributed scheduler")
    parser.add_argument("--times", metavar="T,T", help="times [s] of the velocity profiles (nearest snapshots; "
                        "default: 4 spread over the run, the last included)")
    parser.add_argument("--no-figures", action="store_true", help="write tables and report only")
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no summary lines")
    case_flags.add_arguments(parser)


def main(args: argparse.Namespace) -> int:
    """Run ``analyze`` from parsed arguments; print where the report is."""
    if args.quiet:
        progress.set_quiet(True)  # for this process: a CLI run
    overrides = case_flags.case_from_flags(args)
    result = analyze(
        args.path, out=args.out, case=args.case, case_overrides=overrides, schema=args.schema,
        method=args.method, radius=args.radius, jobs=args.jobs, scheduler=args.scheduler,
        figures=not args.no_figures, profile_times=_parse_times(args.times),
    )
    if not args.quiet:
        out = Path(result.attrs["output_dir"])
        print(f"analysed {result.sizes['time']} snapshot(s); skipped {len(_skipped(result))}")
        print(f"report: {out / 'report.md'}")
    return 0


def _parse_times(text: str | None) -> list[float] | None:
    if not text:
        return None
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise InputError(f"command line --times {text!r}: give comma-separated times in seconds, e.g. 0.5,1,2") from None


# ----------------------------------------------------------------------------------------------
# The Python entry point


def default_out(path: str | os.PathLike) -> Path:
    """``./mpsshear-out/<name>``: the folder name of PATH, or the file stem of a single file."""
    p = Path(path).resolve()
    name = p.name if p.is_dir() else p.stem
    return Path(DEFAULT_OUT_ROOT) / (name or "snapshots")


def analyze(
    path: str | os.PathLike,
    *,
    out: str | os.PathLike | None = None,
    case: str | os.PathLike | dict | None = None,
    case_overrides: dict | None = None,
    schema: str | None = None,
    method: str | None = None,
    radius: float | None = None,
    viscosity: float | None = None,
    jobs: int | None = None,
    scheduler: str | None = None,
    client=None,
    figures: bool = True,
    profile_times=None,
    write: bool = True,
    estimator_options: dict | None = None,
) -> xr.Dataset:
    """Estimate wall shear and drag on every snapshot under ``path``; write the outputs to ``out``.

    ``case``: a case file or dict (default: what the reader finds next to the snapshots);
    ``case_overrides``: a partial case dict laid over it (what the command-line case flags give);
    ``method``/``radius`` [m]/``viscosity`` [Pa s]/``estimator_options`` go to
    :func:`mpsshear.wall_shear`. ``jobs``/``scheduler``/``client`` (a ``distributed.Client``)
    choose dask execution (see :func:`run_snapshots`). ``profile_times`` [s]: the snapshots (nearest)
    shown in the velocity-profile figure (default: up to 4 spread over the run; the particle map,
    shear along the wall and render show the last of them). Returns the results Dataset (wall-shear variables with dims
    ``time``, ``wall``, ``axis`` plus ``drag_force``/``torque`` with dim ``body``); its attrs hold
    ``output_dir`` (when written), ``skipped`` and ``analysis_seconds``.
    """
    started = _time.perf_counter()
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or folder; give a snapshot folder, a .pvd series or a snapshot file")
    refs, case_dict = resolve(path, case=case, case_overrides=case_overrides, schema=schema)
    _require_viscosity(path, case_dict, viscosity)
    options = dict(estimator_options or {})
    if method:
        options["method"] = method
    if radius is not None:
        options["radius"] = float(radius)
    if viscosity is not None:
        options["viscosity"] = float(viscosity)

    outcomes = run_snapshots(refs, case_dict, options, jobs=jobs, scheduler=scheduler, client=client)
    good = [o for o in outcomes if o.result is not None]
    skipped = [o.skip for o in outcomes if o.skip]
    for reason in skipped:
        warnings.warn(f"skipped snapshot {reason}", stacklevel=2)
    if not good:
        first = skipped[0] if skipped else "no snapshot"
        raise InputError(f"{path}: no snapshot could be analysed ({first}); check the files or the case")
    result = combine([o.result for o in good])
    result = _finish_attrs(result, path, case_dict, options, skipped)
    sources = list(dict.fromkeys(o.time_source for o in good if o.time_source))
    result.attrs["time_source"] = "+".join(sources) if sources else "file"
    result.attrs["analysis_seconds"] = float(sum(o.seconds for o in good))
    if not write:
        return result

    out_dir = Path(out) if out is not None else default_out(path)
    from mpsshear.report import atomic, markdown

    summary = summary_table(result)
    errors = error_table(result, case_dict) if (case_dict or {}).get("reference") else None
    error_notes = list(errors.attrs.get("notes", [])) if errors is not None else []
    for note in error_notes:
        warnings.warn(note, stacklevel=2)
    with atomic.RunFolder(out_dir) as run:
        atomic.write_netcdf(run.path("shear.nc"), result)
        atomic.write_csv(run.path("summary.csv"), summary)
        if errors is not None:
            atomic.write_csv(run.path("errors.csv"), errors)
        made = (make_figures(run, result, refs, good, case_dict, times=profile_times) if figures
                else {"figures": [], "notes": []})
        facts = {
            "path": str(path),
            "method": result.attrs.get("method"),
            "radius": result.attrs.get("radius"),
            "snapshots": int(result.sizes["time"]),
            "skipped": skipped,
            "seconds": round(_time.perf_counter() - started, 3),
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
        atomic.write_text(run.path("report.md"), markdown.analysis_report(
            facts=facts, result=result, summary=summary, errors=errors, figures=made["figures"],
            notes=made["notes"], case=case_dict))
        run.commit(facts)
    result.attrs["output_dir"] = str(out_dir)
    return result


def resolve(path: Path, *, case=None, case_overrides=None, schema=None):
    """The snapshot refs under ``path`` and the case dict to use (file, found, flags laid over).

    The snapshots are listed once, with the final case (its ``kinds`` choose the solver table),
    so the reader's warnings about the folder are given once.
    """
    from mpsshear import io
    from mpsshear.case import load_case, resolve_case

    found = resolve_case(case, path)  # the case given, else the case.json beside the data
    if case_overrides:
        merged = case_flags.merge_case(found, case_overrides)
        if "dimension" not in merged:
            merged["dimension"] = _data_dimension(path, found, schema)
        found = load_case(merged)
    refs = io.list_snapshots(path, case=found, schema=schema)
    if not refs:
        raise InputError(f"{path}: no snapshots found; give a folder with snapshot files (.vtu, .vtk, .vtp, .pvd, ...)")
    return refs, found


def _data_dimension(path: Path, case: dict | None, schema: str | None) -> int:
    """The dimension of the data (2 or 3), from the first readable snapshot (for flag-only cases);
    a quiet look (the listing that follows gives the reader's warnings), 2 when nothing reads."""
    from mpsshear import io

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            refs = io.list_snapshots(path, case=case, schema=schema)
        except (MpsshearError, OSError, ValueError):
            return 2
        for ref in refs[:3]:
            try:
                return int(io.read_snapshot(ref, check=False).attrs.get("dimension", 2))
            except (MpsshearError, OSError, ValueError):
                continue
    return 2


def _require_viscosity(path: Path, case: dict | None, viscosity: float | None) -> None:
    if viscosity is not None:
        return
    if case is None:
        raise CaseError(
            f"{path}: no case.json was found and no case flags were given, so fluid.viscosity is missing; "
            "pass --case FILE, or --viscosity MU (Pa s) with --kinds/--wall-plane/--wall-cylinder/--periodic as your data needs")
    if (case.get("fluid") or {}).get("viscosity") is None:
        raise CaseError(f"{path}: the case gives no fluid.viscosity; add it to the case file or pass --viscosity MU (Pa s)")


# ----------------------------------------------------------------------------------------------
# One snapshot, and many


@dataclasses.dataclass
class Outcome:
    """What analysing one snapshot gave: the small result Dataset, or the reason it was skipped."""

    index: int
    time: float | None
    result: xr.Dataset | None
    skip: str | None
    seconds: float
    time_source: str | None = None  # the reader's ``time_source`` (file, pvd, file_number, none)


def analyse_snapshot(ref, case: dict | None, options: dict, index: int = 0) -> Outcome:
    """Read one snapshot (``SnapshotRef``), estimate wall shear and drag; runs on dask workers too.

    A snapshot that cannot be read (damaged file) is an Outcome with ``skip`` set; an estimator
    error on a readable snapshot is re-raised (it would be the same on every snapshot).
    """
    from mpsshear import io
    from mpsshear.estimators import wall_shear
    from mpsshear.forces import drag

    label = ", ".join(getattr(ref, "files", ()) or ()) or str(ref)
    try:
        ds = io.read_snapshot(ref)
    except (InputError, OSError, ValueError, KeyError) as error:
        reason = str(error) if label in str(error) else f"{label}: {error}"
        return Outcome(index, getattr(ref, "time", None), None, reason, 0.0)
    t0 = _time.perf_counter()
    shear = wall_shear(ds, case=case, **options)
    totals = drag(shear, case)
    merged = merge_totals(shear, totals).load()
    seconds = _time.perf_counter() - t0
    return Outcome(index, float(merged["time"].values[0]), merged, None, seconds, ds.attrs.get("time_source"))


def run_snapshots(refs, case, options, *, jobs=None, scheduler=None, client=None) -> list[Outcome]:
    """Analyse every ref, serially or on dask; the outcomes in time order (then file order).

    Dask is used with ``client`` (an existing ``distributed.Client``), ``scheduler`` (an address)
    or ``jobs > 1`` (a LocalCluster of that many worker processes); otherwise the loop is serial.
    Each task reads and estimates its own snapshot and returns the small per-snapshot result.
    """
    if client is not None or scheduler or (jobs and jobs > 1):
        outcomes = _run_dask(refs, case, options, jobs=jobs, scheduler=scheduler, client=client)
    else:
        outcomes = [analyse_snapshot(ref, case, options, i)
                    for i, ref in enumerate(progress.progress(refs, total=len(refs), desc="snapshots"))]
    return sorted(outcomes, key=lambda o: (math.inf if o.time is None else o.time, o.index))


@contextlib.contextmanager
def dask_client(*, jobs: int | None = None, scheduler: str | None = None):
    """A dask.distributed Client: on ``scheduler`` when given, else on a LocalCluster of ``jobs``
    single-threaded worker processes on 127.0.0.1 (dashboard off), closed on exit."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError) as error:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({error}); check the address and that the scheduler runs") from None
        try:
            yield client
        finally:
            client.close()
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=int(jobs or 1), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=40)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _run_dask(refs, case, options, *, jobs=None, scheduler=None, client=None) -> list[Outcome]:
    from distributed import as_completed

    with (contextlib.nullcontext(client) if client is not None else dask_client(jobs=jobs, scheduler=scheduler)) as cl:
        futures = [cl.submit(analyse_snapshot, ref, case, options, i, pure=False) for i, ref in enumerate(refs)]
        outcomes = []
        with progress.bar(total=len(futures), desc="snapshots") as bar:
            for future in as_completed(futures):
                try:
                    outcomes.append(future.result())
                except MpsshearError:
                    for f in futures:
                        f.cancel()
                    raise
                bar.update(1)
    return outcomes


# ----------------------------------------------------------------------------------------------
# Combining per-snapshot results


def merge_totals(shear: xr.Dataset, totals: xr.Dataset) -> xr.Dataset:
    """One Dataset of the wall-shear result and the body totals of :func:`mpsshear.drag`.

    The result's ``body(time, wall)`` becomes ``wall_body`` (the totals' ``drag_force(time, body,
    axis)`` and ``torque(time, body)`` own the dimension and coordinate ``body``); the attrs are
    the wall-shear result's.
    """
    if "body" in shear.variables and "body" in totals.dims:
        shear = shear.rename_vars({"body": WALL_BODY})
        shear[WALL_BODY].attrs.setdefault("long_name", "body (wall name) of each wall particle")
    totals = totals.drop_vars([v for v in totals.variables if v in shear.variables and v not in totals.dims
                               and v not in totals.coords], errors="ignore")
    merged = xr.merge([shear, totals], compat="override", combine_attrs="drop_conflicts", join="outer")
    merged.attrs = dict(shear.attrs)
    return merged


def _fill_value(var: xr.DataArray, name: str, bad_input: int):
    kind = var.dtype.kind
    if name == "status":
        return bad_input
    if kind == "f":
        return np.nan
    if kind in "iu":
        return -1 if name == "particle" else 0
    if kind in "US" or kind == "O":
        return ""
    if kind == "b":
        return False
    return np.nan


def _bad_input_code(ds: xr.Dataset) -> int:
    status = ds.get("status")
    if status is None:
        return 5
    values = np.atleast_1d(status.attrs.get("flag_values", []))
    meanings = str(status.attrs.get("flag_meanings", "")).split()
    lookup = dict(zip(meanings, values.tolist()))
    return int(lookup.get("bad_input", max(values.tolist() or [5])))


def pad_walls(ds: xr.Dataset, size: int) -> xr.Dataset:
    """``ds`` with its ``wall`` dim padded to ``size`` (NaN, status bad_input, body "", particle -1)."""
    n = ds.sizes.get("wall", 0)
    if n >= size:
        return ds
    bad = _bad_input_code(ds)
    out = {}
    for name, var in ds.variables.items():
        if "wall" not in var.dims:
            continue
        axis = var.dims.index("wall")
        fill = _fill_value(var, name, bad)
        values = var.values
        if values.dtype.kind in "US":
            values = values.astype(object)
        widths = [(0, 0)] * values.ndim
        widths[axis] = (0, size - n)
        padded = np.pad(values, widths, mode="constant", constant_values=fill)
        if var.dtype.kind in "US":
            padded = padded.astype(str)
        out[name] = xr.Variable(var.dims, padded, var.attrs, var.encoding)
    return ds.drop_vars(list(out)).assign(out) if out else ds


def combine(results: list[xr.Dataset]) -> xr.Dataset:
    """Concatenate per-snapshot results (each ``time`` of length 1) along ``time``, padding ``wall``."""
    size = max(r.sizes.get("wall", 0) for r in results)
    padded = [pad_walls(r, size) for r in results]
    if "wall" in padded[0].coords:
        padded = [r.drop_vars("wall") for r in padded]
    combined = xr.concat(padded, dim="time", data_vars="minimal", coords="minimal", join="outer",
                         compat="override", combine_attrs="override")
    for name in ("status", "n_neighbors", "particle"):
        if name in combined and combined[name].dtype.kind == "f":
            fill = _bad_input_code(results[0]) if name == "status" else (-1 if name == "particle" else 0)
            combined[name] = combined[name].fillna(fill).astype(results[0][name].dtype)
    return combined


def _finish_attrs(result: xr.Dataset, path: Path, case: dict | None, options: dict, skipped: list[str]) -> xr.Dataset:
    from mpsshear import __version__

    result.attrs.update({
        "Conventions": "CF-1.8",
        "title": "wall shear stress and viscous drag estimated from particle snapshots",
        "institution": "mpsshear",
        "source": f"mpsshear {__version__} analyze",
        "history": f"{datetime.now(timezone.utc).isoformat(timespec='seconds')} mpsshear analyze {path}",
        "references": "wall-shear estimator of the source paper (quadratic regression), see PHYSICS.md",
        "input_path": str(path),
        "skipped": json.dumps(skipped),
        "estimator_options": json.dumps({k: v for k, v in options.items()}),
    })
    if case is not None:
        result.attrs["case"] = json.dumps(case)
    result["time"].attrs.update(units="s", standard_name="time", long_name="time", axis="T")
    for name, var in result.variables.items():
        var.attrs.setdefault("long_name", name.replace("_", " "))
        if name in ("body",) or var.dtype.kind in "USO":
            continue
        var.attrs.setdefault("units", "1")
    return result


def _skipped(result: xr.Dataset) -> list[str]:
    raw = result.attrs.get("skipped", "[]")
    return json.loads(raw) if isinstance(raw, str) else list(raw)


# ----------------------------------------------------------------------------------------------
# Tables


def _flat(result: xr.Dataset) -> pd.DataFrame:
    """One row per (time, wall particle) that exists: time, body, status, shear_rate, stress.

    2D: the signed values along the tangent. 3D (vectors): the component along the in-plane tangent
    ``(n_y, -n_x, 0)/|.|`` of each particle's normal, which carries the 2D sign convention for flows
    in the (x, y) plane (all the reference flows), and the magnitude as ``wall_shear_stress_magnitude``.
    """
    body = result[WALL_BODY].values.astype(str)
    times = np.broadcast_to(result["time"].values[:, None], body.shape)
    rate = result["shear_rate"].values
    tau = result["wall_shear_stress"].values
    columns = {}
    if tau.ndim == 3:
        columns["wall_shear_stress_magnitude"] = np.linalg.norm(tau, axis=-1).ravel()
        normal = result["normal"].values
        t2 = np.stack([normal[..., 1], -normal[..., 0], np.zeros(normal.shape[:-1])], axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            t2 /= np.linalg.norm(t2, axis=-1, keepdims=True)
        rate, tau = np.einsum("...i,...i->...", rate, t2), np.einsum("...i,...i->...", tau, t2)
    frame = pd.DataFrame({
        "time": times.ravel(), "body": body.ravel(), "status": result["status"].values.ravel(),
        "shear_rate": rate.ravel(), "wall_shear_stress": tau.ravel(), **columns,
    })
    return frame[(frame["body"] != "") & (frame["body"] != "nan")]


def failed_code(result: xr.Dataset) -> int:
    """The first status value whose estimate is not trusted (``too_few_neighbors``): values below it
    (ok, and the flags that keep their estimate, such as a fallback used) are trusted."""
    status = result["status"]
    values = np.atleast_1d(status.attrs.get("flag_values", []))
    meanings = str(status.attrs.get("flag_meanings", "")).split()
    return int(dict(zip(meanings, values.tolist())).get("too_few_neighbors", 5))


def summary_table(result: xr.Dataset) -> pd.DataFrame:
    """Per time and body: counts, mean/min/max of shear rate [s-1] and stress [Pa], drag force
    [N m-1] per axis and torque [N] (2D, per unit depth).

    Counts: ``n_wall`` wall particles, ``n_ok`` with status ok, ``n_flagged`` with any other status
    (a fallback used, or failed), ``n_failed`` whose estimate is not trusted. The statistics are over
    the trusted estimates (status below ``too_few_neighbors``: ok or a fallback used), the estimates
    :func:`mpsshear.drag` sums; ``wall_shear_stress_mean_all`` is the mean over every finite estimate,
    trusted or not (what a method that never flags would report).
    """
    frame = _flat(result)
    frame["ok"] = frame["status"] == 0
    frame["failed"] = frame["status"] >= failed_code(result)
    keys = ["time", "body"]
    counts = frame.groupby(keys, sort=True).agg(n_wall=("status", "size"), n_ok=("ok", "sum"),
                                                n_failed=("failed", "sum")).reset_index()
    counts["n_flagged"] = counts["n_wall"] - counts["n_ok"]
    trusted = frame[~frame["failed"]]
    stats = trusted.groupby(keys, sort=True).agg(
        shear_rate_mean=("shear_rate", "mean"), shear_rate_min=("shear_rate", "min"), shear_rate_max=("shear_rate", "max"),
        wall_shear_stress_mean=("wall_shear_stress", "mean"), wall_shear_stress_min=("wall_shear_stress", "min"),
        wall_shear_stress_max=("wall_shear_stress", "max"),
    ).reset_index()
    every = frame.groupby(keys, sort=True).agg(wall_shear_stress_mean_all=("wall_shear_stress", "mean")).reset_index()
    if "wall_shear_stress_magnitude" in frame:
        magnitude = trusted.groupby(keys, sort=True).agg(
            wall_shear_stress_magnitude_mean=("wall_shear_stress_magnitude", "mean")).reset_index()
        every = every.merge(magnitude, on=keys, how="left")
    table = counts.merge(stats, on=keys, how="left").merge(every, on=keys, how="left")
    totals = body_totals(result)
    if totals is not None:
        table = table.merge(totals, on=keys, how="left")
    return table[[c for c in _summary_columns(table) if c in table]]


def _summary_columns(table: pd.DataFrame) -> list[str]:
    lead = ["time", "body", "n_wall", "n_ok", "n_flagged", "n_failed"]
    stats = [f"{q}_{s}" for q in ("shear_rate", "wall_shear_stress") for s in ("mean", "min", "max")]
    stats.append("wall_shear_stress_mean_all")
    rest = [c for c in table.columns if c not in lead + stats]
    return lead + stats + rest


def body_totals(result: xr.Dataset) -> pd.DataFrame | None:
    """Per time and body: ``drag_force_<axis>`` [N m-1], ``torque`` [N] and ``coverage`` (the fraction
    of the body's surface whose estimates entered the sums), as a table."""
    if "drag_force" not in result:
        return None
    force = result["drag_force"].transpose("time", "body", "axis")
    axes = [str(a) for a in force["axis"].values]
    times, bodies = force["time"].values, force["body"].values.astype(str)
    grid_t = np.repeat(times, len(bodies))
    grid_b = np.tile(bodies, len(times))
    table = pd.DataFrame({"time": grid_t, "body": grid_b})
    values = force.values.reshape(len(times) * len(bodies), len(axes))
    for j, a in enumerate(axes):
        table[f"drag_force_{a}"] = values[:, j]
    for name in ("torque", "coverage"):
        if name in result and result[name].dims[:1] == ("time",) and "body" in result[name].dims:
            values = result[name].transpose("time", "body", ...).values
            table[name] = values.reshape(len(times) * len(bodies), -1)[:, -1]
    return table


#: ``time_source`` values of snapshots whose time is not physical (the file number, or nothing)
UNPHYSICAL_TIME_SOURCES = ("file_number", "none")
STEADY_NOTE = ("times come from file numbers: compared with the steady state; give a .pvd or times "
               "for start-up comparisons")


def times_are_physical(result: xr.Dataset) -> bool:
    """False when any snapshot's time is its file number or missing (``attrs['time_source']``,
    sources joined by ``+``); a result without the attribute is taken as physical."""
    sources = str(result.attrs.get("time_source", "file")).split("+")
    return not any(s in UNPHYSICAL_TIME_SOURCES for s in sources)


def _wall_centres(result: xr.Dataset) -> dict:
    """``{(time, body): mean position (dim,) [m]}`` of each body's wall particles at each time."""
    body = result[WALL_BODY].values.astype(str)
    pos = result["position"].transpose("time", "wall", "axis").values
    times = result["time"].values
    centres = {}
    for name in np.unique(body):  # loop over bodies (a handful), not particles
        if name in ("", "nan"):
            continue
        mask = (body == name)[..., None]
        with np.errstate(invalid="ignore"):
            mean = np.where(mask, pos, 0.0).sum(axis=1) / mask.sum(axis=1)
        centres.update({(float(t), name): mean[i] for i, t in enumerate(times)})
    return centres


def error_table(result: xr.Dataset, case: dict, *, steady: bool | None = None) -> pd.DataFrame:
    """Estimate against the analytic start-up solution at each snapshot's time, per time and body.

    Rows: quantity ``wall_shear_stress`` [Pa] (mean over the trusted estimates), and ``torque`` [N]
    for cylinder walls or ``drag_force_x`` [N m-1] for plane walls, per unit depth (3D totals are
    divided by the periodic z length; without one they are left out). ``relative_error`` =
    |estimate - analytic| / |analytic| (NaN where the analytic value is 0, e.g. at t = start).

    ``steady``: compare with the steady state (``t = inf``) instead; default: when the snapshot
    times are not physical (see :func:`times_are_physical`). The ``time`` column keeps the
    snapshot times; ``analytic_time`` [s] is the time the analytic value is taken at (``inf``).
    Bodies the case does not declare (walls found from the particles) are matched to the
    reference flow's nearest wall by the mean position of their particles. ``table.attrs["notes"]``
    lists the steady-state comparison and the bodies that could not be matched (left out).
    """
    from mpsshear import analytic

    if steady is None:
        steady = not times_are_physical(result)
    summary = summary_table(result)
    depth = 1.0
    if int(result.attrs.get("dimension", result.sizes.get("axis", 2))) == 3:
        z = (case.get("periodic") or {}).get("z")
        depth = float(z[1] - z[0]) if z else None
    surfaces = {w["name"]: w.get("surface") or {} for w in case.get("walls") or []}
    centres = _wall_centres(result)
    rows, unmatched = [], {}
    for (t, body), group in summary.groupby(["time", "body"], sort=True):  # per (time, body), not per particle
        row = group.iloc[0]
        at = math.inf if steady else float(t)
        near = None if body in surfaces else centres.get((float(t), body))
        try:
            exact_tau = analytic.wall_shear_stress(case, body, at, near=near)
        except CaseError as error:
            unmatched.setdefault(body, str(error))
            continue
        rows.append(("wall_shear_stress", "Pa", t, body, exact_tau, row.get("wall_shear_stress_mean", np.nan), at))
        if depth is None:
            continue
        kind = analytic.reference_wall(case, body, near=near).kind
        if kind == "cylinder" and "torque" in row:
            rows.append(("torque", "N", t, body, analytic.torque_per_length(case, body, at, near=near),
                         row["torque"] / depth, at))
        elif kind == "plane" and "drag_force_x" in row and (case.get("periodic") or {}).get("x"):
            rows.append(("drag_force_x", "N m-1", t, body, float(analytic.drag_per_length(case, body, at, near=near)[0]),
                         row["drag_force_x"] / depth, at))
    table = pd.DataFrame(rows, columns=["quantity", "units", "time", "body", "analytic", "estimate", "analytic_time"])
    table["error"] = table["estimate"] - table["analytic"]
    scale = table["analytic"].abs()
    table["relative_error"] = np.where(scale > 0, table["error"].abs() / scale.where(scale > 0, 1.0), np.nan)
    table = table[["time", "body", "quantity", "units", "analytic", "estimate", "error", "relative_error",
                   "analytic_time"]].copy()
    notes = [STEADY_NOTE] if steady else []
    notes += [f"body {body!r} not compared with the reference flow: {reason}" for body, reason in unmatched.items()]
    table.attrs["notes"] = notes
    return table


# ----------------------------------------------------------------------------------------------
# Figures


def _times_for_profiles(times: np.ndarray, count: int = PROFILE_TIMES, chosen=None) -> list[int]:
    """Indices of the snapshots nearest the ``chosen`` times [s], else of up to ``count`` snapshots
    spread over the run, always including the last."""
    n = len(times)
    if chosen:
        return sorted({int(np.argmin(np.abs(times - float(t)))) for t in chosen})
    if n <= count:
        return list(range(n))
    picks = np.unique(np.round(np.linspace(0, n - 1, count + 1)[1:]).astype(int))
    return picks.tolist()


def make_figures(run, result: xr.Dataset, refs, good: list[Outcome], case: dict | None, times=None) -> dict:
    """Write the PNG figures into the run folder; ``{"figures": [(file, caption)], "notes": [...]}``."""
    from mpsshear import io
    from mpsshear.report import atomic, figures, render

    made, notes = [], []
    summary = summary_table(result)
    steady = not times_are_physical(result)
    declared = {w.get("name") for w in (case or {}).get("walls") or []}
    last_t = float(result["time"].values[-1])
    near = {b: p for (t, b), p in _wall_centres(result).items() if t == last_t and b not in declared}
    atomic.save_figure(run.path("shear_vs_time.png"), figures.shear_history_figure(summary, case, steady=steady, near=near))
    made.append(("shear_vs_time.png", "Wall shear stress against time, with the analytic "
                 + ("steady value (times are file numbers)" if steady else "start-up curve")))

    picks = _times_for_profiles(result["time"].values, chosen=times)
    snapshots = {}
    for i in picks:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                snapshots[i] = io.read_snapshot(refs[good[i].index])
            except MpsshearError as error:  # pragma: no cover - it was read once already
                notes.append(f"profile snapshot {i} could not be re-read: {error}")
    if snapshots:
        atomic.save_figure(run.path("velocity_profile.png"),
                           figures.velocity_profile_figure(list(snapshots.values()), case, steady=steady))
        made.append(("velocity_profile.png", "Velocity profile against the analytic one at chosen times"))
    last = picks[-1]
    last_result = result.isel(time=[last])
    dim = int(result.attrs.get("dimension", 2))
    if dim == 2:
        atomic.save_figure(run.path("shear_along_wall.png"), figures.shear_along_wall_figure(last_result, case))
        made.append(("shear_along_wall.png", "Wall shear stress along each wall, per particle, flagged particles marked"))
    if last in snapshots:
        snap = snapshots[last]
        if dim == 2:
            atomic.save_figure(run.path("particle_map.png"), figures.particle_map_figure(snap, last_result))
            made.append(("particle_map.png", "Particles coloured by speed, wall particles by wall shear stress"))
        ok, reason = render.probe()
        if ok:
            res = last_result.isel(time=0)
            valid = res["particle"].values >= 0
            kind = snap["kind"].values[0]
            pos = snap["position"].values[0]
            speed = np.linalg.norm(snap["velocity"].values[0], axis=1)
            tau = figures._scalar_stress(res)[valid]
            path, reason = render.render_particles_safe(
                run.path("render.png"), pos[kind == 0], speed[kind == 0], res["position"].values[valid], tau,
                title=f"t = {float(res['time'].values):.3g} s")
            if path is not None:
                made.append(("render.png", "pyvista render: fluid by speed, wall by shear stress"))
        if not ok or reason != "ok":
            notes.append(f"pyvista render skipped: {reason}")
    return {"figures": made, "notes": notes}


# ----------------------------------------------------------------------------------------------
# ``mpsshear.analyze(path, ...)``: once this submodule is imported, the package attribute
# ``mpsshear.analyze`` is the module itself (the import system sets it), so the module is made
# callable and calls :func:`analyze`; ``mpsshear.analyze(...)`` works either way.


class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return analyze(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
