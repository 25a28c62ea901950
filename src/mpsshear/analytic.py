"""Exact solutions of PHYSICS.md section 3: the one place for them.

All flows start from rest at ``t = start`` (default 0) and are 2D (the x, y plane; a z component,
where positions carry one, is returned as 0). SI units: lengths in m, times in s, velocities in
m/s, kinematic viscosity ``nu`` in m^2/s, dynamic viscosity ``mu`` in Pa s. ``t = np.inf`` gives the
steady state.

Two layers:

- flow-specific closed forms over plain arrays (``poiseuille_velocity(y, t, accel=..., ...)``);
- case-level functions that read a normalised case dict (see docs/ARCHITECTURE.md) and its
  ``reference`` entry: ``velocity``, ``velocity_gradient``, ``wall_shear_rate``,
  ``wall_shear_stress``, ``drag_per_length``, ``torque_per_length``.

Wall shear uses the sign convention of docs/ARCHITECTURE.md: with ``n`` the unit normal into the
fluid and ``t = (n_y, -n_x)``, the shear rate is ``t . (G - G_wall) . n`` at the wall, where
``G_ij = du_i/dx_j`` and ``G_wall`` is the gradient of the wall's rigid-body velocity.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import optimize, special

from mpsshear.errors import CaseError

#: Terms of a start-up series are dropped once exp(-k^2 ...) falls below exp(-_DECAY_CUTOFF).
_DECAY_CUTOFF = 40.0
#: At most this many series terms are summed (close to t = start the series converge slowly).
MAX_TERMS = 4000
_CHUNK = 256

REFERENCE_FLOWS = ("poiseuille", "couette", "taylor_couette", "stokes_first")


# ----------------------------------------------------------------------------------------------
# Series helpers


def _n_terms(rate: float, t: float, max_terms: int = MAX_TERMS) -> int:
    """How many terms k = 1..K of sum f_k exp(-rate k^2 t) matter at time t > 0."""
    if not np.isfinite(t):
        return 0
    return int(min(max_terms, np.ceil(np.sqrt(_DECAY_CUTOFF / (rate * t))) + 1))


def _series(y: np.ndarray, k: np.ndarray, term) -> np.ndarray:
    """sum_k term(y[:, None], k[None, :]) in chunks of k, for y of any shape."""
    flat = np.ravel(y)[:, None]
    total = np.zeros(flat.shape[0])
    for start in range(0, k.size, _CHUNK):
        total += term(flat, k[None, start : start + _CHUNK]).sum(axis=1)
    return total.reshape(np.shape(y))


def _elapsed(t, start: float) -> float:
    t = float(t) - float(start)
    if t < 0:
        raise ValueError(f"time {t + start} is before the flow starts at {start}")
    return t


def _plane_modes(eta, t, *, height, nu, odd, term):
    """sum over k of term(eta, k) exp(-pi^2 nu k^2 t / H^2), k = 1, 3, 5... (odd) or 1, 2, 3...

    The decaying series of the plane start-up flows at elapsed time t > 0; terms below
    exp(-_DECAY_CUTOFF) are dropped (none are left once t is infinite)."""
    rate = np.pi**2 * nu / height**2
    n = _n_terms(rate, t)
    if n == 0:
        return 0.0
    k = 2 * np.arange(n) + 1.0 if odd else np.arange(1, n + 1, dtype=float)
    return _series(eta, k, lambda e, k: term(e, k) * np.exp(-rate * k**2 * t))


# ----------------------------------------------------------------------------------------------
# Plane Poiseuille: body force `accel` along x between walls at y0 and y0 + height


def poiseuille_velocity(y, t, *, accel, height, nu, y0=0.0, start=0.0):
    """u_x(y, t) [m/s] of start-up plane Poiseuille flow (Morris, Fox & Zhu 1997)."""
    eta = np.asarray(y, dtype=float) - y0
    t = _elapsed(t, start)
    if t == 0:
        return np.zeros_like(eta)
    coeff = 4 * accel * height**2 / (nu * np.pi**3)
    return accel / (2 * nu) * eta * (height - eta) - _plane_modes(
        eta, t, height=height, nu=nu, odd=True, term=lambda e, k: coeff / k**3 * np.sin(k * np.pi * e / height))


def poiseuille_velocity_dy(y, t, *, accel, height, nu, y0=0.0, start=0.0):
    """du_x/dy(y, t) [1/s] of start-up plane Poiseuille flow."""
    eta = np.asarray(y, dtype=float) - y0
    t = _elapsed(t, start)
    if t == 0:
        return np.zeros_like(eta)
    coeff = 4 * accel * height / (nu * np.pi**2)
    return accel / (2 * nu) * (height - 2 * eta) - _plane_modes(
        eta, t, height=height, nu=nu, odd=True, term=lambda e, k: coeff / k**2 * np.cos(k * np.pi * e / height))


# ----------------------------------------------------------------------------------------------
# Plane Couette: bottom wall (y0) fixed, top wall (y0 + height) moving at `speed` along x


def couette_velocity(y, t, *, speed, height, nu, y0=0.0, start=0.0):
    """u_x(y, t) [m/s] of start-up plane Couette flow."""
    eta = np.asarray(y, dtype=float) - y0
    t = _elapsed(t, start)
    if t == 0:
        return np.where(np.isclose(eta, height), float(speed), 0.0) * np.ones_like(eta)
    return speed * eta / height + _plane_modes(
        eta, t, height=height, nu=nu, odd=False,
        term=lambda e, k: 2 * speed * (-1.0) ** k / (k * np.pi) * np.sin(k * np.pi * e / height))


def couette_velocity_dy(y, t, *, speed, height, nu, y0=0.0, start=0.0):
    """du_x/dy(y, t) [1/s] of start-up plane Couette flow (singular at the top wall at t = start)."""
    eta = np.asarray(y, dtype=float) - y0
    t = _elapsed(t, start)
    if t == 0:
        return np.zeros_like(eta)
    return np.full_like(eta, speed / height) + _plane_modes(
        eta, t, height=height, nu=nu, odd=False,
        term=lambda e, k: 2 * speed / height * (-1.0) ** k * np.cos(k * np.pi * e / height))


# ----------------------------------------------------------------------------------------------
# Stokes' first problem: plate at y0 started impulsively at `speed` along x, fluid above


def stokes_first_velocity(y, t, *, speed, nu, y0=0.0, start=0.0):
    """u_x(y, t) [m/s] above an impulsively started plate."""
    eta = np.asarray(y, dtype=float) - y0
    t = _elapsed(t, start)
    if t == 0:
        return np.where(eta == 0, float(speed), 0.0) * np.ones_like(eta)
    return speed * special.erfc(eta / (2 * np.sqrt(nu * t)))


def stokes_first_velocity_dy(y, t, *, speed, nu, y0=0.0, start=0.0):
    """du_x/dy(y, t) [1/s] above an impulsively started plate (-U/sqrt(pi nu t) at the plate)."""
    eta = np.asarray(y, dtype=float) - y0
    t = _elapsed(t, start)
    if t == 0:
        raise ValueError("the wall shear of Stokes' first problem is infinite at the start")
    return -speed / np.sqrt(np.pi * nu * t) * np.exp(-(eta**2) / (4 * nu * t))


# ----------------------------------------------------------------------------------------------
# Taylor-Couette: inner cylinder (R1) rotating at omega, outer (R2) fixed


def taylor_couette_steady_coefficients(omega, inner_radius, outer_radius):
    """(A, B) of the steady profile u_theta = A r + B / r."""
    r1, r2 = inner_radius, outer_radius
    a = -omega * r1**2 / (r2**2 - r1**2)
    b = omega * r1**2 * r2**2 / (r2**2 - r1**2)
    return a, b


@lru_cache(maxsize=32)
def taylor_couette_eigenvalues(inner_radius: float, outer_radius: float, count: int = MAX_TERMS) -> np.ndarray:
    """The first `count` roots lambda_n [1/m] of J1(l R1) Y1(l R2) - J1(l R2) Y1(l R1) = 0."""
    r1, r2 = inner_radius, outer_radius

    def f(lam):
        return special.j1(lam * r1) * special.y1(lam * r2) - special.j1(lam * r2) * special.y1(lam * r1)

    spacing = np.pi / (r2 - r1)  # the roots are nearly evenly spaced by this much
    grid = np.linspace(1e-9, spacing * (count + 1.5), 16 * (count + 2))
    values = f(grid)
    change = np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0][:count]
    roots = np.array([optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-14) for i in change])
    if roots.size < count:
        raise RuntimeError(f"found {roots.size} Taylor-Couette eigenvalues, wanted {count}")
    return roots


def _tc_modes(omega, r1, r2, t):
    """Eigenvalues, coefficients C_n and decay factors of the start-up series at elapsed time t."""
    rate = (np.pi / (r2 - r1)) ** 2
    n = _n_terms(rate, t)  # lambda_n ~ n pi / (R2 - R1)
    lam = taylor_couette_eigenvalues(float(r1), float(r2))[:n]
    j1r1, j1r2 = special.j1(lam * r1), special.j1(lam * r2)
    coeff = np.pi * omega * r1 * j1r2**2 / (j1r1**2 - j1r2**2)
    return lam, coeff


def taylor_couette_velocity(r, t, *, omega, inner_radius, outer_radius, nu, start=0.0):
    """u_theta(r, t) [m/s] of start-up Taylor-Couette flow (series in J1/Y1 eigenfunctions)."""
    r = np.asarray(r, dtype=float)
    r1, r2 = inner_radius, outer_radius
    t = _elapsed(t, start)
    if t == 0:
        return np.where(np.isclose(r, r1), omega * r1, 0.0) * np.ones_like(r)
    a, b = taylor_couette_steady_coefficients(omega, r1, r2)
    steady = a * r + b / r
    if not np.isfinite(t):
        return steady
    lam, coeff = _tc_modes(omega, r1, r2, nu * t)

    def term(rr, idx):
        idx = idx.astype(int)
        lm = lam[idx]
        phi = special.j1(lm * rr) * special.y1(lm * r1) - special.j1(lm * r1) * special.y1(lm * rr)
        return coeff[idx] * phi * np.exp(-nu * lm**2 * t)

    return steady + _series(r, np.arange(lam.size, dtype=float), term)


def taylor_couette_velocity_dr(r, t, *, omega, inner_radius, outer_radius, nu, start=0.0):
    """du_theta/dr(r, t) [1/s] of start-up Taylor-Couette flow."""
    r = np.asarray(r, dtype=float)
    r1, r2 = inner_radius, outer_radius
    t = _elapsed(t, start)
    if t == 0:
        return np.zeros_like(r)
    a, b = taylor_couette_steady_coefficients(omega, r1, r2)
    steady = a - b / r**2
    if not np.isfinite(t):
        return steady
    lam, coeff = _tc_modes(omega, r1, r2, nu * t)

    def term(rr, idx):
        idx = idx.astype(int)
        lm = lam[idx]
        dphi = lm * (special.jvp(1, lm * rr) * special.y1(lm * r1) - special.j1(lm * r1) * special.yvp(1, lm * rr))
        return coeff[idx] * dphi * np.exp(-nu * lm**2 * t)

    return steady + _series(r, np.arange(lam.size, dtype=float), term)


# ----------------------------------------------------------------------------------------------
# Case-level functions


def _reference(case: dict) -> dict:
    ref = (case or {}).get("reference")
    if not ref:
        raise CaseError("the case names no reference flow: add a 'reference' entry (for example "
                        "{\"flow\": \"poiseuille\", \"accel\": 0.5, \"height\": 0.2})")
    if ref.get("flow") not in REFERENCE_FLOWS:
        raise CaseError(f"reference.flow {ref.get('flow')!r} is unknown: use one of {', '.join(REFERENCE_FLOWS)}")
    return ref


def _nu(case: dict) -> float:
    fluid = case.get("fluid") or {}
    mu, rho = fluid.get("viscosity"), fluid.get("density")
    if mu is None or rho is None:
        raise CaseError("the case needs fluid.viscosity (Pa s) and fluid.density (kg/m^3) for its reference flow")
    return float(mu) / float(rho)


def _need(ref: dict, *keys):
    missing = [k for k in keys if ref.get(k) is None]
    if missing:
        raise CaseError(f"reference flow {ref['flow']!r} needs reference.{missing[0]}")
    return [float(ref[k]) for k in keys]


def _profile_and_slope(case: dict, coordinate: np.ndarray, t: float):
    """(u, du/dcoordinate) of the case's reference flow: along y for plane flows, r for Taylor-Couette."""
    ref = _reference(case)
    nu, start = _nu(case), float(ref.get("start", 0.0))
    flow = ref["flow"]
    if flow == "poiseuille":
        accel, height = _need(ref, "accel", "height")
        kw = dict(accel=accel, height=height, nu=nu, y0=float(ref.get("y0", 0.0)), start=start)
        return poiseuille_velocity(coordinate, t, **kw), poiseuille_velocity_dy(coordinate, t, **kw)
    if flow == "couette":
        speed, height = _need(ref, "speed", "height")
        kw = dict(speed=speed, height=height, nu=nu, y0=float(ref.get("y0", 0.0)), start=start)
        return couette_velocity(coordinate, t, **kw), couette_velocity_dy(coordinate, t, **kw)
    if flow == "stokes_first":
        (speed,) = _need(ref, "speed")
        kw = dict(speed=speed, nu=nu, y0=float(ref.get("y0", 0.0)), start=start)
        return stokes_first_velocity(coordinate, t, **kw), stokes_first_velocity_dy(coordinate, t, **kw)
    omega, r1, r2 = _need(ref, "omega", "inner_radius", "outer_radius")
    kw = dict(omega=omega, inner_radius=r1, outer_radius=r2, nu=nu, start=start)
    return taylor_couette_velocity(coordinate, t, **kw), taylor_couette_velocity_dr(coordinate, t, **kw)


