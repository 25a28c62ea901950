"""Exact Stokes flows around bodies at rest (PHYSICS.md section 7), re-exported by :mod:`mpsshear.analytic`.

Three flows, each as plain functions over arrays of points:

- ``cylinder_strain_*``: 2D cylinder of radius ``a`` at ``center`` in pure strain, far field
  ``u_inf = E (x, -y)`` (``E`` = ``strain_rate`` [1/s]);
- ``cylinder_shear_*``: 2D cylinder held still in simple shear, far field ``u_inf = (gamma y, 0)``
  (``gamma`` = ``shear_rate`` [1/s]); it is the strain flow turned by 45 degrees with
  ``E = gamma / 2`` plus the held cylinder in a rigid rotation ``-gamma / 2`` (``u_theta = Omega (r - a^2/r)``);
- ``sphere_stokes_*``: 3D sphere of radius ``a`` in a uniform stream ``U`` (a vector, [m/s]).

For every flow: ``*_velocity(points) -> (N, d)`` [m/s], ``*_velocity_gradient(points) -> (N, d, d)``
with ``G[n, i, j] = du_i/dx_j`` [1/s], ``*_pressure(points) -> (N,)`` [Pa] (gauge: 0 far away), and
``*_wall_traction(points) -> (N, d)`` [Pa], the viscous traction ``mu (G + G^T) n`` of the fluid on the
body at the surface point nearest each given point (``n`` from the body into the fluid; on the no-slip
wall it is tangential: the wall shear stress vector). In 2D :func:`signed_wall_shear_stress` gives it
along ``t = (n_y, -n_x)``, the sign convention of docs/ARCHITECTURE.md. ``*_forces(...)`` give the exact
force of the fluid on the body [N/m in 2D, N in 3D] and torque [N in 2D: N m per m; N m in 3D] about
the centre, split into viscous and pressure parts.

Positions in m, viscosity ``mu`` dynamic [Pa s]; points (N, d) or (d,).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "cylinder_strain_velocity", "cylinder_strain_velocity_gradient", "cylinder_strain_pressure",
    "cylinder_strain_wall_traction", "cylinder_strain_forces",
    "cylinder_shear_velocity", "cylinder_shear_velocity_gradient", "cylinder_shear_pressure",
    "cylinder_shear_wall_traction", "cylinder_shear_forces",
    "sphere_stokes_velocity", "sphere_stokes_velocity_gradient", "sphere_stokes_pressure",
    "sphere_stokes_wall_traction", "sphere_stokes_forces",
    "surface_points", "signed_wall_shear_stress",
]


def _points(points, dim: int, center) -> np.ndarray:
    """Points (N, dim) relative to ``center`` (default the origin)."""
    x = np.atleast_2d(np.asarray(points, dtype=float))
    if x.shape[-1] != dim:
        raise ValueError(f"points must have {dim} components, got shape {x.shape}")
    c = np.zeros(dim) if center is None else np.asarray(center, dtype=float)
    return x - c


def surface_points(points, *, radius: float, center=None) -> tuple[np.ndarray, np.ndarray]:
    """Foot points on the circle/sphere of ``radius`` [m] at ``center`` and the unit normals into the fluid.

    ``points`` (N, d) [m], none at the centre. Returns ``(foot (N, d) [m], normal (N, d))``.
    """
    x = np.atleast_2d(np.asarray(points, dtype=float))
    c = np.zeros(x.shape[1]) if center is None else np.asarray(center, dtype=float)
    rel = x - c
    r = np.linalg.norm(rel, axis=1, keepdims=True)
    if np.any(r == 0):
        raise ValueError("a point lies at the body centre: its surface foot point is undefined")
    n = rel / r
    return c + radius * n, n


def signed_wall_shear_stress(traction, normal) -> np.ndarray:
    """2D wall shear stress (N,) [Pa] along ``t = (n_y, -n_x)`` from a traction (N, 2) and normals (N, 2)."""
    traction = np.atleast_2d(traction)
    normal = np.atleast_2d(normal)
    return traction[:, 0] * normal[:, 1] - traction[:, 1] * normal[:, 0]


def _traction(gradient_fn, points, mu, radius, center, **kw) -> np.ndarray:
    foot, n = surface_points(points, radius=radius, center=center)
    g = gradient_fn(foot, radius=radius, center=center, **kw)
    return mu * np.einsum("nij,nj->ni", g + np.swapaxes(g, 1, 2), n)


# ----------------------------------------------------------------------------------------------
# 2D cylinder in pure strain: psi = E x y (1 - a^2/r^2)^2 (u = dpsi/dy, v = -dpsi/dx)


def _strain_parts(x, a):
    """f = (1 - a^2/r^2)^2 and g = f'(r)/r, h = g'(r)/r at points x (N, 2) relative to the centre."""
    r2 = np.einsum("ni,ni->n", x, x)
    q = a * a / r2
    f = (1.0 - q) ** 2
    g = 4.0 * q / r2 * (1.0 - q)
    h = (-16.0 * q + 24.0 * q * q) / (r2 * r2)
    return f, g, h


def cylinder_strain_velocity(points, *, strain_rate: float, radius: float, center=None) -> np.ndarray:
    """Velocity (N, 2) [m/s] around a cylinder of ``radius`` [m] in the pure strain E (x, -y), E [1/s]."""
    x = _points(points, 2, center)
    f, g, _ = _strain_parts(x, radius)
    px, py = x[:, 0], x[:, 1]
    return strain_rate * np.column_stack([px * (f + py * py * g), -py * (f + px * px * g)])


def cylinder_strain_velocity_gradient(points, *, strain_rate: float, radius: float, center=None) -> np.ndarray:
    """Velocity gradient (N, 2, 2) [1/s], ``G[n, i, j] = du_i/dx_j``, of :func:`cylinder_strain_velocity`."""
    x = _points(points, 2, center)
    f, g, h = _strain_parts(x, radius)
    px, py = x[:, 0], x[:, 1]
    r2g = (px * px + py * py) * g
    out = np.empty((len(x), 2, 2))
    out[:, 0, 0] = f + r2g + px * px * py * py * h
    out[:, 0, 1] = 3 * px * py * g + px * py**3 * h
    out[:, 1, 0] = -(3 * px * py * g + px**3 * py * h)
    out[:, 1, 1] = -out[:, 0, 0]
    return strain_rate * out


def cylinder_strain_pressure(points, *, strain_rate: float, radius: float, mu: float, center=None) -> np.ndarray:
    """Pressure (N,) [Pa]: ``p = -4 mu E a^2 cos(2 theta) / r^2`` (0 far away)."""
    x = _points(points, 2, center)
    r2 = np.einsum("ni,ni->n", x, x)
    cos2 = (x[:, 0] ** 2 - x[:, 1] ** 2) / r2
    return -4.0 * mu * strain_rate * radius**2 * cos2 / r2


def cylinder_strain_wall_traction(points, *, strain_rate: float, radius: float, mu: float,
                                  center=None) -> np.ndarray:
    """Viscous traction (N, 2) [Pa] at the foot points: ``-4 mu E sin(2 theta) e_theta``."""
    return _traction(cylinder_strain_velocity_gradient, points, mu, radius, center, strain_rate=strain_rate)


def cylinder_strain_forces(*, strain_rate: float, radius: float, mu: float) -> dict:
    """Exact force per unit length (2,) [N/m] and torque per unit length [N] on the cylinder: all zero."""
    zero = np.zeros(2)
    return {"viscous_force": zero, "pressure_force": zero.copy(), "total_force": zero.copy(),
            "viscous_torque": 0.0, "pressure_torque": 0.0, "torque": 0.0}


# ----------------------------------------------------------------------------------------------
# 2D cylinder in simple shear = strain turned by 45 degrees (E = gamma/2) + held cylinder in rotation


_R45 = np.array([[1.0, -1.0], [1.0, 1.0]]) / np.sqrt(2.0)  # e_x -> the strain's stretching axis (1, 1)/sqrt 2


def _rotation_velocity_gradient(x, omega, a):
    """Gradient (N, 2, 2) of u = omega (1 - a^2/r^2) (-y, x) at points x relative to the centre."""
    r2 = np.einsum("ni,ni->n", x, x)
    k = 1.0 - a * a / r2
    c = 2.0 * a * a / (r2 * r2)
    px, py = x[:, 0], x[:, 1]
    out = np.empty((len(x), 2, 2))
    out[:, 0, 0] = -c * px * py
    out[:, 0, 1] = -k - c * py * py
    out[:, 1, 0] = k + c * px * px
    out[:, 1, 1] = c * px * py
    return omega * out


def cylinder_shear_velocity(points, *, shear_rate: float, radius: float, center=None) -> np.ndarray:
    """Velocity (N, 2) [m/s] around a cylinder held still in the simple shear (gamma y, 0), gamma [1/s]."""
    x = _points(points, 2, center)
    strain = cylinder_strain_velocity(x @ _R45, strain_rate=0.5 * shear_rate, radius=radius) @ _R45.T
    r2 = np.einsum("ni,ni->n", x, x)
    spin = -0.5 * shear_rate * (1.0 - radius**2 / r2)
    return strain + spin[:, None] * np.column_stack([-x[:, 1], x[:, 0]])


def cylinder_shear_velocity_gradient(points, *, shear_rate: float, radius: float, center=None) -> np.ndarray:
    """Velocity gradient (N, 2, 2) [1/s], ``G[n, i, j] = du_i/dx_j``, of :func:`cylinder_shear_velocity`."""
    x = _points(points, 2, center)
    g = cylinder_strain_velocity_gradient(x @ _R45, strain_rate=0.5 * shear_rate, radius=radius)
    return _R45 @ g @ _R45.T + _rotation_velocity_gradient(x, -0.5 * shear_rate, radius)


def cylinder_shear_pressure(points, *, shear_rate: float, radius: float, mu: float, center=None) -> np.ndarray:
    """Pressure (N,) [Pa]: ``p = -2 mu gamma a^2 sin(2 theta) / r^2`` (0 far away)."""
    x = _points(points, 2, center)
    r2 = np.einsum("ni,ni->n", x, x)
    return -2.0 * mu * shear_rate * radius**2 * (2.0 * x[:, 0] * x[:, 1] / r2) / r2


def cylinder_shear_wall_traction(points, *, shear_rate: float, radius: float, mu: float,
                                 center=None) -> np.ndarray:
    """Viscous traction (N, 2) [Pa] at the foot points: ``mu gamma (2 cos(2 theta) - 1) e_theta``."""
    return _traction(cylinder_shear_velocity_gradient, points, mu, radius, center, shear_rate=shear_rate)


def cylinder_shear_forces(*, shear_rate: float, radius: float, mu: float) -> dict:
    """Exact force per unit length (2,) [N/m] (zero) and torque per unit length [N] about the centre:
    ``-2 pi mu gamma a^2``, all of it viscous (the pressure acts through the centre)."""
    zero = np.zeros(2)
    torque = -2.0 * np.pi * mu * shear_rate * radius**2
    return {"viscous_force": zero, "pressure_force": zero.copy(), "total_force": zero.copy(),
            "viscous_torque": torque, "pressure_torque": 0.0, "torque": torque}


# ----------------------------------------------------------------------------------------------
# 3D Stokes sphere: u = U alpha(r) - (U.x) x beta(r)


def _sphere_parts(x, a):
    r = np.linalg.norm(x, axis=1)
    alpha = 1.0 - 0.75 * a / r - 0.25 * a**3 / r**3
    beta = 0.75 * a / r**3 - 0.75 * a**3 / r**5
    dalpha = 0.75 * a / r**2 + 0.75 * a**3 / r**4
    dbeta = -2.25 * a / r**4 + 3.75 * a**3 / r**6
    return r, alpha, beta, dalpha, dbeta


def _stream(stream) -> np.ndarray:
    u = np.asarray(stream, dtype=float)
    if u.shape != (3,):
        raise ValueError(f"stream must be a 3-vector [m/s], got {stream!r}")
    return u


def sphere_stokes_velocity(points, *, stream, radius: float, center=None) -> np.ndarray:
    """Velocity (N, 3) [m/s] of Stokes flow past a sphere of ``radius`` [m] at rest, far field ``stream`` (3,)."""
    x = _points(points, 3, center)
    u = _stream(stream)
    _, alpha, beta, _, _ = _sphere_parts(x, radius)
    return alpha[:, None] * u - ((x @ u) * beta)[:, None] * x


def sphere_stokes_velocity_gradient(points, *, stream, radius: float, center=None) -> np.ndarray:
    """Velocity gradient (N, 3, 3) [1/s], ``G[n, i, j] = du_i/dx_j``, of :func:`sphere_stokes_velocity`."""
    x = _points(points, 3, center)
    u = _stream(stream)
    r, _, beta, dalpha, dbeta = _sphere_parts(x, radius)
    ux = x @ u
    out = (dalpha / r)[:, None, None] * u[None, :, None] * x[:, None, :]
    out -= beta[:, None, None] * x[:, :, None] * u[None, None, :]
    out -= (ux * beta)[:, None, None] * np.eye(3)[None]
    out -= (ux * dbeta / r)[:, None, None] * x[:, :, None] * x[:, None, :]
    return out


def sphere_stokes_pressure(points, *, stream, radius: float, mu: float, center=None) -> np.ndarray:
    """Pressure (N,) [Pa]: ``p = -(3/2) mu a (U . x) / r^3`` (0 far away)."""
    x = _points(points, 3, center)
    r = np.linalg.norm(x, axis=1)
    return -1.5 * mu * radius * (x @ _stream(stream)) / r**3


def sphere_stokes_wall_traction(points, *, stream, radius: float, mu: float, center=None) -> np.ndarray:
    """Viscous traction (N, 3) [Pa] at the foot points: ``(3 mu / 2a) (U - (U . n) n)``."""
    return _traction(sphere_stokes_velocity_gradient, points, mu, radius, center, stream=_stream(stream))


def sphere_stokes_forces(*, stream, radius: float, mu: float) -> dict:
    """Exact force (3,) [N] on the sphere: ``6 pi mu a U`` = ``4 pi mu a U`` viscous + ``2 pi mu a U`` pressure;
    torque (3,) [N m] about the centre: zero."""
    u = _stream(stream)
    zero = np.zeros(3)
    return {"viscous_force": 4.0 * np.pi * mu * radius * u, "pressure_force": 2.0 * np.pi * mu * radius * u,
            "total_force": 6.0 * np.pi * mu * radius * u,
            "viscous_torque": zero, "pressure_torque": zero.copy(), "torque": zero.copy()}


# ----------------------------------------------------------------------------------------------
# One flow named by a dict (as the synthetic bodies' Dataset attr ``body_flow`` holds it)

#: flow name -> (strength keyword, dimension, {field: function})
BODY_FLOWS = {
    "cylinder_strain": ("strain_rate", 2, {
        "velocity": cylinder_strain_velocity, "velocity_gradient": cylinder_strain_velocity_gradient,
        "pressure": cylinder_strain_pressure, "wall_traction": cylinder_strain_wall_traction,
        "forces": cylinder_strain_forces}),
    "cylinder_shear": ("shear_rate", 2, {
        "velocity": cylinder_shear_velocity, "velocity_gradient": cylinder_shear_velocity_gradient,
        "pressure": cylinder_shear_pressure, "wall_traction": cylinder_shear_wall_traction,
        "forces": cylinder_shear_forces}),
    "sphere_stokes": ("stream", 3, {
        "velocity": sphere_stokes_velocity, "velocity_gradient": sphere_stokes_velocity_gradient,
        "pressure": sphere_stokes_pressure, "wall_traction": sphere_stokes_wall_traction,
        "forces": sphere_stokes_forces}),
}
_NEEDS_MU = ("pressure", "wall_traction", "forces")


def _flow(spec: dict):
    name = spec.get("flow")
    if name not in BODY_FLOWS:
        raise ValueError(f"body flow {name!r} is unknown: use one of {', '.join(BODY_FLOWS)}")
    return BODY_FLOWS[name]


def body_flow_field(spec: dict, field: str, points=None):
    """One field of the body flow ``spec`` (``{"flow": name, <strength>, "radius", "center", "mu"}``).

    ``field`` is ``velocity`` (N, d), ``velocity_gradient`` (N, d, d), ``pressure`` (N,),
    ``wall_traction`` (N, d) at ``points`` (N, d) [m], or ``forces`` (no points: the exact force dict).
    """
    key, _, fns = _flow(spec)
    if field not in fns:
        raise ValueError(f"body flow field {field!r} is unknown: use one of {', '.join(fns)}")
    kw = {key: spec[key], "radius": spec["radius"]}
    if field in _NEEDS_MU:
        kw["mu"] = spec["mu"]
    if field == "forces":
        return fns[field](**kw)
    return fns[field](points, center=spec.get("center"), **kw)


def body_flow_traction(spec: dict, points) -> np.ndarray:
    """Exact viscous wall traction (N, d) [Pa] of the body flow ``spec`` at the foot points of ``points``."""
    return body_flow_field(spec, "wall_traction", points)
