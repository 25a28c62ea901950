"""``mpsshear info PATH``: what a snapshot file, folder or ``.pvd`` holds, and what would be analysed.

Takes the case flags ``analyze`` takes (``--case``, ``--schema``, ``--times``, ``--kinds``,
``--spacing``, ``--wall-plane`` ...; :mod:`mpsshear.case_flags`) and prints the format, the
solver recognised, the number of snapshots, the time range (file numbers labelled as numbers),
particle counts per kind, the walls that will be used, the files set aside, the spacing that will
be used (the case's, else the median nearest-neighbour distance of the fluid), the arrays and the
counts of NaN/inf. Snapshots are read one at a time (no fluid/wall check: info describes).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

from mpsshear import case_flags, messages
from mpsshear.datamodel import KIND_CODES
from mpsshear.errors import CaseWarning
from mpsshear.io import table_choice
from mpsshear.io.series import iter_snapshots, list_snapshots


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", metavar="PATH", help="a snapshot file, a folder of snapshots, or a .pvd collection")
    case_flags.add_reading_arguments(parser)
    case_flags.add_arguments(parser)


def resolve(path, *, case=None, case_overrides=None, schema=None, times=None) -> dict | None:
    """The case a read of ``path`` uses: ``case`` (or the case.json beside the data) with the
    flag values ``case_overrides`` laid over it, validated; the dimension, when no case gives it,
    from the first readable snapshot."""
    from mpsshear.case import load_case, resolve_case
    from mpsshear.errors import MpsshearError

    found = resolve_case(case, Path(path))
    if not case_overrides:
        return found
    merged = case_flags.merge_case(found, case_overrides)
    if "dimension" not in merged:
        merged["dimension"] = 2
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a quiet look: the listing that follows warns once
            try:
                first = next(iter_snapshots(path, case=found, schema=schema, check=False, times=times))
                merged["dimension"] = int(first.attrs.get("dimension", 2))
            except (MpsshearError, OSError, ValueError, StopIteration):
                pass
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)  # the same case again: warned about once, above
        return load_case(merged)


def spacing_used(ds, case: dict | None) -> tuple[float, str]:
    """``(spacing [m], where from)``: the case's ``spacing``, else :func:`mpsshear.neighbors.fluid_spacing`
    of ``ds`` (the median nearest-neighbour distance of its first snapshot's fluid), as ``wall_shear`` uses.
    A case's spacing that the fluid contradicts (:func:`mpsshear.neighbors.spacing_mismatch`) is told so."""
    from mpsshear.errors import EstimatorError
    from mpsshear.neighbors import fluid_spacing, make_box, spacing_mismatch

    box = make_box((case or {}).get("periodic"), int(ds.sizes["axis"]))
    if case and case.get("spacing"):
        _, told = spacing_mismatch(ds, float(case["spacing"]))
        return float(case["spacing"]), f"from the case, but {told}; analyze refuses it" if told else "from the case"
    try:
        return fluid_spacing(ds, box=box), "median nearest-neighbour distance of the fluid"
    except EstimatorError:
        return float("nan"), "unknown: fewer than 2 fluid particles; give --spacing"


def _walls(case: dict | None, n_wall: int) -> str:
    walls = (case or {}).get("walls") or []
    if not walls and not n_wall:
        return "none declared and no wall particles: declare them (--wall-plane/--wall-cylinder or a case)"
    if not walls:
        return "none declared: the wall particles, surface estimated (give --wall-plane/--wall-cylinder or a case)"
    out = []
    for wall in walls:
        surface = wall.get("surface") or {}
        if "plane" in surface:
            plane = surface["plane"]
            out.append(f"{wall['name']} (plane through {plane['point']}, normal {[round(c, 6) for c in plane['normal']]})")
        elif "cylinder" in surface:
            cyl = surface["cylinder"]
            out.append(f"{wall['name']} (cylinder centre {cyl['center']}, radius {cyl['radius']:g})")
        else:
            out.append(f"{wall['name']} (surface estimated from its particles)")
    return "; ".join(out)


def _nonfinite(values: np.ndarray) -> tuple[int, int]:
    if not np.issubdtype(values.dtype, np.floating):
        return 0, 0
    return int(np.count_nonzero(np.isnan(values))), int(np.count_nonzero(np.isinf(values)))


def _time_line(times: list[float], source: str) -> str:
    if source in ("file_number", "none"):
        how = "give --times FILE for physical times" if source == "file_number" else "no time or number"
        return f"time:       none in the files: file numbers {min(times):g} .. {max(times):g} ({how})"
    return f"time:       {min(times):g} .. {max(times):g} s (from {source})"


def _choice(ds, schema) -> str:
    """Why the solver table was taken for the first snapshot read: the scores of
    :mod:`mpsshear.io.table_choice` on its files' arrays, or the ``--schema`` given."""
    from mpsshear.io import solvers
    from mpsshear.io.table_of import components_of, names_of

    if schema is not None:
        return f"{ds.attrs['solver']} (given with --schema)"
    files = tuple(ds.attrs["files"])
    ranked = solvers.rank_tables(names_of(files), Path(files[0]).name, components_of(files))
    text = table_choice.summary(ranked)
    if not text.startswith(ds.attrs["solver"]):  # no table (or a tie) and the case names the kinds
        return f"{ds.attrs['solver']} (the case's 'kinds' name the kind array; scores: {text})"
    return text


def describe(path, *, case=None, schema=None, case_overrides=None, times=None) -> list[str]:
    """The lines ``mpsshear info`` prints for ``path``."""
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        case = resolve(path, case=case, case_overrides=case_overrides, schema=schema, times=times)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CaseWarning)  # resolve warned about the case once
            refs = list_snapshots(path, case=case, schema=schema, times=times)
    for text in dict.fromkeys(str(w.message) for w in said):  # to the user (messages.tell), each once
        messages.tell(next(w.message for w in said if str(w.message) == text), stacklevel=2)
    values, totals, formats, sources = [], [], set(), []
    kind_counts = {k: [] for k in KIND_CODES}
    bad: dict[str, list[int]] = {}
    first = None
    last_skipped: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for ds in iter_snapshots(path, case=case, schema=schema, check=False, times=times):
            if first is None:
                first = ds
            values.append(float(ds["time"].values[0]))
            sources.append(ds.attrs["time_source"])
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

    def span(counts):
        return f"{min(counts)}" if min(counts) == max(counts) else f"{min(counts)}..{max(counts)}"

    source = sources[0] if len(set(sources)) == 1 else "mixed"
    spacing, spacing_from = spacing_used(first, case)
    lines = [
        f"path:       {path}",
        f"format:     {', '.join(sorted(formats))}",
        f"solver:     {first.attrs['solver']} (wall surface offset {first.attrs['wall_surface_offset_spacings']:g} spacings)",
        f"chosen:     {_choice(first, schema)}",
        f"snapshots:  {len(values)} of {len(refs)} listed" + (f", {len(last_skipped)} skipped" if last_skipped else "")
        + (f" ({len(values)} good)" if last_skipped else ""),
        _time_line(values, source),
        f"dimension:  {first.attrs['dimension']} (file axes {first.attrs['file_axes']})",
        f"particles:  {span(totals)} per snapshot: "
        + ", ".join(f"{name} {span(counts)}" for name, counts in kind_counts.items()),
        f"walls:      {_walls(case, max(kind_counts['wall']))}",
        f"spacing:    {spacing:.6g} m ({spacing_from})",
        "arrays:     "
        + "; ".join(f"{name} {tuple(var.shape[1:])} {var.dtype}" for name, var in first.data_vars.items()),
    ]
    flagged = {name: v for name, v in bad.items() if v[0] or v[1]}
    lines.append(
        "non-finite: "
        + ("none" if not flagged else "; ".join(f"{name}: {v[0]} NaN, {v[1]} inf" for name, v in flagged.items()))
    )
    case_text = "none"
    if case:
        ref = case.get("reference") or {}
        case_text = f"dimension {case['dimension']}, {len(case.get('walls', []))} wall(s), reference {ref.get('flow', 'none')}"
    lines.append(f"case:       {case_text}")
    lines += [f"set aside:  {Path(a.path).name} ({a.reason})" for a in refs.set_aside]
    lines += [f"skipped:    {entry}" for entry in last_skipped]
    return lines


def main(args: argparse.Namespace) -> int:
    overrides = case_flags.case_from_flags(args)
    for line in describe(args.path, case=args.case, schema=args.schema, case_overrides=overrides,
                         times=args.snapshot_times):
        print(line)
    return 0
