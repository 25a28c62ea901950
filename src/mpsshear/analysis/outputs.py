"""What :func:`mpsshear.analyze` writes into its output folder, through one
:class:`mpsshear.report.atomic.RunFolder` (staged, committed at the end, marker last):
``shear.nc``, ``summary.csv``, ``errors.csv``, the figures and ``report.md``."""

from __future__ import annotations

import os
import time as _time
import warnings
from datetime import datetime, timezone
from pathlib import Path

import xarray as xr

from mpsshear.analysis.plots import make_figures
from mpsshear.analysis.tables import error_table, summary_table

DEFAULT_OUT_ROOT = "mpsshear-out"


def default_out(path: str | os.PathLike) -> Path:
    """``./mpsshear-out/<name>``: the folder name of PATH, or the file stem of a single file."""
    p = Path(path).resolve()
    name = p.name if p.is_dir() else p.stem
    return Path(DEFAULT_OUT_ROOT) / (name or "snapshots")


def write_outputs(out_dir: Path, result: xr.Dataset, case: dict | None, *, refs: list, figures: bool,
                  profile_times, facts: dict) -> Path:
    """Write every output of one analysis into ``out_dir``; return it.

    ``refs``: the snapshot refs of the result's times (the figures re-read some); ``facts``: ``path``,
    ``skipped`` and ``started`` (a ``time.perf_counter()`` value) for the marker and report.md.
    """
    from mpsshear.report import atomic, markdown

    summary = summary_table(result)
    errors = error_table(result, case) if (case or {}).get("reference") else None
    for note in list(errors.attrs.get("notes", [])) if errors is not None else []:
        warnings.warn(note, stacklevel=3)
    with atomic.RunFolder(out_dir) as run:
        atomic.write_netcdf(run.path("shear.nc"), result)
        atomic.write_csv(run.path("summary.csv"), summary)
        if errors is not None:
            atomic.write_csv(run.path("errors.csv"), errors)
        made = (make_figures(run, result, refs, case, times=profile_times) if figures
                else {"figures": [], "notes": []})
        facts = {
            "path": facts["path"],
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
