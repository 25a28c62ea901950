"""Small exact Stokes flows past bodies on particle layouts, for the force tests (PHYSICS.md section 7).

Local builders, written beside (and independent of) ``mpsshear.synthetic_bodies``: a 2D cylinder of radius
``a`` at the origin in pure strain or simple shear (fluid on concentric rings from one spacing out,
an MPS wall ring on the surface and two dummy rings inside), and the 3D Stokes sphere in a uniform
stream (fluid on a jittered cubic lattice from one spacing out, a wall shell of near-uniform
Fibonacci points on the surface and two dummy shells). Fields at the particles are exact.
"""

from __future__ import annotations

import numpy as np

from mpsshear.datamodel import DUMMY, FLUID, WALL, snapshot_dataset

MU, RHO = 1.412, 1260.0


def _rings(radii, spacing, stagger=True):
    pts = []
    for k, r in enumerate(radii):
        n = max(int(round(2 * np.pi * r / spacing)), 3)
        th = (np.arange(n) + (0.5 * (k % 2) if stagger else 0.0)) * 2 * np.pi / n
        pts.append(np.column_stack([r * np.cos(th), r * np.sin(th)]))
    return np.concatenate(pts)


def cylinder_flow(flow: str, *, a: float = 1.0, per_radius: float = 20, layers: int = 9, rate: float = 1.0,
                  jitter: float = 0.0, background: float = 0.0, seed: int = 0):
    """(Dataset, exact) of a 2D cylinder in ``flow`` "strain" (u_inf = E (x, -y)) or "shear"
    (u_inf = (gamma y, 0)); ``exact`` holds functions of theta for the wall stress along e_theta and the
    wall pressure, and the exact torque."""
    l0 = a / per_radius
    fluid = _rings(a + l0 * np.arange(1, layers + 1), l0)
    rng = np.random.default_rng(seed)
    fluid = fluid + rng.uniform(-jitter * l0, jitter * l0, fluid.shape)
    wall = _rings([a], l0)
    dummy = _rings([a - l0, a - 2 * l0], l0)
    x, y = fluid[:, 0], fluid[:, 1]
    r, th = np.hypot(x, y), np.arctan2(y, x)
    E = g = rate
    if flow == "strain":
        # psi = (E/2)(r^2 - 2a^2 + a^4/r^2) sin 2theta
        ur = (E / 2) * (r**2 - 2 * a**2 + a**4 / r**2) * 2 * np.cos(2 * th) / r
        ut = -(E / 2) * (2 * r - 2 * a**4 / r**3) * np.sin(2 * th)
        p = -4 * MU * E * a**2 * np.cos(2 * th) / r**2
        exact = {"tau": lambda t: -4 * MU * E * np.sin(2 * t), "p": lambda t: -4 * MU * E * np.cos(2 * t),
                 "torque": 0.0}
    else:
        # psi = -(g/4)(r^2 - 2a^2 + a^4/r^2) cos 2theta + (g/4) r^2 - (g/2) a^2 ln(r/a)
        ur = (g / 4) * (r**2 - 2 * a**2 + a**4 / r**2) * 2 * np.sin(2 * th) / r
        ut = (g / 4) * (2 * r - 2 * a**4 / r**3) * np.cos(2 * th) - (g / 2) * r + (g / 2) * a**2 / r
        p = -2 * MU * g * a**2 * np.sin(2 * th) / r**2
        exact = {"tau": lambda t: MU * g * (2 * np.cos(2 * t) - 1), "p": lambda t: -2 * MU * g * np.sin(2 * t),
                 "torque": -2 * np.pi * MU * g * a**2}
    vel = np.column_stack([ur * np.cos(th) - ut * np.sin(th), ur * np.sin(th) + ut * np.cos(th)])
    pos = np.concatenate([fluid, wall, dummy])
    v = np.concatenate([vel, np.zeros((len(wall) + len(dummy), 2))])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(wall), WALL), np.full(len(dummy), DUMMY)])
    pressure = np.concatenate([p, np.zeros(len(wall) + len(dummy))]) + background
    case = {"dimension": 2, "fluid": {"density": RHO, "viscosity": MU}, "spacing": l0,
            "walls": [{"name": "cylinder", "surface": {"cylinder": {"center": [0.0, 0.0], "radius": a}},
                       "motion": {"velocity": [0.0, 0.0], "angular_velocity": 0.0, "center": [0.0, 0.0]}}]}
    ds = snapshot_dataset(pos, v, kind, np.inf, arrays={"pressure": pressure},
                          attrs={"wall_surface_offset_spacings": 0.0}, case=case)
    return ds, exact


def _fibonacci(r, spacing):
    n = max(int(round(4 * np.pi * r**2 / spacing**2)), 8)
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    s = np.sqrt(1 - z * z)
    return r * np.column_stack([s * np.cos(phi), s * np.sin(phi), z])


def sphere_flow(*, a: float = 1.0, per_radius: float = 10, layers: int = 8, speed: float = 1.0,
                jitter: float = 0.15, background: float = 0.0, seed: int = 0, declare: bool = False):
    """(Dataset, exact) of the Stokes sphere of radius ``a`` at the origin in the stream U e_x: exact
    viscous 4 pi mu a U, pressure 2 pi mu a U along x."""
    l0 = a / per_radius
    n = int(np.ceil((a + (layers + 1) * l0) / l0))
    g = np.arange(-n, n + 1) * l0 + 0.5 * l0
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    grid = grid + rng.uniform(-jitter * l0, jitter * l0, grid.shape)
    r = np.linalg.norm(grid, axis=1)
    fluid = grid[(r >= a + l0 * (1 - jitter)) & (r <= a + layers * l0)]
    wall = _fibonacci(a, l0)
    dummy = np.concatenate([_fibonacci(a - l0, l0), _fibonacci(a - 2 * l0, l0)])
    U = speed
    x = fluid
    rr = np.linalg.norm(x, axis=1)[:, None]
    ex = np.array([1.0, 0.0, 0.0])
    xx = x[:, :1]
    u = (U * ex - (3 * a / 4) * (U * ex / rr + U * xx * x / rr**3)
         - (a**3 / 4) * (U * ex / rr**3 - 3 * U * xx * x / rr**5))
    p = -1.5 * MU * a * U * xx[:, 0] / rr[:, 0] ** 3
    pos = np.concatenate([fluid, wall, dummy])
    v = np.concatenate([u, np.zeros((len(wall) + len(dummy), 3))])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(wall), WALL), np.full(len(dummy), DUMMY)])
    pressure = np.concatenate([p, np.zeros(len(wall) + len(dummy))]) + background
    wall_cfg = {"name": "sphere", "motion": {"velocity": [0.0, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 0.0],
                                             "center": [0.0, 0.0, 0.0]}}
    if declare:
        wall_cfg["surface"] = {"sphere": {"center": [0.0, 0.0, 0.0], "radius": a}}
    case = {"dimension": 3, "fluid": {"density": RHO, "viscosity": MU}, "spacing": l0, "walls": [wall_cfg]}
    ds = snapshot_dataset(pos, v, kind, np.inf, arrays={"pressure": pressure},
                          attrs={"wall_surface_offset_spacings": 0.0}, case=case)
    exact = {"viscous": 4 * np.pi * MU * a * U, "pressure": 2 * np.pi * MU * a * U, "total": 6 * np.pi * MU * a * U,
             "p": lambda n: -1.5 * MU * U * n[..., 0] / a}
    return ds, exact
