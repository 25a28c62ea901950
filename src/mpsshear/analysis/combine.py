"""Per-snapshot results into one: the body totals merged in, ``wall`` padded, concatenated along ``time``."""

from __future__ import annotations

import numpy as np
import xarray as xr

from mpsshear.estimators import status as st

#: in the merged results, the per-wall-particle body name (``body(time, wall)`` of the wall-shear
#: result) is renamed to this, because the body totals own the dimension ``body``
WALL_BODY = "wall_body"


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
    if name in ("status", "pressure_status"):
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
        return st.BAD_INPUT
    values = np.atleast_1d(status.attrs.get("flag_values", []))
    meanings = str(status.attrs.get("flag_meanings", "")).split()
    lookup = dict(zip(meanings, values.tolist()))
    return int(lookup.get("bad_input", max(values.tolist() or [st.BAD_INPUT])))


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
