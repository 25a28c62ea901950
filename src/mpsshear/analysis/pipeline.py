"""The analysis over snapshots: resolve the case, analyse every snapshot (serially or on dask),
combine the results in time order; :func:`analyze` then hands them to :mod:`.outputs`."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import time as _time
import warnings
from datetime import datetime, timezone
from pathlib import Path

import xarray as xr

from mpsshear import case_flags, messages, progress
from mpsshear.analysis.combine import combine, merge_totals
from mpsshear.analysis.reference import place_reference_on_found_walls
from mpsshear.errors import CaseError, CaseWarning, InputError, MpsshearError
from mpsshear.region import check_region

#: how long to wait for a dask scheduler given by address
SCHEDULER_TIMEOUT = "20s"


def analyze(
    path: str | os.PathLike,
    *,
    out: str | os.PathLike | None = None,
    case: str | os.PathLike | dict | None = None,
    case_overrides: dict | None = None,
    schema: str | None = None,
    times: str | os.PathLike | None = None,
    method: str | None = None,
    radius: float | None = None,
    viscosity: float | None = None,
    region: dict | None = None,
    jobs: int | None = None,
    scheduler: str | None = None,
    client=None,
    figures: bool = True,
    profile_times=None,
    write: bool = True,
    quiet: bool = False,
    estimator_options: dict | None = None,
) -> xr.Dataset:
    """Estimate wall shear and drag on every snapshot under ``path``; write the outputs to ``out``.

    ``case``: a case file or dict (default: what the reader finds next to the snapshots);
    ``case_overrides``: a partial case dict laid over it (what the command-line case flags give);
    ``schema``/``times``: a solver table (name or TOML path) and a times file, as for
    :func:`mpsshear.io.list_snapshots`;
    ``method``/``radius`` [m]/``viscosity`` [Pa s]/``estimator_options`` go to
    :func:`mpsshear.wall_shear`. ``region`` (``{"x": (lo, hi), ...}`` [m], see :mod:`mpsshear.region`)
    restricts the summary, the error table and the drag to the wall points inside it; the
    per-particle results still cover every wall. ``jobs``/``scheduler``/``client`` (a
    ``distributed.Client``) choose dask execution (see :func:`run_snapshots`). ``profile_times`` [s]:
    the snapshots (nearest) shown in the velocity-profile figure (default: up to 4 spread over the
    run; the particle map, shear along the wall and render show the last of them). ``quiet``: the
    per-snapshot warnings (and skipped snapshots) are not repeated one by one but counted in one
    warning at the end; every one of them is in ``attrs["warnings"]`` and report.md either way.
    Returns the results Dataset (wall-shear variables with dims ``time``, ``wall``, ``axis`` plus
    ``drag_force``/``torque`` with dim ``body``); its attrs hold ``output_dir`` (when written),
    ``skipped``, ``warnings`` and ``analysis_seconds``.
    """
    from mpsshear.analysis import drag_balance, outputs
    from mpsshear.forces import drag

    started = _time.perf_counter()
    path = Path(path)
    region = None if region is None else check_region(region)  # its axes against the data's: below
    if not path.exists():
        raise InputError(f"{path}: no such file or folder; give a snapshot folder, a .pvd series or a snapshot file")
    out_dir = (outputs.check_out(out) if out is not None else outputs.default_out(path)) if write else None
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        refs, case_dict, stated = resolve(path, case=case, case_overrides=case_overrides, schema=schema, times=times)
    for warning in said:  # given on, and the case's own kept for the report (the snapshots do not repeat them)
        messages.tell(warning.message, stacklevel=2)
    case_notes = [str(w.message) for w in said if issubclass(w.category, CaseWarning)]
    _require_viscosity(path, case_dict, viscosity)
    options = dict(estimator_options or {})
    if method:
        options["method"] = method
    if radius is not None:
        options["radius"] = float(radius)
    if viscosity is not None:
        options["viscosity"] = float(viscosity)

    with outputs.held(out_dir):
        outcomes = run_snapshots(refs, case_dict, options, jobs=jobs, scheduler=scheduler, client=client)
        good = [o for o in outcomes if o.result is not None]
        skipped = [o.skip for o in outcomes if o.skip]
        if not good:  # one line, not one warning per snapshot first: the same cause is usually in every one
            first = skipped[0] if skipped else "no snapshot"
            more = f"; {len(skipped) - 1} more skipped" if len(skipped) > 1 else ""
            raise InputError(f"{path}: no snapshot could be analysed ({first}{more}); check the files or the case")
        notes = case_notes + _report_warnings(outcomes, skipped, quiet=quiet)
        result = combine([o.result for o in good])
        if not result.sizes.get("wall", 0):  # every table, figure and total would be of nothing
            raise InputError(f"{path}: no wall particle faces the fluid in any snapshot, so nothing was estimated: "
                             "check the kinds (--kinds or the case's 'kinds': fluid, wall and dummy codes)")
        if region is not None:
            region = check_region(region, axes=[str(a) for a in result["axis"].values])
        result = merge_totals(result, drag(result, case_dict, region=region))
        case_dict = place_reference_on_found_walls(case_dict, stated, result)
        result = _finish_attrs(result, path, case_dict, options, skipped, region)
        verdict = drag_balance.check(result, case_dict)
        result = drag_balance.attach(result, verdict)
        if verdict and verdict["status"] == "contradicted":
            notes.append(f"{path}: {verdict['message']}")
            messages.tell(notes[-1], stacklevel=2)
        sources = list(dict.fromkeys(o.time_source for o in good if o.time_source))
        result.attrs["time_source"] = "+".join(sources) if sources else "file"
        result.attrs["analysis_seconds"] = float(sum(o.seconds for o in good))
        result.attrs["warnings"] = json.dumps(notes)
        if not write:
            return result
        outputs.write_outputs(out_dir, result, case_dict, refs=[refs[o.index] for o in good], figures=figures,
                              profile_times=profile_times, facts={"path": str(path), "skipped": skipped,
                                                                  "started": started})
    result.attrs["output_dir"] = str(out_dir)
    return result


def _report_warnings(outcomes, skipped: list[str], *, quiet: bool) -> list[str]:
    """The distinct per-snapshot warnings (with how many snapshots gave each), given as warnings one by
    one, or with ``quiet`` counted in one; returned for the report."""
    counts: dict[str, int] = {}
    for outcome in outcomes:
        for message in outcome.warnings:
            counts[message] = counts.get(message, 0) + 1
    notes = [f"{m} (in {n} snapshots)" if n > 1 else m for m, n in counts.items()]
    if quiet and (skipped or notes):
        messages.tell(f"{len(skipped)} snapshot(s) skipped and {len(notes)} distinct per-snapshot warning(s), "
                      "silenced by --quiet: they are listed in report.md (and the result's attrs)", stacklevel=3)
    elif not quiet:
        for message in [f"skipped snapshot {reason}" for reason in skipped] + notes:
            messages.tell(message, stacklevel=3)
    return notes


def resolve(path: Path, *, case=None, case_overrides=None, schema=None, times=None):
    """The snapshot refs under ``path``, the case dict to use (file, found, flags laid over) and the
    reference keys as stated (before defaults).

    The snapshots are listed once, with the final case (its ``kinds`` choose the solver table),
    so the reader's warnings about the folder are given once. The reference flow's unstated
    wall positions come from the declared walls (see :mod:`mpsshear.analysis.reference`).
    """
    from mpsshear import io
    from mpsshear.analysis.reference import place_reference, stated_reference
    from mpsshear.case import load_case, resolve_case

    found = resolve_case(case, path)  # the case given, else the case.json beside the data; its warnings here
    stated = ((case_overrides or {}).get("reference") or stated_reference(case, path, found)) if (
        case_overrides or found) else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)  # the same case again: warned about once, above
        if case_overrides:
            merged = case_flags.merge_case(found, case_overrides)
            if "dimension" not in merged:
                merged["dimension"] = _data_dimension(path, found, schema)
            found = load_case(_placed(path, merged, stated, schema, times))
        found = _placed(path, found, stated, schema, times)
        refs = io.list_snapshots(path, case=found, schema=schema, times=times)
    if not refs:
        raise InputError(f"{path}: no snapshots found; give a folder with snapshot files (.vtu, .vtk, .vtp, .pvd, ...)")
    return refs, found, stated


def _placed(path: Path, case: dict | None, stated: dict, schema, times) -> dict | None:
    """:func:`~mpsshear.analysis.reference.place_reference`, whose disagreement between the reference and
    the declared walls is said only after the walls were checked against the first snapshot's particles:
    walls declared in the wrong place are the first cause (blamed on the reference's y0, then its height)."""
    from mpsshear import io
    from mpsshear.analysis.reference import place_reference
    from mpsshear.case import load_case
    from mpsshear.estimators import wall_shear

    try:
        return place_reference(case, stated)
    except CaseError as disagreement:
        try:
            first = io.list_snapshots(path, case=load_case(case), schema=schema, times=times)[:1]
            if first:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    wall_shear(io.read_snapshot(first[0]), case=load_case(case), method="quadratic")
        except MpsshearError as error:
            raise error from None
        except Exception:  # noqa: BLE001 - the particles could not be checked: the reference's error stands
            pass
        raise disagreement from None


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
    warnings: list[str] = dataclasses.field(default_factory=list)  # what the snapshot's read and fit warned


def analyse_snapshot(ref, case: dict | None, options: dict, index: int = 0, spacing_check: bool = True) -> Outcome:
    """Read one snapshot (``SnapshotRef``) and estimate its wall shear; runs on dask workers too.

    A snapshot that cannot be read (damaged file) is an Outcome with ``skip`` set; an estimator
    error on a readable snapshot is re-raised (it would be the same on every snapshot). The
    warnings the snapshot gives are recorded in the Outcome (so dask workers' warnings reach the
    user too), not shown here.
    """
    from mpsshear import io
    from mpsshear.estimators import wall_shear

    label = ", ".join(getattr(ref, "files", ()) or ()) or str(ref)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", CaseWarning)  # the case's own warnings were given once, by resolve
        try:
            ds = io.read_snapshot(ref)
        except (InputError, OSError, ValueError, KeyError) as error:
            reason = str(error) if label in str(error) else f"{label}: {error}"
            return Outcome(index, getattr(ref, "time", None), None, reason, 0.0)
        t0 = _time.perf_counter()
        shear = wall_shear(ds, case=case, **options, spacing_check=spacing_check).load()
        seconds = _time.perf_counter() - t0
    said = list(dict.fromkeys(str(w.message) for w in caught))
    return Outcome(index, float(shear["time"].values[0]), shear, None, seconds, ds.attrs.get("time_source"), said)


def run_snapshots(refs, case, options, *, jobs=None, scheduler=None, client=None) -> list[Outcome]:
    """Analyse every ref, serially or on dask; the outcomes in time order (then file order).

    Dask is used with ``client`` (an existing ``distributed.Client``), ``scheduler`` (an address)
    or ``jobs > 1`` (a LocalCluster of that many worker processes); otherwise the loop is serial.
    Each task reads and estimates its own snapshot and returns the small per-snapshot result.
    """
    # the first snapshot that reads is analysed here, with the declared spacing checked against its
    # particles (once per analysis: the spacing does not change, and a damaged first file does not skip
    # the check); the rest without that check
    outcomes = []
    for i, ref in enumerate(refs):
        outcomes.append(analyse_snapshot(ref, case, options, i))
        if outcomes[-1].result is not None:
            break
    start = len(outcomes)
    if client is not None or scheduler or (jobs and jobs > 1):
        outcomes += _run_dask(refs, case, options, start, jobs=jobs, scheduler=scheduler, client=client)
    else:
        outcomes += [analyse_snapshot(ref, case, options, i, spacing_check=False) for i, ref in
                     enumerate(progress.progress(refs[start:], total=len(refs) - start, desc="snapshots"), start)]
    return _skip_duplicate_times(sorted(outcomes, key=lambda o: (math.inf if o.time is None else o.time, o.index)), refs)


def _skip_duplicate_times(outcomes: list[Outcome], refs) -> list[Outcome]:
    """The rule of :func:`mpsshear.io.iter_snapshots`: of snapshots read with the same time (e.g. a
    repeated FieldData TimeValue), the first in file order is kept, the later ones are skipped."""
    seen: dict[float, str] = {}
    out = []
    for o in outcomes:
        if o.result is not None:
            file = refs[o.index].files[0]
            if o.time in seen:
                reason = (f"{file}: the same time {o.time:g} as {seen[o.time]} (a duplicate time step); "
                          "remove one of them")
                o = Outcome(o.index, o.time, None, reason, 0.0, o.time_source)
            else:
                seen[o.time] = file
        out.append(o)
    return out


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
        # the workers' own logs stay off the console (CRITICAL only): a task's failure reaches us through
        # its future, and on a busy machine a worker's last heartbeat during shutdown logs an ERROR
        # ("Failed to communicate with scheduler during heartbeat") that says nothing about the results
        cluster = LocalCluster(n_workers=int(jobs or 1), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=50)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _run_dask(refs, case, options, start: int = 0, *, jobs=None, scheduler=None, client=None) -> list[Outcome]:
    """The outcomes of ``refs[start:]`` on dask workers (without the spacing check, see run_snapshots)."""
    from distributed import as_completed

    if start >= len(refs):
        return []
    with (contextlib.nullcontext(client) if client is not None else dask_client(jobs=jobs, scheduler=scheduler)) as cl:
        futures = [cl.submit(analyse_snapshot, ref, case, options, i, False, pure=False)
                   for i, ref in enumerate(refs[start:], start)]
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

def _finish_attrs(result: xr.Dataset, path: Path, case: dict | None, options: dict, skipped: list[str],
                  region: dict | None) -> xr.Dataset:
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
    if region:
        result.attrs["region"] = json.dumps(region)
    result["time"].attrs.update(units="s", standard_name="time", long_name="time", axis="T")
    for name, var in result.variables.items():
        var.attrs.setdefault("long_name", name.replace("_", " "))
        if name in ("body",) or var.dtype.kind in "USO":
            continue
        var.attrs.setdefault("units", "1")
    return result


def skipped_snapshots(result: xr.Dataset) -> list[str]:
    """The ``"file: reason"`` of each snapshot the analysis skipped (``attrs["skipped"]``)."""
    raw = result.attrs.get("skipped", "[]")
    return json.loads(raw) if isinstance(raw, str) else list(raw)
