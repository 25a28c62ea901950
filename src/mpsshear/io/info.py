"""``mpsshear info PATH``: what a snapshot file, folder or ``.pvd`` holds.

Prints the format, the solver recognised, the number of snapshots, the time range, particle
counts per kind, the arrays with their shapes and the counts of NaN/inf. Snapshots are read one
at a time (no fluid/wall check: info describes, it does not judge).
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from mpsshear.datamodel import KIND_CODES
from mpsshear.io.series import iter_snapshots, list_snapshots


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", metavar="PATH", help="a snapshot file, a folder of snapshots, or a .pvd collection")
    parser.add_argument("--case", metavar="FILE", default=None, help="case metadata (JSON); default: case.json beside PATH")
    parser.add_argument("--schema", metavar="SOLVER", default=None, help="force a solver table (e.g. dualsphysics, pysph)")


def _nonfinite(values: np.ndarray) -> tuple[int, int]:
    if not np.issubdtype(values.dtype, np.floating):
        return 0, 0
    return int(np.count_nonzero(np.isnan(values))), int(np.count_nonzero(np.isinf(values)))


def describe(path, *, case=None, schema=None) -> list[str]:
    """The lines ``mpsshear info`` prints for ``path``."""
    refs = list_snapshots(path, case=case, schema=schema)
    times, totals, formats = [], [], set()
    kind_counts = {k: [] for k in KIND_CODES}
    bad: dict[str, list[int]] = {}
    first = None
    last_skipped: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for ds in iter_snapshots(path, case=case, schema=schema, check=False):
            if first is None:
                first = ds
            times.append(float(ds["time"].values[0]))
            totals.append(ds.sizes["particle"])
            formats.add(ds.attrs["source_format"])
            kind = ds["kind"].values
            for name, code in KIND_CODES.items():
                kind_counts[name].append(int(np.count_nonzero(kind == code)))
            for name, var in ds.data_vars.items():
                nan, inf = _nonfinite(var.values)
                entry = bad.setdefault(name, [0, 0])
                entry[0] += nan
                entry[1] += inf
            last_skipped = ds.attrs["skipped"]
    del caught
    def span(values):
        return f"{min(values)}" if min(values) == max(values) else f"{min(values)}..{max(values)}"

    lines = [
        f"path:       {path}",
        f"format:     {', '.join(sorted(formats))}",
        f"solver:     {first.attrs['solver']} (wall surface offset {first.attrs['wall_surface_offset_spacings']:g} spacings)",
        f"snapshots:  {len(times)} of {len(refs)} listed" + (f", {len(last_skipped)} skipped" if last_skipped else ""),
        f"time:       {min(times):g} .. {max(times):g} s (from {first.attrs['time_source']})",
        f"dimension:  {first.attrs['dimension']} (file axes {first.attrs['file_axes']})",
        f"particles:  {span(totals)} per snapshot: "
        + ", ".join(f"{name} {span(counts)}" for name, counts in kind_counts.items()),
        "arrays:     "
        + "; ".join(f"{name} {tuple(var.shape[1:])} {var.dtype}" for name, var in first.data_vars.items()),
    ]
    flagged = {name: v for name, v in bad.items() if v[0] or v[1]}
    lines.append(
        "non-finite: "
        + ("none" if not flagged else "; ".join(f"{name}: {v[0]} NaN, {v[1]} inf" for name, v in flagged.items()))
    )
    case_text = "none"
    if first.attrs.get("case"):
        from mpsshear.datamodel import case_of

        c = case_of(first)
        ref = c.get("reference") or {}
        case_text = f"dimension {c['dimension']}, {len(c.get('walls', []))} wall(s), reference {ref.get('flow', 'none')}"
    lines.append(f"case:       {case_text}")
    lines += [f"skipped:    {entry}" for entry in last_skipped]
    return lines


def main(args: argparse.Namespace) -> int:
    for line in describe(args.path, case=args.case, schema=args.schema):
        print(line)
    return 0
