"""The wall momentum balance checked against the particles (``compatible``'s terms, issue 22).

``compatible`` builds ``mu u_dd = dp/ds - rho g_s + rho a_s = F`` (PHYSICS.md section 6) into its fit:
the curvature of the profile at the wall is imposed, not measured. A wrong term (a body force with
its sign flipped, gravity along the wrong axis, a kinematic viscosity given as dynamic, lengths in
mm against SI terms) then gives a wrong number with every point ``ok``. This module measures the
curvature the particles show and compares it with the imposed one, per wall:

- the free fit ``u - F d^2 / (2 mu) = a + b d + c d^2 + e d^3`` (in ``compatible``'s variables:
  ``d / radius``, the cylinder variables on cylinders) around every wall point; ``c`` is the
  contradiction (measured minus imposed curvature term) and ``b`` the slope term. The cubic term
  keeps a developing (start-up) profile's third derivative out of ``c`` (the fourth vanishes at
  the wall under steady forcing, so ``c`` is biased only at O(d^3) relative);
- pooled per wall: ``Q = sum c / sum |b|`` with its noise from the fits' own standard errors,
  ``sigma_Q = sqrt(n_corr sum sigma_c^2) / sum |b|``; ``n_corr = (2 radius / spacing)^(dim - 1)``
  neighbouring fits share their samples, so they are counted as one (a bias shared by the whole
  wall is seen, which the per-point ``noise_dominated`` cannot see);
- the imposed curvature moves ``compatible``'s slope by about ``-BETA c`` (BETA = 0.51, measured on
  the exact steady channel at 3.6 spacings: flipped body force -18.3 % for ``Q`` = 0.36, doubled
  +9.2 % for 0.18); a wall is contradicted when ``|Q|`` exceeds ``K_NOISE`` standard errors AND its
  effect on the slope, ``BETA |Q|``, exceeds :data:`MAX_EFFECT`.

A contradicted wall gets ``quadratic`` (its curvature free) and the warning names the term and the
measured value: the balance ``F`` the particles show (``mu`` times the measured ``u_dd``) against the
imposed one, with the likely cause when their ratio is a unit factor (the density: a kinematic
viscosity given as dynamic; a power of 1000: lengths in mm or km against SI terms) or when the
imposed term has the wrong sign or is missing.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np

from mpsshear.estimators.profile import FitSpec, basis_cubic, fit_once

#: the check fits at these multiples of the method's radius: four parameters need five lattice layers (3.6 spacings:
#: 5.4 and 7.2 spacings)
FACTORS = (1.5, 2.0)
#: in 3D the check fits at most about this many points per wall (evenly strided): the pooled test needs a
#: sample, and its fits at 2 radii see 8 times the pairs (a/l0 = 10 sphere: 11 of 16 s with every point)
MAX_POINTS_3D = 200
#: in 2D at most this many (a long strip's 5e4 points per wall made the check 3x the whole quadratic fit; the
#: walls of the tests and the solver's scenes have 16-400 points, all checked): strided points share fewer
#: samples than neighbours do, so the pooled noise is if anything over-estimated
MAX_POINTS_2D = 2000
#: walls whose check fit's cubic term (at 1.5 radii) exceeds this fraction of its slope term are not checked:
#: a layer that thin is beyond the extrapolation (measured on the exact start-up channel, res 20: 0.31 at
#: t = 0.5 s, where the check is right; 0.47 at t = 0.25 s and 0.67 in the accel 10 m/s^2, t = 0.1 s layer,
#: where its truncation passed for a contradiction and quadratic, far worse there, would have replaced
#: compatible; steady profiles 0, whatever their terms)
MAX_CUBIC = 0.4
#: a contradiction is claimed only where the profile is this close to steady (its cubic term at most this fraction
#: of the slope term): a wrong term shows in a steady profile (cubic 0), while a developing layer's truncation
#: passed for one (the demo's Taylor-Couette start-up at t = 0.1 s: cubic 0.13, effect 5.4 %, then 2.3 % and
#: 0.6 % at 0.2 and 0.3 s as the layer grew); such a wall is said not checked, nothing flagged
MAX_CUBIC_CLAIM = 0.1
#: the power of the radius with which a developing profile's truncation grows in D (see check)
P = 2.5
#: walls whose shear times the radius is below this fraction of the largest fluid speed are not checked (a
#: front that has barely arrived: the start-up Couette channel's resting wall at t = 1 s, res 20)
MIN_SHEAR = 0.01
#: standard errors of the pooled contradiction beyond which it is not noise
K_NOISE = 4.0
#: relative effect on compatible's slope below which a contradiction is not claimed (3 %: the largest false
#: effect on the exact start-up channel is 3.4 % in an under-resolved layer, 0.5 % where it is resolved)
MAX_EFFECT = 0.03
#: slope change per unit of the pooled contradiction Q (measured, see the module docstring)
BETA = 0.51


def _check_fit(scene, spec: FitSpec, walls: np.ndarray, radius: float, curvature: np.ndarray):
    """The check fit at ``radius`` [m]: ``(c, sigma_c, b)`` (M, k) in the fit's variables (NaN where the
    fit is unusable or the component is not checkable: the axial component on 3D cylinders, whose
    ``compatible`` fit is the plane one with a slope coupling, not these variables)."""
    check_spec = replace(spec, basis=basis_cubic, intercept=True, known_curvature=curvature, cubic_column=3)
    # the free fit of u itself, the known term taken from its x^2 coefficient after: the same contradiction as
    # fitting u minus the known term (the basis holds x^2 alone), without that term's round-off in the fit
    # (a wrong term 1e6 times the measured one, mm against SI, left the measured curvature to the fit's 1e-12)
    fit = fit_once(scene, check_spec, walls, np.full(len(walls), float(radius)), known_apart=True,
                   exact_condition=False)  # its condition is read against spec.max_condition only
    good = (fit["status"] < 10) & (fit["condition"] <= spec.max_condition)  # below too_few_neighbors, well posed
    coef, std = fit["coefficients"].copy(), fit["coefficient_std"].copy()  # (M, 4, k)
    coef[:, 2, :] -= fit["known_coefficient"]
    coef[~good], std[~good] = np.nan, np.nan
    if scene.dimension == 3:
        curved = np.isfinite(scene.circle_radius[walls])
        for b, body in enumerate(scene.bodies):
            if body.surface is not None and body.surface["kind"] == "cylinder":
                curved |= scene.body[walls] == b
        coef[curved, :, 1:], std[curved, :, 1:] = np.nan, np.nan
    return coef[:, 2, :], std[:, 2, :], coef[:, 1, :], coef[:, 3, :]


def check(scene, spec: FitSpec, walls: np.ndarray, radius: float, curvature: np.ndarray) -> dict:
    """Per body: the contradiction between the imposed curvature ``curvature`` (M, k) [1/(m s)]
    (``F / mu``) and the particles at the wall points ``walls``, for ``compatible``'s ``spec`` at its
    ``radius`` [m].

    The check fits at ``FACTORS`` times the radius; per unit of radius, the contradiction
    ``D = Q / f`` is the same at every radius for a wrong term, while a developing profile's
    truncation grows like ``f^P``; ``D0 = (f2^P D1 - f1^P D2) / (f2^P - f1^P)`` takes it out
    (measured on the exact start-up channel, res 20 / 40, t = 0.25-1 s: P = 2.1-2.8; P = 2.5 leaves
    an effect of 0.5 % at res 20 t = 0.5 s, 3.9 % at t = 0.25 s, where the layer is too thin for the
    check: walls whose cubic term exceeds ``MAX_CUBIC`` of the slope are not checked).

    Two levels: a point is contradicted alone when its own ``D0`` (against the wall's mean slope)
    is beyond its own noise and ``MAX_EFFECT`` (a pressure gradient fitted across a periodic seam);
    the wall is contradicted when more than half its points are, or when the pooled ``D0`` of the
    others is (a bias shared by the whole wall).

    Returns ``{body name: {"q": D0 (k,), "sigma": (k,), "effect": BETA |D0| (k,), "contradicted": bool,
    "points": (M,) bool points of ``walls`` contradicted alone, "measured": (k,) [1/(m s)] wall-mean
    u_dd the particles show (flat walls), "imposed": (k,) wall-mean F / mu, "n": points checked}}``;
    bodies with no checkable point, or whose shear is below ``MIN_SHEAR`` of the flow's velocity scale
    (a front that has not arrived), are left out."""
    if not len(walls):
        return {}
    (f1, f2) = FACTORS
    c1, s1, b1, e1 = _check_fit(scene, spec, walls, f1 * radius, curvature)
    c2, s2, b2, _ = _check_fit(scene, spec, walls, f2 * radius, curvature)
    w1, w2 = f2 ** P, f1 ** P
    n_corr = (2.0 * f2 * float(radius) / scene.spacing) ** (scene.dimension - 1)
    speed = float(np.max(np.abs(scene.fluid_velocity))) if scene.fluid_velocity.size else 0.0
    usable = np.isfinite(c1) & np.isfinite(c2) & np.isfinite(b1) & np.isfinite(b2)  # (M, k)
    out = {}
    for b, body in enumerate(scene.bodies):
        mine = scene.body[walls] == b
        use = usable & mine[:, None]
        if not use.any():
            continue
        n = use.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale1 = np.nansum(np.where(use, np.abs(b1), 0.0), axis=0) / n  # wall-mean |slope term| (k,)
            scale2 = np.nansum(np.where(use, np.abs(b2), 0.0), axis=0) / n
            gamma = scale1 / (f1 * float(radius))  # [1/s]
            if not np.nanmax(gamma) * radius > MIN_SHEAR * speed:
                continue
            # a layer thinner than the check's stencil: its truncation is beyond the extrapolation, a
            # contradiction cannot be told from it (the thin start-up layer, accel 10 m/s^2, t = 0.1 s)
            cubic = np.nansum(np.where(use, np.abs(e1), 0.0), axis=0) / n / np.where(scale1 > 0, scale1, np.inf)
            if np.nanmax(cubic) > MAX_CUBIC:
                out[body.name] = {"unresolved": float(np.nanmax(cubic))}
                continue
            # per point, against the wall's mean slope
            d_pt = (w1 * c1 / scale1 / f1 - w2 * c2 / scale2 / f2) / (w1 - w2)
            s_pt = np.hypot(w1 * s1 / scale1 / f1, w2 * s2 / scale2 / f2) / (w1 - w2)
            alone = use & (np.abs(d_pt) > K_NOISE * s_pt) & (BETA * np.abs(d_pt) > MAX_EFFECT)
        points = alone.any(axis=1)
        many = points[mine].mean() > 0.5
        rest = use & (~points[:, None] | many)
        m = rest.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            d0 = np.where(m > 0, np.nansum(np.where(rest, d_pt, 0.0), axis=0) / m, 0.0)
            sigma = np.where(m > 0, np.sqrt(n_corr * np.nansum(np.where(rest, s_pt ** 2, 0.0), axis=0)) / m, np.inf)
        effect = BETA * np.abs(d0)
        contradicted = bool(many or np.any((np.abs(d0) > K_NOISE * sigma) & (effect > MAX_EFFECT)))
        if contradicted and np.nanmax(cubic) > MAX_CUBIC_CLAIM:
            # a developing layer's truncation is shared by the whole wall: the wall-level claim is dropped; points
            # that stand out against the wall's own mean (a seam's jump) are local and stay, unless most do
            if many or not points[mine].any():
                out[body.name] = {"unresolved": float(np.nanmax(cubic)), "developing": True}
                continue
            contradicted = False
        imposed = np.mean(curvature[walls][mine], axis=0)
        measured = imposed + 2.0 * d0 * gamma / float(radius)  # flat walls: c = (u_dd - F / mu) r^2 / 2
        out[body.name] = {"q": d0, "sigma": sigma, "effect": effect, "contradicted": contradicted,
                          "points": points & (not contradicted), "measured": measured, "imposed": imposed,
                          "n": int(mine.sum()), "cubic": float(np.nanmax(cubic))}
    return out


def _unit_factor(ratio: float, density: float | None) -> str | None:
    """The likely unit mistake behind an imposed / measured curvature ratio, or None."""
    if not np.isfinite(ratio) or ratio <= 0:
        return None
    if density and abs(np.log(ratio / density)) < 0.1:
        return (f"the viscosity looks kinematic (m^2/s) given as dynamic (Pa s): the imposed curvature is "
                f"{ratio:.4g} times the measured, the density {density:g}; give mu = nu * rho")
    if density and abs(np.log(ratio * density)) < 0.1:
        return (f"the viscosity looks dynamic where a kinematic one was divided out twice: the imposed curvature "
                f"is 1/{1 / ratio:.4g} of the measured, 1/density")
    power = np.log10(ratio) / 3.0
    k = int(np.round(power))
    if k != 0 and abs(power - k) < 0.05:
        # u_dd scales as velocity / length^2: lengths in 10^-3k m with velocities in the same length unit
        # per s, or (k even) lengths in 10^-(3k/2) m with velocities in m/s
        names = {1: "mm", 2: "um", 3: "nm", -1: "km", -2: "1000 km"}
        unit = names.get(k, f"1e{-3 * k} m")
        alt = f" or in {names.get(k // 2, f'1e{-3 * k // 2} m')} with velocities in m/s" if k % 2 == 0 else ""
        return (f"lengths look like {unit} (velocities in {unit}/s){alt} against SI terms (viscosity, density, "
                f"body force): the imposed curvature is {ratio:.4g} times the measured; give the positions, "
                "velocities and the case in SI units, or every term in the same units")
    return None


def message(source: str, name: str, rep: dict, terms: dict, density: float | None, mu: float) -> str:
    """The one-line warning for a contradicted wall: the term, the measured and imposed values, the cause."""
    k = int(np.argmax(rep["effect"]))
    meas, imp = float(rep["measured"][k]), float(rep["imposed"][k])
    ratio = imp / meas if meas != 0 else np.inf
    cause = _unit_factor(ratio, density)
    g = terms.get("body_force_mean")
    dp = terms.get("pressure_gradient_mean")
    acc = terms.get("wall_acceleration_mean")
    parts = []
    if dp is not None:
        parts.append(f"dp/ds {dp[k]:.4g} Pa/m")
    if g is not None:
        parts.append(f"body force along the wall {g[k]:.4g} m/s^2")
    if acc is not None and np.any(acc):
        parts.append(f"wall acceleration {acc[k]:.4g} m/s^2")
    if cause is None and density and g is not None:
        # the body force the particles show, the other terms taken as given
        g_meas = ((0.0 if dp is None else dp[k]) + density * (0.0 if acc is None else acc[k]) - mu * meas) / density
        if abs(g[k]) < 1e-12 * max(abs(g_meas), 1e-300):
            what = ("the case declares none along the wall: is the gravity or drive declared along another axis, or is "
                    "the flow driven by a pressure gradient the periodic tangent set to zero?")
        elif np.sign(g[k]) != np.sign(g_meas):
            what = "its sign is flipped"
        else:
            what = f"{g[k] / g_meas:.3g} times the measured"
        cause = (f"the body force along the wall looks wrong: the particles show {g_meas:.4g} m/s^2 against the "
                 f"case's {g[k]:.4g} m/s^2 ({what}); fix body_force (--body-force), the density or the viscosity")
    if cause is None:
        cause = "a term of the balance (pressure gradient, body force, wall acceleration or viscosity) is wrong"
    return (f"{source}: wall {name!r}: the wall momentum balance is contradicted by the particles: they show "
            f"u_dd = {meas:.4g} 1/(m s) at the wall, the balance imposes {imp:.4g} ({', '.join(parts)}, "
            f"mu {mu:g} Pa s; effect on the slope {100 * rep['effect'][k]:.3g} %, {abs(rep['q'][k]) / rep['sigma'][k]:.3g} "
            f"standard errors): {cause}; the plain quadratic fit is used, its points flagged balance_unknown")


def describe_sources(text: str | None) -> list[str]:
    """One line per wall from a result's attrs ``balance_sources`` (JSON text): which fit the default
    used there and why (the report's "Wall momentum balance" section; empty for other methods)."""
    try:
        sources = json.loads(text) if text else {}
    except ValueError:
        return []
    lines = []
    for name, src in sources.items() if isinstance(sources, dict) else ():
        if not isinstance(src, dict):
            continue
        unknown = [k.replace("_", " ") for k in ("body_force", "pressure_gradient") if str(src.get(k, "")).startswith("unknown")]
        check = str(src.get("check", ""))
        if src.get("note"):
            fit = f"plain quadratic fit ({src['note']})"
        elif unknown:
            fit = f"plain quadratic fit: the {' and '.join(unknown)} of its wall momentum balance is unknown"
        elif check.startswith("contradicted"):
            fit = "plain quadratic fit: the particles contradict its wall momentum balance (see the warnings)"
        else:
            fit = "quadratic with the curvature of its wall momentum balance (compatible)"
        terms = "; ".join(f"{k.replace('_', ' ')}: {src[k]}" for k in ("body_force", "pressure_gradient",
                                                                          "wall_acceleration") if k in src)
        lines.append(f"`{name}`: {fit}. {terms}" + (f"; check: {check}" if check else ""))
    return lines