def _center(ref: dict) -> np.ndarray:
    return np.asarray(ref.get("center", [0.0, 0.0]), dtype=float)[:2]


def velocity(case: dict, position, t) -> np.ndarray:
    """Reference velocity (N, d) [m/s] at positions (N, d) and time t [s]."""
    position = np.asarray(position, dtype=float)
    ref = _reference(case)
    out = np.zeros_like(position)
    if ref["flow"] == "taylor_couette":
        rel = position[:, :2] - _center(ref)
        r = np.hypot(rel[:, 0], rel[:, 1])
        u_theta, _ = _profile_and_slope(case, r, t)
        out[:, 0] = -u_theta * rel[:, 1] / r
        out[:, 1] = u_theta * rel[:, 0] / r
    else:
        out[:, 0], _ = _profile_and_slope(case, position[:, 1], t)
    return out


def velocity_gradient(case: dict, position, t) -> np.ndarray:
    """Reference velocity gradient G (N, d, d) [1/s], G[:, i, j] = du_i/dx_j."""
    position = np.asarray(position, dtype=float)
    n, d = position.shape
    ref = _reference(case)
    grad = np.zeros((n, d, d))
    if ref["flow"] == "taylor_couette":
        rel = position[:, :2] - _center(ref)
        x, y = rel[:, 0], rel[:, 1]
        r = np.hypot(x, y)
        u_theta, du_dr = _profile_and_slope(case, r, t)
        f = u_theta / r  # angular velocity of the fluid
        df = (du_dr - f) / r
        grad[:, 0, 0] = -df * x * y / r
        grad[:, 0, 1] = -f - df * y**2 / r
        grad[:, 1, 0] = f + df * x**2 / r
        grad[:, 1, 1] = df * x * y / r
    else:
        _, grad[:, 0, 1] = _profile_and_slope(case, position[:, 1], t)
    return grad


