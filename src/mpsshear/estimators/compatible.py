"""``compatible``: the quadratic regression with its curvature taken from the wall momentum balance.

Formula (PHYSICS.md section 6). At a no-slip wall the momentum equation holds at the wall itself,
where the fluid moves with the wall: for the velocity ``u`` relative to the wall's rigid motion,
along a tangent s, with n into the fluid,

    mu d2u/dn2 = dp/ds - rho g_s + rho a_wall,s = F        (at the wall)

(tangential pressure gradient, body force, wall acceleration). With the curvature known, the fit
spends its third parameter on the cubic term: ``u = a + b d + c* d^2 + e d^3`` with
``c* = F / (2 mu)`` (free intercept by default, ``intercept="no_slip"`` drops ``a``); under steady
forcing the fourth normal derivative also vanishes at the wall, so this profile is accurate to
O(d^5). On declared cylinders (and estimated curved walls) the fit is in the cylinder variables of
``quadratic`` (``Y = R u / r`` against ``eta = (R / r)^2 - 1``), where the azimuthal balance reads
``Y_eta,eta = R^2 F / (4 mu)`` at the wall (:func:`mpsshear.estimators.profile.known_term`): no
quadratic term at all for a wall at constant angular velocity without azimuthal forcing. The fit
is ``Y = a + b eta + e (R / r) d^3``: ``1, eta`` span the steady profile exactly (``A r + B / r``),
and the developing part is the plane cubic of the velocity, ``u ~ d^3``, in the variable
``Y = R u / r`` (a start-up diffusion front is locally plane while it is thin against R); its
second eta-derivative vanishes at the wall, so the balance holds. Measured on the exact start-up
Taylor-Couette profile at three ring layers (resolution 15, t = 0.5 s): inner -0.11 %, outer
-0.41 %; with ``e eta^3`` instead +0.66 % / +2.4 %, and with the next compatibility condition
(``L L u = 0`` at the wall, which gives ``e (eta^3 - 1.5 eta^4)``) +0.29 % / -3.2 %: the higher terms
of the arriving front dominate there, and the plane cubic follows them best. 3D: every tangential
component with its own F; on a cylinder the axial component's balance is ``u_rr + u_r / r = F / mu``,
``u_dd = F / mu - side u_d / R`` at the wall, so its fit couples the slope into the curvature,
``u - F d^2 / (2 mu) = a + b (d - side d^2 / (2 R)) + e d^3`` (:func:`mpsshear.estimators.profile._axial_plane_fit`;
exact for Hagen-Poiseuille flow; the plane form alone was -9.2 % there). Walls that curve but are fitted
as planes (3D meshes, flagged ``no_curvature``) get ``quadratic``: the plane balance lacks the
curvature's term there.

The terms of F, per wall particle and tangent, each from the best source (recorded in the result:
variables ``balance_pressure_gradient`` [Pa/m], ``balance_body_force`` [m/s^2],
``balance_wall_acceleration`` [m/s^2], tangential components; attrs ``balance_sources``, per wall):

- body force: the case's ``body_force`` (acceleration vector, m s^-2); when absent, the one the
  case's reference flow implies (Poiseuille: ``accel`` along x; Couette, Stokes' first problem and
  Taylor-Couette: none); else unknown. A non-zero ``body_force`` x that is not the Poiseuille
  reference's ``accel`` is a CaseError (x = 0: a pressure-driven channel, allowed). ``rho`` is the case's ``fluid.density`` (needed only when the
  body force or the wall acceleration is not zero);
- tangential pressure gradient: zero where the wall is periodic along the tangent (the case's
  ``periodic`` axes, or the azimuth of a declared cylinder when the case's reference flow is
  Taylor-Couette: the flow is taken as invariant along a periodic tangent); elsewhere from the snapshot's ``pressure`` field, by a least-squares fit of
  the fluid pressure around the wall point, the wall pressure's own cubic in the normal and tangential
  coordinates (:func:`mpsshear.estimators.wall_pressure.fit`: one fit for both; 1.5 radii in 2D, at least 4.6
  spacings in 3D; its standard error is returned as ``balance_pressure_gradient_std``);
  else unknown. ``wall_shear(..., pressure_gradient="field")`` fits the pressure everywhere,
  ``"periodic"`` never. Why periodic first: on the reference solver's Poiseuille runs (resolutions
  20 / 40 / 100, a = 0.5 / 5 / 10, both schemes, t = 0.5 and 1 s) the MPS pressure is so noisy that
  its fitted gradient made the wall-mean error worse in most runs (up to -11.4 % against -1.9 %,
  resolution 40, a = 5, paper scheme; 10.9 % rms against 0.6 %, a = 10), while zero is exact for
  the periodic channel;
- wall acceleration: from the motion, rigid and constant in time as the case declares it (or as
  fitted from the wall particles): ``-Omega^2 (x - c)`` in 2D (zero on a cylinder about its own
  centre and on translating walls).

Where a term is unknown the wall particle is estimated by ``quadratic``: the default (``wall_shear``
without ``method``) says so once per wall (attrs ``balance_sources``, a line in the report) and keeps
the points ``ok``; ``method="compatible"`` asked for by name flags them ``balance_unknown``.

Every imposed curvature is checked against the particles first (:mod:`mpsshear.estimators.balance`: a
free cubic fit's curvature at 1.5 and 2 radii, extrapolated past a developing profile's truncation,
pooled per wall with its noise, and point by point): a contradicted wall (a body force with its sign
flipped, doubled or along the wrong axis, a kinematic viscosity given as dynamic, mm lengths against SI
terms) is warned with the term, the measured value and the likely unit factor, and gets ``quadratic``
flagged ``balance_unknown``; points contradicted alone (a pressure gradient fitted across a jump) the
same, without the wall.

Bodies (2D curved walls whose tangent is not periodic: a declared cylinder or an osculating circle
past which the shear varies): the fit adds along-wall terms, ``s, s d, s^2, s d^2, s^2 d`` with s the arc
length at the surface (:func:`mpsshear.estimators.profile.basis_compatible_along`); on issue 18's
exact cylinder flows at a / l0 = 20 (jitter 0.15) the per-point error / max|tau| went from median
3.4 % / max 28.6 % (strain) and 2.7 % / 11.5 % (shear) to 0.43 / 0.7 % and 0.28 / 0.4 %, integral of
|tau| -0.63 / -0.41 %, torque +0.02 % (docs/bodies.md). Declared spheres: the balance at a wall curved
both ways carries the slope, ``u_dd + H u_d = F / mu`` (H = 2 / a), so the slope column is
``d - H d^2 / 2`` (the axial cylinder coupling's analogue); viscous drag of the a / l0 = 10 Stokes
sphere +0.10 % (quadratic -12.3 %). So is every wall particle of a snapshot where the
fluid and the walls are exactly at rest (the first snapshot of a start-up: the force has just been
switched on, the shear is zero, and the balance's curvature appears only once the fluid moves;
the fit would give about 9 % of the steady stress there).

The known curvature is ``F / mu``, so unlike the other fit methods the shear RATE depends on the
viscosity given (a wrong viscosity biases it, as it biases every stress).

When it fits: developing (start-up) flows next to walls, where the quadratic's three-layer stencil
carries the profile's cubic term as a truncation error; and noisy data, since the known curvature
takes one unknown off the fit. Steady channel and Taylor-Couette profiles are exact, as with
``quadratic``. Default radius 3.6 spacings, as ``quadratic``.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import replace

import numpy as np

from mpsshear.errors import CaseError, EstimatorError
from mpsshear.estimators import balance as balance_check
from mpsshear.estimators import quadratic
from mpsshear.estimators import status as st
from mpsshear.estimators.profile import FitSpec, basis_compatible, basis_compatible_along, run
from mpsshear.estimators import wall_pressure

DEFAULT_RADIUS = 3.6  # spacings, as quadratic
DEFAULT_FALLBACK = ("radius", "constrained")
# order 4: the d^4 term vanishes at the wall too (the next compatibility condition), so the first
# term the fit lacks, which radius="auto" estimates the truncation error from, is d^5; in the
# cylinder variables the eta^4 term does not vanish (it is tied to the cubic's), so there it is d^4
SPEC = FitSpec(basis=basis_compatible, slope_column=1, intercept=True, cylinder_cubic=True, order=4,
               cylinder_order=3)
#: the balance check's free cubic fit reaches this many times the radius (five lattice layers at 3.6 spacings)
CHECK_REACH = max(balance_check.FACTORS)
USES_CONTEXT = True  # wall_shear passes case, viscosity and the snapshot's fluid pressure
#: where the tangential pressure gradient comes from: "auto" (zero along periodic tangents, else the
#: pressure field), "field" (the pressure field everywhere), "periodic" (zero along periodic
#: tangents, else unknown)
PRESSURE_SOURCES = ("auto", "field", "periodic")
_TOL = 1e-6  # |tangent component| below which a tangent lies across an axis


def reference_body_force(case: dict) -> tuple[np.ndarray | None, str]:
    """The body force [m/s^2] (dim,) of the case, and where it came from ('unknown': None)."""
    dim = int(case.get("dimension") or 2)
    ref = case.get("reference") or {}
    flow = ref.get("flow")
    if case.get("body_force") is not None:
        g = np.asarray(case["body_force"], dtype=float)
        if flow == "poiseuille" and ref.get("accel") is not None:
            accel = float(ref["accel"])
            # x = 0 is a pressure-driven channel the reference stands for (the body force across it is
            # hydrostatic); a different non-zero drive is a contradiction that would give a wrong stress
            if g[0] != 0 and abs(g[0] - accel) > 1e-9 * max(abs(g[0]), abs(accel)):
                raise CaseError(f"the case's body_force x = {g[0]:g} m/s^2 disagrees with its reference poiseuille "
                                f"accel = {accel:g} m/s^2 (the force along x that drives the flow): make them equal "
                                "or drop body_force (--body-force)")
        return g, "case body_force"
    if flow == "poiseuille" and ref.get("accel") is not None:
        g = np.zeros(dim)
        g[0] = float(ref["accel"])
        return g, "reference poiseuille accel"
    if flow in ("couette", "stokes_first", "taylor_couette"):
        return np.zeros(dim), f"reference {flow} (none)"
    return None, "unknown"


def _periodic_tangent(scene, case: dict) -> np.ndarray:
    """(M, k) bool: the flow is invariant along tangent k of the wall: on a flat wall the tangent has no
    component on a non-periodic axis; on a curved one, the axial tangent of a cylinder so, and its azimuth
    only in a Taylor-Couette case."""
    from mpsshear.datamodel import AXES

    periodic = set((case.get("periodic") or {}).keys())
    t = scene.tangents  # (M, k, d)
    across = [c for c, name in enumerate(AXES[:scene.dimension]) if name not in periodic]
    out = np.all(np.abs(t[:, :, across]) < _TOL, axis=2) if across else np.ones(t.shape[:2], bool)
    # a curved wall's tangent turns along it, so a periodic box says nothing about the flow along it (past a
    # body the along-wall pressure gradient is the flow itself: the cylinder array, periodic on both axes);
    # the azimuth of a cylinder is invariant only when the case says so (a Taylor-Couette reference)
    axisymmetric = ((case.get("reference") or {}).get("flow") == "taylor_couette")
    for b, body in enumerate(scene.bodies):
        surface = body.surface
        if surface is None or not surface.curved:
            continue
        mine = scene.body == b
        if surface.fit_circle is None:  # a sphere: no tangent of it is a direction of invariance
            out[mine] = False
        elif scene.dimension == 2:  # the only tangent is the azimuth, closed on itself
            out[mine] = axisymmetric
        else:  # a 3D cylinder: the azimuthal tangents as the case says, the axial one as the box says
            axis = np.asarray([0.0, 0.0, 1.0] if surface.get("axis") is None else surface.get("axis"), dtype=float)
            azimuthal = np.abs(np.einsum("mkd,d->mk", t[mine], axis)) < _TOL
            out[mine] = np.where(azimuthal, axisymmetric, out[mine])
    return out


def pressure_gradient(scene, pressure: np.ndarray, radius: float, walls: np.ndarray):
    """Tangential pressure gradient [Pa/m] (M, k) and its standard error at the wall points ``walls``
    from the fluid pressure ``pressure`` (n_fluid,) [Pa]: the wall pressure's own fit
    (:func:`mpsshear.estimators.wall_pressure.fit`, over its reach for the shear fit's ``radius`` [m]),
    the gradient its coefficients of s at the wall point; one fit serves both. NaN where the fit is
    singular or has too few samples."""
    walls = walls[~scene.bad[walls]]
    reach = wall_pressure.reach_for(scene, float(radius))
    res = wall_pressure.fit(scene, pressure, reach[walls], walls)
    return res["gradient"], res["gradient_std"]


def wall_acceleration(scene) -> np.ndarray:
    """Acceleration [m/s^2] (M, d) of every wall point under its body's rigid motion, constant in time
    (the case gives no time law): centripetal ``-Omega x (Omega x (x - c))``."""
    acc = np.zeros((scene.n_walls, scene.dimension))
    for b, body in enumerate(scene.bodies):
        omega = np.asarray(body.motion["angular_velocity"], dtype=float)
        if not np.any(omega):
            continue
        mine = scene.body == b
        rel = scene.point[mine] - np.asarray(body.motion["center"], dtype=float)
        if scene.dimension == 2:
            acc[mine] = -float(omega) ** 2 * rel
        else:
            acc[mine] = np.cross(omega, np.cross(omega, rel))
    return acc


def balance(scene, context: dict, radius: float) -> dict:
    """The terms of the wall momentum balance per wall particle and tangent (M, k), their sum
    ``F / mu`` [1/(m s)] (NaN where a term is unknown) and where each came from."""
    case, mu = context["case"], float(context["viscosity"])
    m, k = scene.n_walls, scene.dimension - 1
    t = scene.tangents
    rho = (case.get("fluid") or {}).get("density")
    g_vec, g_source = reference_body_force(case)
    body_force = np.full((m, k), np.nan) if g_vec is None else np.einsum("mkd,d->mk", t, g_vec[:scene.dimension])
    acc = np.einsum("mkd,md->mk", t, wall_acceleration(scene))
    pressure = context.get("pressure")
    order = context.get("pressure_gradient") or "auto"
    if order not in PRESSURE_SOURCES:
        raise EstimatorError(f"wall_shear pressure_gradient={order!r} is unknown: use one of {', '.join(PRESSURE_SOURCES)}")
    periodic = _periodic_tangent(scene, case) if order != "field" else np.zeros((m, k), bool)
    dpds = np.where(periodic, 0.0, np.nan)
    dpds_err = np.where(periodic, 0.0, np.nan)
    fit_here = ~periodic.all(axis=1) if order != "periodic" and pressure is not None else np.zeros(m, bool)
    if fit_here.any():
        grad, err = pressure_gradient(scene, pressure, radius, np.flatnonzero(fit_here))
        use = fit_here[:, None] & ~periodic
        dpds = np.where(use, grad, dpds)
        dpds_err = np.where(use, err, dpds_err)
    rho_v = np.nan if rho is None else float(rho)
    with np.errstate(invalid="ignore"):  # rho is needed only for non-zero terms (NaN: unknown)
        g_term = np.where(body_force == 0, 0.0, rho_v * body_force)
        a_term = np.where(acc == 0, 0.0, rho_v * acc)
    forcing = (dpds - g_term + a_term) / mu
    sources = {}
    declared = {w.get("name"): w.get("motion") is not None for w in case.get("walls") or []}
    for b, body in enumerate(scene.bodies):
        mine = scene.body == b
        if not mine.any():
            continue
        per = periodic[mine].all()
        src_p = ("zero: periodic along the tangent" if per else
                 "pressure field fit" if fit_here[mine].all() and np.isfinite(dpds[mine]).all() else
                 "unknown: not periodic along the tangent and no usable pressure field")
        sources[body.name] = {
            "body_force": g_source,
            "pressure_gradient": src_p,
            "wall_acceleration": _motion_source(body, declared),
            "density": "case fluid.density" if rho is not None else "unknown (needed only for non-zero forcing)",
        }
    return {"curvature": forcing, "periodic": periodic, "pressure_gradient": dpds, "pressure_gradient_std": dpds_err,
            "body_force": body_force, "wall_acceleration": acc, "sources": sources}


def _motion_source(body, declared: dict) -> str:
    """Where a body's motion (and so its wall acceleration) came from."""
    if body.motion_fitted:
        return "fitted motion, taken as constant"
    if declared.get(body.name, True):
        return "declared motion (constant)"
    # a geometry wall (surface sample points) with no motion declared and no particles to fit it from
    return "none declared and no wall particles: at rest"


def _at_rest(scene) -> bool:
    """Whether every fluid particle and every wall is exactly at rest (a start-up's t = 0)."""
    if scene.fluid_velocity.size and np.any(scene.fluid_velocity):
        return False
    return not any(np.any(b.motion["velocity"]) or np.any(b.motion["angular_velocity"]) for b in scene.bodies)


def _varies_along(scene, periodic: np.ndarray) -> np.ndarray:
    """(M,) bool: 2D curved walls (a declared cylinder, an osculating circle) whose tangent is not
    periodic: a body in a flow, whose shear varies along the wall; they get the along-wall terms
    (:func:`mpsshear.estimators.profile.basis_compatible_along`; measured on the exact cylinder flows,
    docs/bodies.md). Channels and annuli keep the plain profile."""
    if scene.dimension != 2:
        return np.zeros(scene.n_walls, bool)
    curved = np.isfinite(scene.circle_radius).copy()
    for b, body in enumerate(scene.bodies):
        if body.surface is not None and body.surface.fit_circle is not None:
            curved |= scene.body == b
    return curved & ~periodic.all(axis=1)


def _of_body(scene, name: str) -> np.ndarray:
    """(M,) bool: the wall points of the body ``name``."""
    idx = [b for b, body in enumerate(scene.bodies) if body.name == name]
    return np.isin(scene.body, idx)


def _strided(scene, walls: np.ndarray, most: int) -> np.ndarray:
    """At most about ``most`` of the points ``walls`` per body, evenly strided (the check's cost: its fits
    reach 2 radii, 4 (2D) or 8 (3D) times the pairs; the pooled test needs a sample, not every point; the
    points contradicted alone are then found among the sample only)."""
    keep = []
    for b in range(len(scene.bodies)):
        mine = walls[scene.body[walls] == b]
        step = max(1, int(np.ceil(len(mine) / most)))
        keep.append(mine[::step])
    return np.sort(np.concatenate(keep)) if keep else walls


def _check_balance(scene, context: dict, terms: dict, known: np.ndarray, intercept, max_condition, radius) -> list:
    """Check the imposed curvature against the particles (:mod:`mpsshear.estimators.balance`) on the
    walls where it is known; returns the names of the contradicted bodies (warned, recorded in
    ``terms["sources"]``) and (M,) the points contradicted alone on walls that are not."""
    walls = np.flatnonzero(known)
    alone = np.zeros(scene.n_walls, bool)
    if not len(walls) or context.get("check_balance") is False:
        return [], alone
    walls = _strided(scene, walls, balance_check.MAX_POINTS_3D if scene.dimension == 3 else balance_check.MAX_POINTS_2D)
    case, mu = context["case"], float(context["viscosity"])
    rho = (case.get("fluid") or {}).get("density")
    spec = spec_for(intercept, max_condition, np.nan_to_num(terms["curvature"]))
    reports = balance_check.check(scene, spec, walls, float(radius), np.nan_to_num(terms["curvature"]))
    bad = []
    for name, rep in reports.items():
        src = terms["sources"].get(name)
        if src is None:
            continue
        if rep.get("developing"):
            src["check"] = (f"not checked: the profile is still developing (cubic term {rep['unresolved']:.2g} of the "
                            f"slope term, above {balance_check.MAX_CUBIC_CLAIM:g}), so a mismatch of the curvature "
                            "cannot be told from the layer's own truncation")
            continue
        if "unresolved" in rep:
            src["check"] = (f"not checked: the profile varies within the check's stencil (cubic term "
                            f"{rep['unresolved']:.2g} of the slope term)")
            continue
        mine = _of_body(scene, name)[walls]
        alone[walls[rep["points"]]] = True
        summary = (f"Q = {', '.join(f'{v:.3g}' for v in rep['q'])} +- {', '.join(f'{v:.2g}' for v in rep['sigma'])} "
                   f"(effect on the slope {', '.join(f'{100 * v:.2g} %' for v in rep['effect'])}, {rep['n']} points)")
        if not rep["contradicted"]:
            src["check"] = f"consistent with the particles: {summary}"
            k = int(rep["points"].sum())
            if k:
                src["check"] += f"; {k} points contradicted alone, quadratic used there"
                warnings.warn(f"{context.get('source') or 'wall_shear'}: wall {name!r}: at {k} of {int(mine.sum())} points "
                              "the wall momentum balance is contradicted by the particles (a term that varies along the "
                              "wall, e.g. a pressure gradient fitted across a jump): the plain quadratic fit is used "
                              "there, flagged balance_unknown", stacklevel=2)
            continue
        means = {key + "_mean": np.mean(terms[key][walls][mine], axis=0)
                 for key in ("pressure_gradient", "body_force", "wall_acceleration")}
        text = balance_check.message(context.get("source") or "wall_shear", name, rep, means,
                                     None if rho is None else float(rho), mu)
        warnings.warn(text, stacklevel=2)
        src["check"] = f"contradicted by the particles, quadratic used: {summary}"
        bad.append(name)
    return bad, alone


def spec_for(intercept=None, max_condition=None, known=None):
    intercept = intercept or "free"
    spec = quadratic.spec_for(intercept, max_condition, SPEC)
    return replace(spec, known_curvature=known)


def estimate(scene, *, radius, fallback, intercept=None, max_condition=None, context=None):
    if context is None:
        raise EstimatorError("method 'compatible' needs the case and viscosity: call it through mpsshear.wall_shear")
    terms = balance(scene, context, radius)
    known = np.all(np.isfinite(terms["curvature"]), axis=1) & ~scene.bad
    if scene.curvature_uncorrected is not None:
        # a curved wall fitted as a plane (an estimated 3D wall, a 3D mesh): the plane balance lacks the
        # curvature's own term (u_dd = -/+ u_d / R on a cylinder), which quadratic's free d^2 absorbs
        known &= ~scene.curvature_uncorrected
    if _at_rest(scene):
        # the instant a force is switched on (a start-up's first snapshot): the fluid is at rest and
        # accelerates, its wall shear is zero; the balance's curvature appears only once it moves
        known[:] = False
        for src in terms["sources"].values():
            src["note"] = "fluid and walls at rest: the balance does not fix the curvature yet; quadratic used"
    contradicted, alone = _check_balance(scene, context, terms, known, intercept, max_condition, radius)
    for name in contradicted:
        known &= ~_of_body(scene, name)
    known &= ~alone
    walls_c, walls_q = np.flatnonzero(known), np.flatnonzero(~known & ~scene.bad)
    spec = spec_for(intercept, max_condition, np.nan_to_num(terms["curvature"]))
    along = _varies_along(scene, terms["periodic"])
    out = run(scene, spec, radius, fallback, walls=walls_c[~along[walls_c]])
    if along[walls_c].any():
        sub = walls_c[along[walls_c]]
        a = run(scene, replace(spec, basis=basis_compatible_along, tangential=True, arc_length=True), radius,
                fallback, walls=sub)
        for key in ("shear_rate", "std_error", "condition", "n_neighbors", "radius", "status"):
            out[key][sub] = a[key][sub]
        if "auto_report" in a:
            out["auto_report"] = {**a["auto_report"], **out.get("auto_report", {})}
    if len(walls_q):
        q = run(scene, quadratic.spec_for(intercept, max_condition), radius, fallback, walls=walls_q)
        for key in ("shear_rate", "std_error", "condition", "n_neighbors", "radius"):
            out[key][walls_q] = q[key][walls_q]
        if "auto_report" in q:
            out["auto_report"] = {**q["auto_report"], **out.get("auto_report", {})}
        # balance_unknown only where quadratic's own fit is clean: a soft flag of that fit (behind_wall,
        # poor_normal, fallback_radius, fallback_constrained) says more about the number than which fit
        # gave it, which the NaN balance variables of the point and attrs balance_sources say anyway
        q_status = q["status"][walls_q]
        # the default says an unknown term once per wall (attrs balance_sources), its points ok; a
        # contradicted term, or compatible asked for by name, flags them (issue 19 item 5, issue 22)
        flag = np.ones(len(walls_q), bool) if context.get("explicit", True) else np.zeros(len(walls_q), bool)
        for name in contradicted:
            flag |= _of_body(scene, name)[walls_q]
        flag |= alone[walls_q]
        out["status"][walls_q] = np.where((q_status == st.OK) & flag, st.BALANCE_UNKNOWN, q_status)
    out["variables"] = {
        "balance_pressure_gradient": (terms["pressure_gradient"], {
            "units": "Pa m-1", "long_name": "tangential pressure gradient used by the wall momentum balance"}),
        "balance_pressure_gradient_std": (terms["pressure_gradient_std"], {
            "units": "Pa m-1", "long_name": "standard error of the tangential pressure gradient"}),
        "balance_body_force": (terms["body_force"], {
            "units": "m s-2", "long_name": "tangential body force (acceleration) used by the wall momentum balance"}),
        "balance_wall_acceleration": (terms["wall_acceleration"], {
            "units": "m s-2", "long_name": "tangential wall acceleration used by the wall momentum balance"}),
    }
    out["attrs"] = {"balance_sources": json.dumps(terms["sources"])}
    return out
