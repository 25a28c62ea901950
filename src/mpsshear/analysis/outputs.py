"""What :func:`mpsshear.analyze` writes into its output folder, through one
:class:`mpsshear.report.atomic.RunFolder` (staged, committed at the end, marker last):
``shear.nc``, ``summary.csv``, ``errors.csv``, the figures and ``report.md``."""

from __future__ import annotations

import contextlib
import os
import time as _time
from datetime import datetime, timezone
from pathlib import Path

import xarray as xr

from mpsshear import messages
from mpsshear.analysis.paraview import write_paraview
from mpsshear.analysis.plots import make_figures
from mpsshear.analysis.tables import error_table, summary_table
from mpsshear.errors import InputError

DEFAULT_OUT_ROOT = "mpsshear-out"


def default_out(path: str | os.PathLike) -> Path:
    """``./mpsshear-out/<name>``: the name of the folder PATH, or of the file PATH with its suffix
    (``run/`` -> ``run``, ``run.pvd`` -> ``run.pvd``), so that the two never share a folder."""
    return Path(DEFAULT_OUT_ROOT) / (Path(path).resolve().name or "snapshots")


def check_out(out: str | os.PathLike) -> Path:
    """``out`` as a folder an analysis can write into; an InputError naming the problem otherwise
    (empty, a file, under a file, not writable)."""
    if not str(out).strip():
        raise InputError("--out '': give an output folder (or leave --out out for ./mpsshear-out/<name of PATH>)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder; give a folder (new, or one of an earlier analysis)")
    above = out
    while not above.exists():
        above = above.parent
    if not above.is_dir():
        raise InputError(f"--out {out}: {above} is a file, so no folder can be made under it; give another --out")
    if not os.access(above, os.W_OK | os.X_OK):
        raise InputError(f"--out {out}: {above} is not writable by this user; give another --out")
    return out


@contextlib.contextmanager
def held(out_dir: Path | None):
    """The output folder locked for this run (nothing when ``out_dir`` is None: no outputs)."""
    from mpsshear.report import atomic

    with contextlib.ExitStack() as stack:
        if out_dir is not None:
            try:
                stack.enter_context(atomic.folder_lock(out_dir))
            except OSError as error:
                raise cannot_write(out_dir, error) from None
        yield out_dir


def cannot_write(out_dir: Path, error: OSError) -> InputError:
    """The one-line error for an OSError while the output folder is made or written."""
    where = f": {error.filename}" if error.filename else ""
    return InputError(f"--out {out_dir}: cannot write ({error.strerror or error}{where}); "
                      "check the folder, its permissions and the free space")


def _say_what_is_replaced(out_dir: Path, input_path: str) -> None:
    from mpsshear.report import atomic

    old = atomic.read_marker(out_dir) or {}
    if old.get("input") and old["input"] != input_path:
        messages.tell(f"{out_dir}: replacing the analysis of {old['input']} (finished {old.get('finished', '?')}) "
                      f"by that of {input_path}; give --out to keep both", stacklevel=4)


def write_outputs(out_dir: Path, result: xr.Dataset, case: dict | None, *, refs: list, figures: bool,
                  profile_times, facts: dict) -> Path:
    """Write every output of one analysis into ``out_dir``; return it.

    ``refs``: the snapshot refs of the result's times (the figures re-read some); ``facts``: ``path``,
    ``skipped`` and ``started`` (a ``time.perf_counter()`` value) for the marker and report.md.
    """
    input_path = str(Path(facts["path"]).resolve())
    _say_what_is_replaced(out_dir, input_path)
    summary = summary_table(result)
    errors = error_table(result, case, summary=summary) if (case or {}).get("reference") else None
    for note in list(errors.attrs.get("notes", [])) if errors is not None else []:
        messages.tell(note, stacklevel=3)
    try:
        return _write(out_dir, result, case, summary, errors, refs=refs, figures=figures,
                      profile_times=profile_times, facts={**facts, "input": input_path})
    except OSError as error:
        raise cannot_write(out_dir, error) from None


def _write(out_dir, result, case, summary, errors, *, refs, figures, profile_times, facts) -> Path:
    from mpsshear.report import atomic, markdown

    with atomic.RunFolder(out_dir) as run:
        atomic.write_netcdf(run.path("shear.nc"), result)
        write_paraview(run, result)
        atomic.write_csv(run.path("summary.csv"), summary)
        if errors is not None:
            atomic.write_csv(run.path("errors.csv"), errors)
        made = (make_figures(run, result, refs, case, times=profile_times, summary=summary) if figures
                else {"figures": [], "notes": []})
        facts = {
            "path": facts["path"],
            "input": facts["input"],
            "method": result.attrs.get("method"),
            "radius": result.attrs.get("radius"),
            "snapshots": int(result.sizes["time"]),
            "skipped": facts["skipped"],
            "seconds": round(_time.perf_counter() - facts["started"], 3),
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
        atomic.write_text(run.path("report.md"), markdown.analysis_report(
            facts=facts, result=result, summary=summary, errors=errors, figures=made["figures"],
            notes=made["notes"], case=case))
        run.commit(facts)
    return out_dir
