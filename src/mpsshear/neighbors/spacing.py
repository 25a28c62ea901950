"""The fluid's particle spacing (median nearest-neighbour distance) and its check against a declared one."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from mpsshear.datamodel import FLUID, case_of
from mpsshear.errors import EstimatorError
from mpsshear.neighbors.box import Box, column_max, column_min, finite_rows, make_box, take_rows
from mpsshear.neighbors.pairs import nearest_distance

#: the band of fluid_spacing / declared spacing accepted by :func:`check_spacing`: measured 1.000 on the
#: reference solver (t = 0 and t = 2 s), PySPH and JAX-SPH, 1.006-1.023 on SPlisHSPlasH (t = 1-2 s), 0.64-1.0
#: on the synthetic layouts (jitter up to 0.49 spacings: 0.64; relaxed 0.95); a spacing declared as half
#: the real one (SPH codes' particle radius) gives 2, twice the real one 0.5
SPACING_RATIO = (0.6, 1.5)
#: below this many fluid particles :func:`check_spacing` cannot judge (no nearest-neighbour distance). It
#: judges every larger snapshot (skipped below 100 fluid particles, a spacing 10x too large was blamed on
#: the periodic box by the next check), from :data:`SPACING_FULL_FLUID` on in the full band
SPACING_MIN_FLUID = 2
#: below this many fluid particles only a median distance below :data:`SPACING_SPARSE_LOW` spacings is a
#: contradiction (a spacing 10x too large: 0.1), else not judged (NaN): a few hand-placed particles may lie
#: farther apart than a full layout's, or a pair closer (the tests' sparse scenes: 0.4 spacings)
SPACING_FULL_FLUID = 100
SPACING_SPARSE_LOW = 0.2
#: above 4 times this many fluid particles :func:`check_spacing` measures in windows holding about this many
SPACING_SAMPLE = 20_000


def fluid_spacing(data, box: Box | None = None) -> float:
    """The particle spacing l0 [m] as the median nearest-neighbour distance of the FLUID particles.

    ``data`` is a snapshot Dataset of the data model (its first snapshot's ``kind == fluid``
    particles; ``box`` from its case's ``periodic`` entry when not given) or an (N, d) array of fluid
    positions [m]. Wall rows are not used: a solver's boundary particles may be packed closer or
    wider than the fluid (SPlisHSPlasH's lie 1.75 particle radii apart), and a spacing from them
    sizes every fit radius wrongly. Raises :class:`~mpsshear.errors.EstimatorError` when fewer than
    two finite fluid particles exist or the distance is not positive.
    """
    points, box = _fluid_points(data, box)
    if box is not None and np.any(box.periodic) and len(points) > 1:
        _check_box_fits(points, box, nearest_distance(points))
    spacing = nearest_distance(points, box=box) if len(points) > 1 else float("nan")
    if not (np.isfinite(spacing) and spacing > 0):
        raise EstimatorError(f"the particle spacing cannot be found from the fluid particles ({len(points)} with "
                             "finite positions): set 'spacing' (m) in the case or pass --spacing")
    return spacing


def check_spacing(data, spacing: float, source: str = "case", *, verdict_only: bool = False) -> float:
    """Refuse a declared particle ``spacing`` [m] that the fluid particles of ``data`` (as for
    :func:`fluid_spacing`) contradict (:func:`spacing_mismatch`). Returns the measured distance [m]
    (NaN with ``verdict_only`` where the windows measured first proved the spacing right)."""
    measured, told = spacing_mismatch(data, spacing, verdict_only=verdict_only)
    if told:
        raise EstimatorError(f"{source} spacing {spacing:.6g} m but {told}")
    return measured


def spacing_mismatch(data, spacing: float, *, verdict_only: bool = False) -> tuple[float, str | None]:
    """(the fluid's median nearest-neighbour distance [m], what is wrong or None): a declared ``spacing``
    [m] contradicts the fluid of ``data`` when their ratio lies outside :data:`SPACING_RATIO` (not judged,
    NaN, below :data:`SPACING_MIN_FLUID` fluid particles; below :data:`SPACING_FULL_FLUID` judged only
    under :data:`SPACING_SPARSE_LOW` spacings, else NaN). Measured without the periodic box (the seam's
    few particles do not move the median, and a wrong box, refused by its own check, would overlap them).
    Above 4 :data:`SPACING_SAMPLE` fluid particles the distance is measured in four windows around random
    fluid particles (0.1-0.16 s against 0.36-0.78 s for the whole query at 1e6). ``verdict_only``: the
    windows stop once those measured prove the pooled median inside the band whatever the others hold
    (the same verdict; the distance is then NaN); a contradiction is always measured in full."""
    points, _ = _fluid_points(data, Box(np.zeros(1), np.full(1, np.inf)))
    if len(points) < SPACING_MIN_FLUID:
        return float("nan"), None
    lo, hi = SPACING_RATIO
    if len(points) > 4 * SPACING_SAMPLE:
        # the windows' distances searched up to the band's top only: a median within it is exact, one
        # beyond it (inf) is measured again without the bound, for the message
        measured = _windowed_spacing(points, bound=hi * spacing * (1.0 + 1e-9),
                                     band=(lo * spacing, hi * spacing) if verdict_only else None)
        if verdict_only and np.isnan(measured):
            return measured, None
        if not np.isfinite(measured):
            measured = _windowed_spacing(points)
    else:
        measured = nearest_distance(points)
    if len(points) < SPACING_FULL_FLUID:  # a sparse set: only a gross contradiction
        if not (np.isfinite(measured) and measured < SPACING_SPARSE_LOW * spacing):
            return float("nan"), None
    if np.isfinite(measured) and not lo * spacing <= measured <= hi * spacing:
        return measured, (f"the fluid particles' median nearest-neighbour distance is {measured:.3g} m: set spacing "
                          "to the particle spacing (SPH codes' particle radius is half of it)")
    return measured, None


def _windowed_spacing(points: np.ndarray, windows: int = 4, seed: int = 0, bound: float = np.inf,
                      band: tuple | None = None) -> float:
    """The median nearest-neighbour distance [m] of ``points`` (N, d) [m], measured in ``windows`` boxes
    around random points, each sized to hold about :data:`SPACING_SAMPLE` points at the mean density
    of the bounding box; the distances of the inner half of each window (whose nearest neighbours lie
    inside it) are pooled. The whole query (:func:`nearest_distance`) when the windows hold too few.
    ``bound`` [m]: distances beyond it are not searched (inf): the median is exact where it is finite.
    ``band`` ``(low, high)`` [m]: NaN as soon as the windows measured prove ``low <= median <= high``
    (fewer values below ``low``, and above ``high``, than the median's rank allows, even if every value
    still to come fell there)."""
    n, dim = points.shape
    extent = column_max(points) - column_min(points)
    extent = np.where(extent > 0, extent, 1.0)
    half = 0.5 * extent * (SPACING_SAMPLE / n) ** (1.0 / dim)
    rng = np.random.default_rng(seed)
    chosen = []
    first = np.ascontiguousarray(points[:, 0])  # one contiguous copy of the column every window scans
    for centre in rng.choice(n, windows, replace=False):  # a loop over the few windows, not particles
        # one column over every point (O(N), a small constant), the others over the survivors only
        inside = np.flatnonzero(np.abs(first - first[centre]) <= half[0])
        for k in range(1, dim):  # a loop over axes
            inside = inside[np.abs(np.take(points[:, k], inside) - points[centre, k]) <= half[k]]
        local = take_rows(points, inside) - points[centre]
        inner = _within(local, 0.5 * half)
        if inner.sum() < 2 or len(local) < 100:
            continue
        chosen.append((local, inner))
    total = sum(int(inner.sum()) for _, inner in chosen)
    if total < 100:
        return nearest_distance(points)
    found, below, above, left = [], 0, 0, total
    first_rank, last_rank = (total + 1) // 2, total // 2 + 1  # the median's ranks (1-based) in the pool
    for local, inner in chosen:  # a loop over the few windows
        found.append(_inner_nearest(local, inner, 0.5 * half, 0.7 * half, bound))
        left -= len(found[-1])
        if band is not None and left:
            below += int(np.count_nonzero(found[-1] < band[0]))
            above += int(np.count_nonzero(~(found[-1] <= band[1])))
            if below + left < first_rank and above + left <= total - last_rank:
                return float("nan")
    return float(np.median(np.concatenate(found)))


def _within(local: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(n,) bool: the rows of ``local`` (n, d) inside the box ``|x_k| <= half_k`` (column by column)."""
    out = np.abs(local[:, 0]) <= half[0]
    for k in range(1, local.shape[1]):  # a loop over axes
        out &= np.abs(local[:, k]) <= half[k]
    return out


def _inner_nearest(local: np.ndarray, inner: np.ndarray, inner_half: np.ndarray, core_half: np.ndarray,
                   bound: float = np.inf) -> np.ndarray:
    """Distance (I,) [m] from each ``inner`` point of ``local`` (n, d) [m, centred on the window] to its nearest
    other point of ``local``. A tree over the core box of half-widths ``core_half`` (d,) only (about a third of
    the window's points in 3D): an inner point (within ``inner_half``) nearer to a core point than the core
    box's margin has its nearest there; the others (sparse or clustered data) are asked of the whole window.
    ``bound`` [m]: distances beyond it are inf (no point outside the core lies within the margin of an
    inner one, so where the bound is inside the margin an inf from the core is an inf of the window)."""
    core = _within(local, core_half)
    pts = local[inner]
    margin = float(np.min(core_half - inner_half))
    dist, _ = cKDTree(local[core], leafsize=32, balanced_tree=False, compact_nodes=False).query(
        pts, k=2, distance_upper_bound=bound)
    dist = dist[:, 1]
    unsure = np.flatnonzero(~(dist <= margin) & ~((dist == np.inf) & (bound <= margin)))
    if len(unsure):
        dist[unsure] = cKDTree(local, balanced_tree=False, compact_nodes=False).query(
            pts[unsure], k=2, distance_upper_bound=bound)[0][:, 1]
    return dist


def _fluid_points(data, box: Box | None):
    """The finite fluid positions (N, d) [m] of ``data`` and its box (see :func:`fluid_spacing`)."""
    if hasattr(data, "data_vars"):
        if box is None:
            case = case_of(data) or {}
            box = make_box(case.get("periodic"), int(data.sizes["axis"]))
        kind = _first_snapshot(data["kind"])
        points = take_rows(_first_snapshot(data["position"]), np.flatnonzero(kind == FLUID))
    else:
        points = np.asarray(data, dtype=float)
    if len(points):
        finite = finite_rows(points)
        if not finite.all():  # (a copy only where some row is not finite)
            points = points[finite]
    return points, box


def _first_snapshot(array) -> np.ndarray:
    """The values of a DataArray at its first time, as ``array.isel(time=0).values`` (the array's first
    row when time is its first dimension: no xarray selection)."""
    if array.dims and array.dims[0] == "time":
        return np.asarray(array.values)[0]
    return np.asarray(array.isel(time=0).values)


def _check_box_fits(points: np.ndarray, box: Box, spacing: float) -> None:
    """Refuse a periodic axis shorter than the fluid's extent (``points`` (N, d) [m], ``spacing`` the
    non-periodic median nearest distance [m]): wrapped, the particles would overlap and the spacing
    come out near zero, blamed on no axis."""
    for k in np.flatnonzero(box.periodic):
        lo, hi = float(box.lower[k]), float(box.lower[k] + box.length[k])
        low, high = float(points[:, k].min()), float(points[:, k].max())
        if low < lo - spacing or high > hi + spacing:
            name = "xyz"[k]
            raise EstimatorError(f"case periodic.{name} = [{lo:.6g}, {hi:.6g}] but the fluid particles span {name} = "
                                 f"{low:.6g} to {high:.6g}: set periodic.{name} (--periodic {name}=LO:HI) to the "
                                 "period of the data, or remove it if the flow is not periodic along "
                                 f"{name}")
