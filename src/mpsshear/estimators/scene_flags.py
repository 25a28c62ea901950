"""The scene's own flags written into an estimate: off_surface, bad_input, surface_offset, no_curvature,
and the no-slip test of the methods that force zero relative velocity at the wall (``linear``)."""

from __future__ import annotations

import warnings

import numpy as np

from mpsshear.estimators import status as st
from mpsshear.estimators.gather import gather
from mpsshear.estimators.scene import NO_CURVATURE_MIN, Scene

__all__ = ["no_slip_test", "flag_no_slip", "curved_walls", "apply_scene_flags", "wall_curvature"]


#: :func:`no_slip_test`: the free intercept of a quadratic fit is this many standard errors from zero...
NO_SLIP_T = 8.0


#: ... and at least this fraction of the RMS relative velocity of the samples: the data contradict a
#: method that forces zero relative velocity at the declared surface (``linear``)
NO_SLIP_REL = 0.1


#: [spacings] the quadratic of :func:`no_slip_test` fits at least this far (three normal layers)
NO_SLIP_RADIUS = 3.6


def no_slip_test(scene: Scene, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Whether the data allow zero relative velocity at the declared wall surface, per wall particle.

    Fits ``u = a + b d + c d^2`` (free intercept, plain wall distance ``d``) to the samples within
    ``max(radius, NO_SLIP_RADIUS spacings)`` [m] of each wall particle's surface point (the fit needs
    three normal layers) and returns ``(t (M,), rel (M,))``: ``|a| / se(a)`` and ``|a|`` over the RMS
    relative velocity of the samples (vector norms in 3D); NaN where the fit is rank deficient or
    has no samples. Measured (synthetic, resolution 20-40; velocity noise 1 % of the peak): an effective
    no-slip point 0.57 spacing beyond the declared surface gives rel 0.25-0.31 and t 1e13-1e14 (noisy:
    t 14-23); fields that satisfy no-slip give t < 4.4 with noise and, without noise, rel < 1e-12,
    except where the quadratic does not describe the profile (a start-up boundary layer a few
    spacings thick: t 1e12, rel 0.054; Taylor-Couette rings: rel 0.01) -- hence both thresholds.
    """
    from mpsshear.estimators.lsq import batched_lstsq  # (lsq imports nothing of the scene)

    m = scene.n_walls
    r = max(float(radius), NO_SLIP_RADIUS * scene.spacing)
    samples = gather(scene, r, tangential=False)
    g, x, u = samples.wall, samples.d / r, samples.u
    design = np.empty((3, len(x))).T
    design[:, 0], design[:, 1], design[:, 2] = 1.0, x, x * x
    fit = batched_lstsq(g, design, u, m)
    c = np.zeros((m, 3))
    c[:, 0] = 1.0
    a, se = fit.contrast(c)
    a_norm, se_norm = np.linalg.norm(a, axis=1), np.linalg.norm(se, axis=1)
    u_rms = np.sqrt(np.bincount(g, np.sum(u * u, axis=1), m) / np.maximum(fit.count, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(se_norm > 0, a_norm / se_norm, np.where(a_norm > 0, np.inf, 0.0))
        rel = np.where(u_rms > 0, a_norm / u_rms, 0.0)
    usable = (fit.count >= 4) & (fit.condition <= 1e4)
    return np.where(usable, t, np.nan), np.where(usable, rel, np.nan)


def flag_no_slip(scene: Scene, out: dict, radius: float) -> dict:
    """``assumption_violated`` (NaN) where :func:`no_slip_test` says the relative velocity at the
    declared surface is not zero: ``t > NO_SLIP_T`` and ``rel > NO_SLIP_REL``. For methods that force
    it to zero (``linear``); a one-line warning gives the count."""
    t, rel = no_slip_test(scene, radius)
    hit = (t > NO_SLIP_T) & (rel > NO_SLIP_REL) & (np.asarray(out["status"]) < st.FAILED)
    if hit.any():
        out["status"] = np.where(hit, st.ASSUMPTION_VIOLATED, out["status"]).astype(np.int8)
        for key in ("shear_rate", "std_error"):
            out[key] = np.array(out[key], dtype=float, copy=True)
            out[key][hit] = np.nan
        warnings.warn(f"{int(hit.sum())} of {scene.n_walls} wall particles: the velocity at the declared wall "
                      f"surface is not the wall's (a free intercept {np.nanmedian(rel[hit]):.2g} of the velocity "
                      f"scale, {np.nanmedian(t[hit]):.3g} standard errors from zero): flagged assumption_violated; "
                      "use the default method (free intercept)", stacklevel=3)
    return out


def curved_walls(scene: Scene) -> np.ndarray:
    """(M,) bool: wall particles on a curved wall (a declared curved surface: cylinder, sphere; an
    estimated row with an osculating circle, an estimated 3D wall that curves)."""
    out = np.isfinite(scene.circle_radius)
    for b, body in enumerate(scene.bodies):
        if body.surface is not None and body.surface.curved:
            out |= scene.body == b
    if scene.curvature_uncorrected is not None:
        out |= scene.curvature_uncorrected
    return out


def apply_scene_flags(scene: Scene, out: dict, *, curvature_aware: bool = True) -> dict:
    """Write the scene's own flags into an estimator's per-wall output (``status`` (M,),
    ``shear_rate``/``std_error`` (M, d-1)): the hard ones of ``scene.flag`` (off_surface, bad_input;
    NaN there), the soft ``surface_offset`` of :func:`check_row_offset` and the soft ``no_curvature`` where the wall curves and nothing corrects for it (an
    estimated 3D wall; every curved wall when the method is not ``curvature_aware``, as ``paper``'s
    particle-centred fit)."""
    status = np.asarray(out["status"])
    if scene.surface_offset is not None and scene.surface_offset.any():
        soft = scene.surface_offset & (status < st.FAILED)
        out["status"] = status = np.where(soft, np.maximum(status, st.SURFACE_OFFSET), status).astype(np.int8)
    blind = curved_walls(scene) if not curvature_aware else scene.curvature_uncorrected
    if blind is not None and blind.any():
        soft = blind & (status < st.FAILED)
        out["status"] = status = np.where(soft, np.maximum(status, st.NO_CURVATURE), status).astype(np.int8)
    if scene.flag is None or not scene.flag.any():
        return out
    mine = scene.flag > 0
    out["status"] = np.where(mine, scene.flag, out["status"]).astype(np.int8)
    for key in ("shear_rate", "std_error"):
        out[key] = np.array(out[key], dtype=float, copy=True)
        out[key][mine] = np.nan
    return out


def wall_curvature(scene: Scene) -> dict:
    """How each wall's curvature enters the fits, per body name: ``{"declared": kind}`` for a declared
    surface (its own exact geometry), else the counts of its facing points fitted ``flat`` (no curvature
    measured), on an ``osculating_circle`` (2D), ``osculating_cylinder`` or ``osculating_sphere`` (3D),
    and ``unestimated``: curving, but neither cylinder- nor sphere-like (a saddle, a corner, a poor
    normal), fitted in flat coordinates and flagged ``no_curvature``; with a ``reason`` there."""
    out = {}
    round_ = np.isfinite(scene.sphere_radius) if scene.sphere_radius is not None else np.zeros(scene.n_walls, bool)
    circle = np.isfinite(scene.circle_radius)
    unestimated = scene.curvature_uncorrected if scene.curvature_uncorrected is not None else \
        np.zeros(scene.n_walls, bool)
    for b, body in enumerate(scene.bodies):
        mine = scene.body == b
        if body.surface is not None:
            out[body.name] = {"declared": body.surface.kind}
            if scene.dimension == 3 and (mine & (circle | round_)).any():  # a 3D mesh's fitted curvature
                out[body.name].update(osculating_cylinder=int((mine & circle).sum()),
                                      osculating_sphere=int((mine & round_).sum()))
            if (mine & unestimated).any():  # a curving 3D mesh (geometry_walls): true distances, no curvature terms
                out[body.name].update(unestimated=int((mine & unestimated).sum()),
                                      reason="a curving 3D mesh neither sphere- nor cylinder-like there (an edge, a "
                                             "corner, a saddle): true distances and foot frames, but no curvature "
                                             "terms in the fit; flagged no_curvature")
            continue
        counts = {"flat": int((mine & ~circle & ~round_ & ~unestimated).sum()),
                  ("osculating_circle" if scene.dimension == 2 else "osculating_cylinder"): int((mine & circle).sum()),
                  "osculating_sphere": int((mine & round_).sum()), "unestimated": int((mine & unestimated).sum())}
        if counts["unestimated"]:
            counts["reason"] = ("the wall curves there (largest principal curvature x search radius > "
                                f"{NO_CURVATURE_MIN}) but is neither cylinder- nor sphere-like, or its normals are "
                                "poor: fitted in flat coordinates, flagged no_curvature; declare its surface")
        out[body.name] = counts
    return out
