"""The snapshot data model of DESIGN.md, in one place.

A snapshot series is an ``xarray.Dataset`` with dims ``time``, ``particle``, ``axis``:
``position(time, particle, axis)`` [m], ``velocity(time, particle, axis)`` [m/s],
``kind(time, particle)`` (small ints, CF ``flag_values``/``flag_meanings``), and any other arrays
found (``pressure`` [Pa], ``density`` [kg/m^3], ``particle_id``...). Dataset attrs: ``source_format``,
``solver``, ``dimension``, ``time_source`` and, when known, ``case`` (the case metadata as a JSON
string, so that the Dataset can be written to NetCDF as it is).
"""

from __future__ import annotations

import json
from typing import Mapping

import numpy as np
import xarray as xr

AXES = ("x", "y", "z")

#: Particle kinds and their integer codes in ``kind``.
KIND_CODES = {"fluid": 0, "wall": 1, "dummy": 2, "other": 3}
FLUID, WALL, DUMMY, OTHER = (KIND_CODES[k] for k in ("fluid", "wall", "dummy", "other"))

#: Units and long names of the variables the data model knows.
VARIABLE_META = {
    "position": ("m", "particle position"),
    "velocity": ("m s-1", "particle velocity"),
    "pressure": ("Pa", "pressure"),
    "density": ("kg m-3", "mass density"),
    "particle_id": ("1", "particle identifier"),
    "kind": ("1", "particle kind"),
    "mass": ("kg", "particle mass"),
    "number_density": ("1", "MPS particle number density"),
}


def flag_attrs(codes: Mapping[str, int], long_name: str) -> dict:
    """CF ``flag_values``/``flag_meanings`` attributes of a variable holding the int8 ``codes``."""
    return {
        "flag_values": np.array(list(codes.values()), dtype=np.int8),
        "flag_meanings": " ".join(codes),
        "units": "1",
        "long_name": long_name,
    }


def kind_attrs() -> dict:
    """CF flag attributes of the ``kind`` variable."""
    return flag_attrs(KIND_CODES, "particle kind")


def snapshot_dataset(
    position: np.ndarray,
    velocity: np.ndarray,
    kind: np.ndarray,
    time: float,
    *,
    arrays: Mapping[str, np.ndarray] | None = None,
    attrs: Mapping | None = None,
    case: Mapping | None = None,
) -> xr.Dataset:
    """Build a one-snapshot Dataset (``time`` of length 1) in the data model.

    ``position`` and ``velocity`` are (N, d) with d = 2 or 3; ``kind`` is (N,) of KIND_CODES;
    ``arrays`` holds other per-particle arrays, (N,) or (N, d); ``time`` is in seconds.
    """
    position = np.asarray(position, dtype=float)
    n, dim = position.shape
    axes = list(AXES[:dim])
    data_vars = {
        "position": (("time", "particle", "axis"), position[None]),
        "velocity": (("time", "particle", "axis"), np.asarray(velocity, dtype=float).reshape(n, dim)[None]),
        "kind": (("time", "particle"), np.asarray(kind, dtype=np.int8).reshape(n)[None]),
    }
    for name, value in (arrays or {}).items():
        value = np.asarray(value)
        if value.ndim == 1:
            data_vars[name] = (("time", "particle"), value[None])
        elif value.ndim == 2 and value.shape[1] == dim:
            data_vars[name] = (("time", "particle", "axis"), value[None])
        else:
            data_vars[name] = (("time", "particle", f"{name}_component"), value.reshape(n, -1)[None])
    ds = xr.Dataset(data_vars, coords={"time": [float(time)], "axis": axes})
    ds["time"].attrs.update(units="s", long_name="time")
    set_variable_meta(ds)
    ds.attrs["dimension"] = dim
    ds.attrs.update(attrs or {})
    if case is not None:
        ds.attrs["case"] = json.dumps(case)
    return ds


def set_variable_meta(ds: xr.Dataset) -> xr.Dataset:
    """Attach ``units``/``long_name`` (and CF flags on ``kind``) to every known variable, in place."""
    for name, var in ds.data_vars.items():
        if name == "kind":
            var.attrs.update(kind_attrs())
        elif name in VARIABLE_META:
            units, long_name = VARIABLE_META[name]
            var.attrs.setdefault("units", units)
            var.attrs.setdefault("long_name", long_name)
        else:
            var.attrs.setdefault("units", "unknown")
            var.attrs.setdefault("long_name", name)
    return ds


def case_of(ds: xr.Dataset) -> dict | None:
    """The case metadata stored on a Dataset (``attrs['case']``, a JSON string), or None."""
    raw = ds.attrs.get("case")
    if raw is None:
        return None
    return json.loads(raw) if isinstance(raw, str) else dict(raw)


#: ``time_source`` values of snapshots whose time is not physical (the file number, or nothing)
UNPHYSICAL_TIME_SOURCES = ("file_number", "none")


def times_are_physical(ds: xr.Dataset) -> bool:
    """False when any snapshot's time is its file number or missing (``attrs['time_source']``,
    sources joined by ``+``); a dataset without the attribute is taken as physical."""
    sources = str(ds.attrs.get("time_source", "file")).split("+")
    return not any(s in UNPHYSICAL_TIME_SOURCES for s in sources)
