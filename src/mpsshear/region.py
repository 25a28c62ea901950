"""A box region of space that restricts summaries, error tables and drag to the wall points inside it.

A region is a dict of closed intervals per axis, ``{"x": (4.0, 7.5)}`` or ``{"x": (4, 7.5), "y": (0, 1)}``
[m]; axes it does not name are unbounded. On the command line: ``--region x=4:7.5[,y=0:1]``.
"""

from __future__ import annotations

import json
import math

import numpy as np

from mpsshear.errors import InputError

AXES = ("x", "y", "z")
GRAMMAR = "AXIS=LO:HI[,AXIS=LO:HI] with AXIS x, y or z and LO < HI in m, e.g. x=4:7.5,y=0:1"


def parse_region(text: str) -> dict[str, tuple[float, float]]:
    """``"x=4:7.5,y=0:1"`` -> ``{"x": (4.0, 7.5), "y": (0.0, 1.0)}``; a malformed text is an InputError."""
    region: dict[str, list[str]] = {}
    for item in (part.strip() for part in str(text).split(",")):
        axis, eq, interval = item.partition("=")
        lo, colon, hi = interval.partition(":")
        if not eq or not colon or axis.strip() in region:
            raise InputError(f"--region {text!r}: expected {GRAMMAR}")
        region[axis.strip()] = [lo, hi]
    return check_region(region, source=f"--region {text!r}")


def check_region(region, *, axes=AXES, source: str | None = None) -> dict[str, tuple[float, float]]:
    """``region`` (a dict axis -> (lo, hi)) validated against ``axes`` (the data's axis names) as floats."""
    source = source or f"region {region!r}"
    if not isinstance(region, dict) or not region:
        raise InputError(f"{source}: give a dict of intervals such as {{'x': (4, 7.5)}} ({GRAMMAR})")
    out = {}
    for axis, bounds in region.items():
        if axis not in axes:
            raise InputError(f"{source}: axis {axis!r} is not an axis of the data ({', '.join(axes)}); {GRAMMAR}")
        try:
            lo, hi = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise InputError(f"{source}: the interval of {axis} is not two numbers; expected {GRAMMAR}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"{source}: the interval of {axis} needs finite LO < HI; expected {GRAMMAR}")
        out[axis] = (lo, hi)
    return out


def region_mask(position: np.ndarray, axis_names, region: dict | None) -> np.ndarray:
    """True where ``position`` (..., d) [m] lies inside ``region`` (bounds included); all True without a
    region; False for non-finite positions (padding)."""
    names = [str(a) for a in axis_names]
    inside = np.isfinite(position).all(axis=-1)
    for axis, (lo, hi) in (region or {}).items():
        coordinate = position[..., names.index(axis)]
        with np.errstate(invalid="ignore"):
            inside &= (coordinate >= lo) & (coordinate <= hi)
    return inside


def region_of(attrs: dict) -> dict | None:
    """The region stored in a result's attrs (``attrs["region"]``, JSON), or None."""
    raw = attrs.get("region")
    if not raw:
        return None
    region = json.loads(raw) if isinstance(raw, str) else raw
    return {axis: tuple(bounds) for axis, bounds in region.items()} or None


def describe(region: dict) -> str:
    """``x=4:7.5,y=0:1``: the region as the command line writes it."""
    return ",".join(f"{axis}={lo:g}:{hi:g}" for axis, (lo, hi) in region.items())