@dataclass(frozen=True)
class ReferenceWall:
    """Where a wall of the reference flow is: a surface point, the normal into the fluid, its spin."""

    name: str
    point: np.ndarray
    normal: np.ndarray
    angular_velocity: float
    kind: str  # "plane" or "cylinder"
    radius: float | None = None
    center: np.ndarray | None = None


def reference_wall(case: dict, wall_name: str, *, near=None) -> ReferenceWall:
    """The reference flow's own wall nearest to the case's wall `wall_name`.

    The analytic wall position (y0, y0 + H, R1, R2) is used, not the declared surface: a case may
    declare a surface where its solver puts it, but the exact solution lives on its own walls.
    The case's wall is matched by its declared surface, else by `near` (a point (2,) [m] on or
    by the wall, e.g. the mean position of its particles, for walls found from the particles),
    else by its name (bottom/top/plate, inner/outer).
    """
    ref = _reference(case)
    wall = next((w for w in case.get("walls", []) if w.get("name") == wall_name), None)
    if wall is None and near is None:
        names = ", ".join(w.get("name", "?") for w in case.get("walls", [])) or "none"
        raise CaseError(f"the case has no wall named {wall_name!r} (walls: {names})")
    wall = wall or {}
    near = None if near is None else np.asarray(near, dtype=float)[:2]
    motion = wall.get("motion") or {}
    spin = float(np.atleast_1d(motion.get("angular_velocity", 0.0))[-1])
    surface = wall.get("surface") or {}
    if ref["flow"] == "taylor_couette":
        r1, r2 = _need(ref, "inner_radius", "outer_radius")
        center = _center(ref)
        declared = (surface.get("cylinder") or {}).get("radius")
        if declared is None and near is not None:
            declared = float(np.hypot(*(near - center)))
        if declared is None:
            declared = r1 if wall_name == "inner" else r2 if wall_name == "outer" else None
        if declared is None:
            raise CaseError(f"wall {wall_name!r} declares no cylinder surface, so it cannot be matched "
                            "to the inner or outer Taylor-Couette wall")
        inner = abs(float(declared) - r1) <= abs(float(declared) - r2)
        radius = r1 if inner else r2
        if not motion:  # undeclared motion: the reference flow's own (the estimator fits it)
            spin = float(ref["omega"]) if inner else 0.0
        normal = np.array([1.0, 0.0]) if inner else np.array([-1.0, 0.0])
        return ReferenceWall(wall_name, center + [radius, 0.0], normal, spin, "cylinder", radius, center)
    y0 = float(ref.get("y0", 0.0))
    walls_y = [y0] if ref["flow"] == "stokes_first" else [y0, y0 + _need(ref, "height")[0]]
    plane = surface.get("plane")
    if plane is not None:
        declared_y = float(plane["point"][1])
    elif near is not None:
        declared_y = float(near[1])
    elif wall_name in ("bottom", "plate"):
        declared_y = y0
    elif wall_name == "top" and len(walls_y) == 2:
        declared_y = walls_y[1]
    else:
        raise CaseError(f"wall {wall_name!r} declares no plane surface, so it cannot be matched to a "
                        "wall of the reference flow")
    if ref["flow"] == "stokes_first" and plane is not None and float(plane["normal"][1]) < 0:
        # a wall facing down on the plate's fluid: the far wall that closes a modelled domain; the
        # semi-infinite solution there is (nearly) at rest, and is evaluated where the wall is
        return ReferenceWall(wall_name, np.array([0.0, declared_y]), np.array([0.0, -1.0]), spin, "plane")
    y_wall = min(walls_y, key=lambda y: abs(y - declared_y))
    normal = np.array([0.0, 1.0]) if y_wall == y0 else np.array([0.0, -1.0])
    return ReferenceWall(wall_name, np.array([0.0, y_wall]), normal, spin, "plane")


