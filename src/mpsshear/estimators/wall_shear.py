"""The orchestration of :func:`wall_shear`: the case, viscosity, spacing and radius checked, then per
snapshot the scene built (wall particles, or sample points of walls given as geometry:
:mod:`mpsshear.estimators.geometry_walls`), the method's estimate, the soft flags every method gets
(``under_resolved``, ``noise_dominated``), the scene's own flags, and the result Dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from mpsshear import particle_checks
from mpsshear.datamodel import AXES, case_of
from mpsshear.errors import EstimatorError
from mpsshear.estimators import noise, resolution, wall_pressure
from mpsshear.estimators import status as st
from mpsshear.estimators.auto_radius import AutoRadius
from mpsshear.estimators.geometry_walls import estimate_snapshot
from mpsshear.estimators.methods import DEFAULT_METHOD, method_module
from mpsshear.estimators.profile import parse_fallback
from mpsshear.estimators.scene import build_scene
from mpsshear.estimators.scene_checks import check_radius
from mpsshear.estimators.scene_flags import apply_scene_flags, wall_curvature
from mpsshear.neighbors import check_spacing, fluid_spacing, make_box, pairs_within

__all__ = ["wall_shear"]

_DEFAULT = object()


def _normalise_case(case, ds) -> dict:
    if case is None:
        case = case_of(ds)
    if isinstance(case, dict) and "dimension" not in case:
        case = {**case, "dimension": int(ds.sizes["axis"])}  # the data say it
    if isinstance(case, (str, Path)) or isinstance(case, dict):
        try:
            from mpsshear.case import load_case  # the case module validates and fills defaults
        except ImportError:
            load_case = None
        if load_case is not None:
            case = load_case(case)
        elif not isinstance(case, dict):
            case = json.loads(Path(case).read_text())
    return dict(case or {})


def _viscosity(case: dict, viscosity) -> float:
    if viscosity is None:
        viscosity = (case.get("fluid") or {}).get("viscosity")
    if viscosity is None:
        raise EstimatorError("the dynamic viscosity is unknown: pass wall_shear(..., viscosity=MU_IN_PA_S) "
                             "or set fluid.viscosity in the case file")
    viscosity = float(viscosity)
    if not (np.isfinite(viscosity) and viscosity > 0):
        raise EstimatorError(f"viscosity {viscosity!r} must be a positive dynamic viscosity in Pa s")
    return viscosity


def _spacing(case: dict, ds: xr.Dataset, box) -> float:
    spacing = case.get("spacing")
    if spacing:
        return float(spacing)
    # from the fluid (neighbors.fluid_spacing): boundary rows may be packed differently
    return fluid_spacing(ds, box)


def wall_shear(ds: xr.Dataset, *, case=None, viscosity=None, method: str | None = None, radius=None,
               radius_spacings=None, wall_offset=None, fallback=_DEFAULT, intercept=None,
               max_condition=None, neighbors=None, spacing=None, pressure_gradient=None,
               spacing_check: bool = True) -> xr.Dataset:
    """Wall shear stress at every wall particle facing the fluid, for every snapshot of ``ds``.

    Parameters
    ----------
    ds : snapshot Dataset of the data model (dims time, particle, axis), 2D or 3D.
    case : case dict or path (default: ``ds.attrs['case']``); walls, surfaces, motion, spacing,
        periodicity, viscosity.
    viscosity : dynamic viscosity [Pa s]; overrides the case's.
    method : one of :data:`METHODS` (default None: :data:`DEFAULT_METHOD`, ``"compatible"``, per wall
        particle ``quadratic`` where a term of its wall momentum balance is unknown, said once per wall in
        attrs ``balance_sources`` with the points ``ok``; given by name, ``"compatible"`` flags those points
        ``balance_unknown``). Every imposed balance is checked against the particles
        (:mod:`mpsshear.estimators.balance`): a contradicted wall is warned, gets ``quadratic`` and is
        flagged ``balance_unknown``.
    radius : search radius [m]; default the method's ``DEFAULT_RADIUS`` spacings (or
        ``radius_spacings`` spacings); ``"auto"``: chosen per body from the data among 1-2.25 times
        that radius (:mod:`mpsshear.estimators.auto_radius`; the chosen radius is the ``radius``
        variable, the criterion in attrs ``radius_auto``).
    wall_offset : [m] distance from the wall-particle centres to the wall surface, toward the fluid,
        for walls without a declared surface (default ``ds.attrs['wall_surface_offset_spacings']``
        spacings, else 0: the MPS convention).
    fallback : chain of ``"radius"`` / ``("radius", factor)`` / ``"constrained"`` steps for fits that
        fail (default: the method's ``DEFAULT_FALLBACK``; ``()`` for none).
    intercept : ``"free"`` (default) or ``"no_slip"`` for the regression methods.
    max_condition : fits with a larger condition number (of the design in distances / radius) are
        rank deficient, NaN (default :data:`mpsshear.estimators.profile.MAX_CONDITION`, 500, measured).
    neighbors : a callable like :func:`mpsshear.neighbors.pairs_within` to replace the search.
    spacing : particle spacing l0 [m] (default: the case's, else the median nearest-neighbour distance
        of the fluid particles, :func:`mpsshear.neighbors.fluid_spacing`).
    pressure_gradient : ``compatible`` only: ``"auto"`` (default), ``"field"`` or ``"periodic"``, where
        the tangential pressure gradient of the wall momentum balance comes from (see its module).
    spacing_check : a declared spacing (``spacing`` or the case's) is compared with the fluid's median
        nearest-neighbour distance (:func:`mpsshear.neighbors.check_spacing`); False where the caller has
        done so on another snapshot of the same run (the analysis: once, on the first that reads).

    Returns
    -------
    Dataset with dims ``time``, ``wall``, ``axis``: ``wall_shear_stress`` [Pa] and ``shear_rate``
    [1/s] (time, wall) signed along the tangent in 2D, (time, wall, axis) vectors in 3D; ``normal``,
    ``tangent``, ``position`` (the surface point) (time, wall, axis); ``body`` (str), ``particle``
    (index into ``particle``, -1 for padding), ``surface_element`` [m or m^2], ``n_neighbors``,
    ``condition``, ``std_error`` [1/s], ``status`` (CF flags, 0 = ok), ``radius`` [m] (time, wall);
    ``wall_pressure`` [Pa], ``wall_pressure_std`` and ``pressure_status`` (time, wall) for every method
    (:mod:`mpsshear.estimators.wall_pressure`; ``no_pressure`` without a pressure field).
    """
    explicit = method is not None  # the default says an unknown balance term once per wall, not per point
    method = DEFAULT_METHOD if method is None else method
    module = method_module(method)
    case = _normalise_case(case, ds)
    mu = _viscosity(case, viscosity)
    for name in ("position", "velocity", "kind"):
        if name not in ds:
            raise EstimatorError(f"the snapshot Dataset has no {name!r} variable: read it with mpsshear.io or build "
                                 "it with mpsshear.datamodel.snapshot_dataset")
    dim = int(ds.sizes["axis"])
    if dim == 3:
        _check_3d_extent(ds["position"].values)
    box = make_box(case.get("periodic"), dim)
    declared = spacing or case.get("spacing")
    spacing = float(spacing) if spacing else _spacing(case, ds, box)
    files = ds.attrs.get("files")  # a list of per-snapshot entries ("a.vtu + b.vtu"), or its JSON text
    files = json.loads(files) if isinstance(files, str) and files.startswith("[") else files
    files = [files] if isinstance(files, str) else files
    source = str(files[0]) if files else "snapshot"
    if declared and spacing_check:  # a declared spacing against the fluid particles
        check_spacing(ds, spacing, source=f"{source.split(' + ')[0]}: case", verdict_only=True)
    auto = isinstance(radius, str) and radius == "auto"
    if isinstance(radius, str) and not auto:
        raise EstimatorError(f"wall_shear radius {radius!r} is unknown: give a length in m or 'auto'")
    if auto and method == "wall_force":
        raise EstimatorError("wall_shear radius='auto' is for the fit methods; wall_force sums a kernel: give its radius")
    if radius is None or auto:
        radius = (radius_spacings if radius_spacings is not None else module.DEFAULT_RADIUS) * spacing
    radius = float(radius)
    if not radius > 0:
        raise EstimatorError(f"wall_shear radius {radius!r} must be a positive length in m")
    check_radius(radius, spacing)
    if wall_offset is None:
        wall_offset = float(ds.attrs.get("wall_surface_offset_spacings", 0.0)) * spacing
    fallback = module.DEFAULT_FALLBACK if fallback is _DEFAULT else (fallback or ())
    steps = parse_fallback(fallback)
    reach = radius * float(np.prod([f for name, f in steps if name == "radius"] or [1.0]))
    reach = max(reach, resolution.RADIUS * spacing)  # the under_resolved check's own fit
    reach = max(reach, getattr(module, "CHECK_REACH", 0.0) * radius)  # compatible's balance check
    fit_radius = radius
    if auto:
        fit_radius = AutoRadius(radius, spacing)
        reach *= float(max(fit_radius.candidates) / radius)
    # the largest surface-centred radius a scene's fits ask for of every wall point (the fit, each candidate
    # of "auto", the under_resolved check, the wall pressure, a method's own pressure fit): one search that
    # far per scene, the others its subsets (estimators/gather.py); a fallback's wider radius, or a fit
    # wider than this guess, searches afresh (the same samples: only the time is at stake)
    largest = float(max(fit_radius.candidates)) if auto else radius
    # (the wall pressure's reach only where there is a pressure to fit: a 2D strip without one searched 5.4 spacings)
    gather_reach = max(largest, resolution.RADIUS * spacing,
                       wall_pressure.largest_reach(dim, largest, spacing) if "pressure" in ds else 0.0)

    per_time = []
    # walls given as geometry (no wall particles, or a mesh) are estimated at surface sample points
    # (estimators/geometry_walls.py); wall particles go through build_scene
    said: set = set()  # each geometry-wall warning once per call
    for it in range(ds.sizes["time"]):
        snap = ds.isel(time=it)
        pressure = snap["pressure"].values if "pressure" in snap else None

        def estimate(sc, pressure=pressure):
            sc.gather_reach = gather_reach
            extra = {}
            if getattr(module, "USES_CONTEXT", False):
                extra["context"] = {"case": case, "viscosity": mu,
                                    "pressure": None if pressure is None else pressure[sc.fluid_particle],
                                    "pressure_gradient": pressure_gradient, "explicit": explicit,
                                    "source": source.split(" + ")[0]}
            # the soft flags every method gets from the data: under_resolved, then noise_dominated
            out = module.estimate(sc, radius=fit_radius, fallback=fallback, intercept=intercept,
                                  max_condition=max_condition, **extra)
            out = noise.flag(resolution.flag(sc, out))
            out = wall_pressure.attach(sc, out, None if pressure is None else pressure[sc.fluid_particle], radius)
            sc.samples_cache.clear()  # the shared samples' memory back before the next snapshot
            return out

        # particles the data cannot hold (mpsshear.particle_checks): copies merged, stray solids set aside
        kind_t, coarse = particle_checks.screen(snap["position"].values, snap["velocity"].values, snap["kind"].values,
                                                case, spacing=spacing, box=box, wall_offset=float(wall_offset),
                                                source=str(source), said=said,
                                                reach=reach + spacing + abs(float(wall_offset)))
        scene, out = estimate_snapshot(
            snap["position"].values, snap["velocity"].values, kind_t, case,
            build=lambda p, v, k, c: build_scene(p, v, k, c, spacing=spacing, box=box, search_radius=reach + spacing,
                                                 wall_offset=float(wall_offset), source=str(source),
                                                 neighbors=neighbors or pairs_within, said=said),
            estimate=estimate,
            method=method, spacing=spacing, box=box, radius=radius, search_radius=reach + spacing,
            neighbors=neighbors or pairs_within, said=said,
            frame_file=str(files[it]).split(" + ")[0] if isinstance(files, list) and it < len(files) else None)
        if coarse:  # positions stored too coarsely for any fit: no number is trusted
            out = {**out, "status": np.full(scene.n_walls, st.BAD_INPUT, np.int8),
                   "shear_rate": np.full_like(np.asarray(out["shear_rate"], float), np.nan),
                   "std_error": np.full_like(np.asarray(out["std_error"], float), np.nan)}
        per_time.append((scene, out))
    # the scene's own flags (off_surface, bad_input; no_curvature where nothing corrects a curved wall:
    # a particle-centred fit, as paper's, ignores the wall's curvature)
    spec = getattr(module, "SPEC", None)
    aware = spec is None or (spec.centre == "surface" and spec.curved)
    per_time = [(scene, apply_scene_flags(scene, out, curvature_aware=aware)) for scene, out in per_time]
    res = _result(ds, per_time, mu, dim, method, radius, case)
    res.attrs["wall_curvature"] = json.dumps(_curvature_summary(per_time))
    if auto:
        res.attrs["radius_mode"] = "auto"
        res["radius"].attrs.update(radius_mode="auto", long_name="search radius used, chosen per wall from the "
                                                                 "data (attrs radius_auto)")
        res.attrs["radius_auto"] = json.dumps([out.get("auto_report", {}) for _, out in per_time])
    return res


def _curvature_summary(per_time) -> dict:
    """:func:`~mpsshear.estimators.scene_flags.wall_curvature` over the snapshots (counts summed), and one
    warning line per wall with curving points whose curvature is not estimated."""
    import warnings

    total: dict = {}
    for scene, _ in per_time:
        for name, entry in wall_curvature(scene).items():
            if name not in total:
                total[name] = dict(entry)
                continue
            for key, value in entry.items():
                if isinstance(value, int):
                    total[name][key] = total[name].get(key, 0) + value
                else:
                    total[name].setdefault(key, value)
    for name, entry in total.items():
        if entry.get("unestimated") and "declared" not in entry:  # (a 3D mesh is flagged by geometry_walls)
            warnings.warn(f"wall {name!r}: {entry['unestimated']} facing wall points: {entry['reason']}", stacklevel=3)
    return total


def _check_3d_extent(position: np.ndarray) -> None:
    """Refuse 3D data whose particles all share one coordinate (time, particle, 3) [m]: their surface
    elements would be 3D areas of a 2D slice, a drag wrong by orders of magnitude."""
    pos = position.reshape(-1, position.shape[-1])
    # a strided sample first (O(sample), not O(N)): data spread on every axis of the sample (by more than
    # 1e-9 of its largest extent, a margin far above the refusal's 1e-12) pass on it alone; only a sample
    # (nearly) flat on some axis sends the whole array through, whose answer is the one given
    sample = pos[:: max(1, len(pos) // 4096)]
    sample = sample[np.isfinite(sample).all(axis=1)]
    if len(sample) >= 2:
        spread = sample.max(axis=0) - sample.min(axis=0)
        if np.all(spread > 1e-9 * float(spread.max())):
            return
    pos = pos[np.isfinite(pos).all(axis=1)]
    if len(pos) < 2:
        return
    extent = pos.max(axis=0) - pos.min(axis=0)
    for k in np.flatnonzero(extent <= 1e-12 * max(float(extent.max()), 1e-300)):
        raise EstimatorError(f"dimension 3 but every particle has {AXES[k]} = {pos[0, k]:g}: the data are 2D; "
                             "set dimension 2 (--dimension 2 or 'dimension': 2 in the case file)")


def _body_names(per_time, nt: int, nw: int) -> np.ndarray:
    """Body name (nt, nw) of every wall particle ("" for padding and bad rows), as a str array as wide
    as the longest name present (at least 1 character, as numpy gives for Python strings)."""
    tables = []
    width = 1
    for scene, _ in per_time:
        names = np.array([b.name for b in scene.bodies] + [""])  # index -1 (no body) -> ""
        present = np.zeros(len(names), bool)
        present[scene.body] = True
        width = max([width] + [len(n) for n in names[present]])
        tables.append(names)
    body = np.full((nt, nw), "", dtype=f"<U{width}")
    for it, ((scene, _), names) in enumerate(zip(per_time, tables)):
        body[it, :scene.n_walls] = names[scene.body]
    return body


def _extra_variables(per_time, nt: int, nw: int, dim: int) -> tuple[dict, dict]:
    """A method's own per-wall ``variables`` (tangential components: scalars in 2D, vectors in 3D), as
    Dataset variables, and its ``attrs`` (the last snapshot's)."""
    variables, extra_attrs = {}, {}
    names = dict.fromkeys(k for _, out in per_time for k in out.get("variables", {}))
    for name in names:
        vector = dim == 3 and any(np.ndim(out["variables"][name][0]) == 2 for _, out in per_time
                                  if name in out.get("variables", {}))
        arr = np.full((nt, nw, dim) if vector else (nt, nw), np.nan)
        attrs = {}
        for it, (scene, out) in enumerate(per_time):
            if name not in out.get("variables", {}):
                continue
            values, attrs = out["variables"][name]
            m = scene.n_walls
            if np.ndim(values) == 2:
                arr[it, :m] = np.einsum("mk,mkd->md", values, scene.tangents) if vector else values[:, 0]
            else:
                arr[it, :m] = values if not vector else values[:, None] * scene.normal
        variables[name] = (("time", "wall", "axis") if vector else ("time", "wall"), arr, attrs)
    for _, out in per_time:
        extra_attrs.update(out.get("attrs", {}))
    return variables, extra_attrs


def _result(ds, per_time, mu, dim, method, radius, case) -> xr.Dataset:
    """Pad the per-snapshot arrays to one ``wall`` dim and build the result Dataset."""
    nt = len(per_time)
    nw = max((s.n_walls for s, _ in per_time), default=0)
    axes = list(AXES[:dim])

    def full(shape, value, dtype=float):
        return np.full((nt, nw) + shape, value, dtype=dtype)

    rate = full((dim,), np.nan) if dim == 3 else full((), np.nan)
    std = full((), np.nan)
    normal, tangent, position = full((dim,), np.nan), full((dim,), np.nan), full((dim,), np.nan)
    body = _body_names(per_time, nt, nw)
    particle = full((), -1, dtype=np.int64)
    element, cond, radius_used = full((), np.nan), full((), np.nan), full((), np.nan)
    count = full((), 0, dtype=np.int64)
    status = full((), st.BAD_INPUT, dtype=np.int8)
    for it, (scene, out) in enumerate(per_time):
        m = scene.n_walls
        slope = out["shear_rate"]  # (m, d-1) along the tangents
        if dim == 2:
            rate[it, :m] = slope[:, 0]
            tangent[it, :m] = scene.tangents[:, 0]
            std[it, :m] = out["std_error"][:, 0]
        else:
            vec = np.einsum("mk,mkd->md", slope, scene.tangents)
            rate[it, :m] = vec
            mag = np.linalg.norm(vec, axis=1)
            direction = np.where((mag > 0)[:, None], vec / np.where(mag > 0, mag, 1)[:, None], scene.tangents[:, 0])
            tangent[it, :m] = direction
            std[it, :m] = np.sqrt(np.sum(out["std_error"] ** 2, axis=1))
        normal[it, :m] = scene.normal
        position[it, :m] = scene.point
        particle[it, :m] = scene.particle
        element[it, :m] = scene.element
        cond[it, :m] = out["condition"]
        count[it, :m] = out["n_neighbors"]
        status[it, :m] = out["status"]
        radius_used[it, :m] = out["radius"]
    vec_dims = ("time", "wall", "axis")
    sc_dims = ("time", "wall")
    extra, extra_attrs = _extra_variables(per_time, nt, nw, dim)
    rate_dims = vec_dims if dim == 3 else sc_dims
    res = xr.Dataset(
        {
            "wall_shear_stress": (rate_dims, mu * rate, {"units": "Pa", "long_name": "wall shear stress" + (
                " vector" if dim == 3 else ", signed along the tangent")}),
            "shear_rate": (rate_dims, rate, {"units": "s-1", "long_name": "wall shear rate t.(G - G_wall).n"}),
            "normal": (vec_dims, normal, {"units": "1", "long_name": "unit wall normal into the fluid"}),
            "tangent": (vec_dims, tangent, {"units": "1", "long_name": "unit wall tangent (n_y, -n_x) in 2D; "
                                                                           "shear direction in 3D"}),
            "position": (vec_dims, position, {"units": "m", "long_name": "point of the wall surface estimated"}),
            "body": (sc_dims, body, {"long_name": "wall (body) name from the case"}),
            "particle": (sc_dims, particle, {"units": "1", "long_name": "index into the snapshot's particle dim"}),
            "surface_element": (sc_dims, element, {"units": "m" if dim == 2 else "m2",
                                                   "long_name": "wall length (2D) or area (3D) per wall particle"}),
            "n_neighbors": (sc_dims, count, {"units": "1", "long_name": "fluid samples in the fit"}),
            "condition": (sc_dims, cond, {"units": "1", "long_name": "2-norm condition number of the scaled fit"}),
            "std_error": (sc_dims, std, {"units": "s-1", "long_name": "standard error of the shear rate from the "
                                                                       "residuals"}),
            "status": (sc_dims, status, st.status_attrs()),
            "radius": (sc_dims, radius_used, {"units": "m", "long_name": "search radius used"}),
            **extra,
            **wall_pressure.result_variables(per_time, nt, nw),
        },
        coords={"time": ds["time"].values, "axis": axes},
    )
    res["time"].attrs.update(ds["time"].attrs)
    res.attrs.update(extra_attrs)
    res.attrs.update(method=method, radius=float(radius), viscosity=float(mu), dimension=dim,
                     case=json.dumps(case))
    return res