def _tangent(normal: np.ndarray) -> np.ndarray:
    return np.array([normal[1], -normal[0]])


def wall_shear_rate(case: dict, wall_name: str, t, *, near=None) -> float:
    """Signed wall shear rate [1/s] of the reference flow on `wall_name` at time t [s] (`near`: see reference_wall)."""
    wall = reference_wall(case, wall_name, near=near)
    grad = velocity_gradient(case, wall.point[None, :], t)[0, :2, :2]
    spin = wall.angular_velocity
    grad_wall = np.array([[0.0, -spin], [spin, 0.0]])
    return float(_tangent(wall.normal) @ (grad - grad_wall) @ wall.normal)


def wall_shear_stress(case: dict, wall_name: str, t, *, near=None) -> float:
    """Signed wall shear stress [Pa] = mu * wall_shear_rate."""
    return float(case["fluid"]["viscosity"]) * wall_shear_rate(case, wall_name, t, near=near)


def _periodic_length(case: dict) -> tuple[float, float]:
    box = (case.get("periodic") or {}).get("x")
    if not box:
        raise CaseError("a plane wall's total drag needs the wall's length: declare periodic.x [lo, hi]")
    return float(box[0]), float(box[1])


def drag_per_length(case: dict, wall_name: str, t, *, near=None) -> np.ndarray:
    """Viscous force (2,) [N/m] the fluid puts on `wall_name`, per unit depth, as the case models it.

    A plane wall spans the periodic box along x; a full cylinder feels no net viscous force.
    """
    wall = reference_wall(case, wall_name, near=near)
    if wall.kind == "cylinder":
        return np.zeros(2)
    lo, hi = _periodic_length(case)
    return wall_shear_stress(case, wall_name, t, near=near) * _tangent(wall.normal) * (hi - lo)


def torque_per_length(case: dict, wall_name: str, t, *, near=None) -> float:
    """Viscous torque [N m/m] on `wall_name` per unit depth, about the flow's centre (cylinders) or the origin."""
    wall = reference_wall(case, wall_name, near=near)
    tau = wall_shear_stress(case, wall_name, t, near=near)
    tangent = _tangent(wall.normal)
    if wall.kind == "cylinder":
        arm = wall.point - wall.center
        return float(2 * np.pi * wall.radius * tau * (arm[0] * tangent[1] - arm[1] * tangent[0]))
    lo, hi = _periodic_length(case)
    mid = np.array([(lo + hi) / 2, wall.point[1]])
    return float(tau * (hi - lo) * (mid[0] * tangent[1] - mid[1] * tangent[0]))


# ----------------------------------------------------------------------------------------------
# Exact Stokes flows around bodies (PHYSICS.md section 7): kept in their own module (size), named here

from mpsshear.analytic_bodies import (  # noqa: E402,F401
    BODY_FLOWS, body_flow_field, body_flow_traction, cylinder_shear_forces, cylinder_shear_pressure,
    cylinder_shear_velocity, cylinder_shear_velocity_gradient,
    cylinder_shear_wall_traction, cylinder_strain_forces, cylinder_strain_pressure, cylinder_strain_velocity,
    cylinder_strain_velocity_gradient, cylinder_strain_wall_traction, signed_wall_shear_stress,
    sphere_stokes_forces, sphere_stokes_pressure, sphere_stokes_velocity, sphere_stokes_velocity_gradient,
    sphere_stokes_wall_traction, surface_points,
)
