"""Scene ``cylinder_array``: a square periodic array of circular cylinders (one cylinder of radius
``a`` at the centre of an L x L cell, periodic in x and y), driven by a body force along x; or,
with ``channel``, one cylinder between two no-slip walls at y = 0 and y = H, periodic along x
(PySPH's ``periodic_cylinders``: L = 0.12, H = 0.08, a = 0.02, nu = 1e-4, fx = 2.5e-4).

Layout (``l0 = a / resolution``): the cylinder as the annulus's inner cylinder is built,
concentric rings at ``r_k = a + k l0`` with ``round(2 pi r_k / l0)`` particles, odd rings turned
by half a step; ring 0 is the wall row ON the circle, rings -1, -2 the dummies inside, rings
1..m (m <= 2) fluid. Beyond them the square lattice of spacing l0 (``((i + 1/2) l0, (j + 1/2) l0)``;
in the channel ``y = j l0`` with wall rows at y = 0 and H and two dummy rows behind each), the
points with ``r < a + (m + 1/2) l0`` left out. So ``L = n l0`` exactly; the solid fraction
``c = pi a^2 / L^2`` is the asked one up to the rounding of ``L`` to whole spacings (the case
records the built value).

Forcing: with ``accel`` not given, the body force is chosen from the asked Reynolds number
``Re = U 2a / nu`` (U the superficial velocity: the fluid's flux per unit cell width) through
Sangani & Acrivos' Stokes drag ``K(c) = F/(mu U)`` (1982, Table 1; F = G L^2 per cylinder for a
mean pressure gradient G): a body force g on the fluid is the gradient G = rho g, so
``g = K(c) nu U / L^2``. Inertia raises the drag, so above Re ~ 1 the run reaches a somewhat
lower Re than asked. The channel has no tabulated drag: it needs ``accel``.
"""

from __future__ import annotations

import math

import numpy as np

from .boundary import Wall
from .errors import SolverError
from .neighbors import Box
from .scene_base import GLYCERIN, Scene, _positive

NAME = "cylinder_array"

#: Sangani & Acrivos (1982) Table 1: solid fraction -> F/(mu U) of the square array (Stokes)
SANGANI_ACRIVOS = {0.05: 15.56, 0.10: 24.83, 0.20: 51.53, 0.30: 102.90, 0.40: 217.89, 0.50: 532.55}

CYLINDER_ARRAY_SPEC = {
    "description": "square periodic array of cylinders (channel=true: one cylinder between walls), body force along x",
    "resolution": 10, "resolution_means": "a / l0 (spacings per cylinder radius)", "t_end": None, "dt_out": None,
    "params": {"solid_fraction": 0.2, "reynolds": 0.1, "accel": None, "radius": 0.02, "channel": False,
               "length": None, "height": None, **GLYCERIN},
    # remesh at half the common disorder threshold: at 0.004 the disorder that builds up around the
    # cylinder slows the flow by up to 17 % before the first remesh (a/l0 = 10, Stokes, c = 0.2;
    # superficial velocity -10 % on average over t = 1-3 s, oscillating +-7 %); at 0.002, -1.8 %.
    # density_positions: the mixed source's density term gamma rho l0^2/dt^2 (n - n0)/n0, at a
    # diffusion-limited step (dt ~ l0^2/nu), is a pressure ~ 1/Re times the flow's: it swamped the
    # Stokes pressure (C_p L2 1.16 of the max, total force +43 %); on the positions only it keeps
    # the density in check without entering the velocity or the written pressure. laplacian=consistent:
    # the rings round the cylinder are no lattice, where the MPS Laplacian's lam n0 is off (near-wall
    # velocity 5.3 % RMS off the FEM, 1.5 % consistent). Measured: docs/cylinder_array.md
    "scheme": {"remesh_disorder": 0.002, "density_positions": True, "laplacian": "consistent"},
}

#: The Stokes start-up from rest, finite elements stepped in time (benchmarks/measure_cylinder_array_end_time.py
#: --sweep, 64x16 O-grid, BDF2): the time after which the superficial velocity stays within 0.5 % of
#: the steady one. Array: in units of ``tau`` (cylinder_tau), per solid fraction (its slowest mode
#: decays in 1.2-1.8 tau, not tau: the quasi-steady drag law is only an estimate). Channel: in units
#: of ``H^2 / (pi^2 nu)``, per L / H, then per a / H (a / H = 0: the cylinder-free channel's
#: ln(96 / (pi^4 0.005)) = 5.28; a cylinder, and a shorter cell, only shorten it).
STEADY_TAUS = {0.05: 6.48, 0.10: 7.04, 0.20: 7.93, 0.30: 8.67, 0.40: 9.39}
CHANNEL_STEADY = {
    1.5: {0.0: 5.284, 0.05: 2.493, 0.10: 1.836, 0.15: 1.347, 0.20: 0.966, 0.25: 0.663, 0.30: 0.429, 0.35: 0.246},
    3.0: {0.0: 5.284, 0.05: 3.396, 0.10: 2.709, 0.15: 2.094, 0.20: 1.545, 0.25: 1.074, 0.30: 0.690, 0.35: 0.396},
}
#: the default end time is this many times the 0.5 % time, so the last third of a run (what the study
#: and the benchmarks average over) is steady to 0.5 %: the solver itself approaches a little slower
#: than the finite elements (a/l0 = 10, c = 0.2: at 1.13 s 0.7 % below its own steady U, the FEM
#: 0.46 %; PySPH's channel: 1.2 % below at the FEM's 0.5 % time, steady within its noise from 1.2 times it)
T_END_MARGIN = 1.5


def sangani_acrivos_drag(c: float) -> float:
    """F/(mu U) of the square array at solid fraction ``c`` (Stokes): Sangani & Acrivos' table
    interpolated in log K over c in [0.05, 0.5], their small-c series below 0.05."""
    if c < 0.05:
        return 4.0 * math.pi / (-0.5 * math.log(c) - 0.738 + c - 0.887 * c * c + 2.038 * c ** 3)
    cs = np.array(list(SANGANI_ACRIVOS))
    return float(np.exp(np.interp(c, cs, np.log(list(SANGANI_ACRIVOS.values())))))


def _geometry(resolution: float, p: dict) -> dict:
    """The cell's numbers, parameters checked: a, l0 [m], ncol, nrow (lattice counts), L, H [m],
    channel (bool), c (built solid fraction), m (fluid rings)."""
    a = _positive("radius", p["radius"], NAME)
    if not resolution >= 3:
        raise SolverError(f"{NAME}: resolution {resolution} gives fewer than 3 spacings per radius (the dummy rings need a > 2 l0): give --resolution 5 or more.")
    l0 = a / resolution
    channel = bool(p.get("channel"))
    if channel:
        L = _positive("length", p["length"], NAME) if p.get("length") is not None else 6.0 * a
        H = _positive("height", p["height"], NAME) if p.get("height") is not None else 4.0 * a
        ncol, nrow = int(round(L / l0)), int(round(H / l0))
        L, H = ncol * l0, nrow * l0
        gaps = {"between neighbouring cylinders (length - 2 radius)": L - 2 * a, "between the cylinder and a wall (height/2 - radius)": H / 2 - a}
        c = math.pi * a * a / (L * H)
    else:
        c_asked = _positive("solid_fraction", p["solid_fraction"], NAME)
        if c_asked >= math.pi / 4:
            raise SolverError(f"{NAME}: solid_fraction {c_asked} makes neighbouring cylinders touch or overlap (the square array's limit is pi/4 = 0.785): give --param solid_fraction=0.2, for example (0.05-0.4).")
        ncol = nrow = int(round(a * math.sqrt(math.pi / c_asked) / l0))
        L = H = ncol * l0
        gaps = {"between neighbouring cylinders (L - 2a)": L - 2 * a}
        c = math.pi * a * a / (L * L)
    for what, gap in gaps.items():
        if gap < 3 * l0 - 1e-9 * l0:
            raise SolverError(f"{NAME}: the gap {what} is {gap / l0:.2f} spacings at resolution {resolution}, fewer than 3: raise --resolution or lower --param solid_fraction.")
    half_gap = min(L / 2, H / 2) - a
    m = max(0, min(2, int(math.floor(half_gap / l0 - 0.5))))
    return {"a": a, "l0": l0, "ncol": ncol, "nrow": nrow, "L": L, "H": H, "channel": channel, "c": c, "m": m}


def _rings(g: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ring particles around the origin: positions (M, 2), kind (M,), ring index (M,)."""
    a, l0 = g["a"], g["l0"]
    parts, kinds, ks = [], [], []
    for k in range(-2, g["m"] + 1):  # a loop over a few rings, not particles
        r = a + k * l0
        n = max(3, int(round(2 * math.pi * r / l0)))
        theta = 2 * np.pi * (np.arange(n) + 0.5 * (k % 2)) / n
        parts.append(np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1))
        kinds.append(np.full(n, 0 if k > 0 else (1 if k == 0 else 2)))
        ks.append(np.full(n, k))
    return np.concatenate(parts), np.concatenate(kinds), np.concatenate(ks)


def _lattice(g: dict, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lattice particles: positions (M, 2), kind (M,), wall index (M,) (-1 fluid, 1 bottom, 2 top)."""
    l0, ncol, nrow = g["l0"], g["ncol"], g["nrow"]
    x = (np.arange(ncol) + 0.5) * l0
    if g["channel"]:
        j = np.arange(-2, nrow + 3)
        y = j * l0
    else:
        j = np.zeros(nrow, dtype=int) + 1
        y = (np.arange(nrow) + 0.5) * l0
    X, Y = np.meshgrid(x, y, indexing="xy")
    J = np.broadcast_to(j[:, None], X.shape).ravel()
    pos = np.stack([X.ravel(), Y.ravel()], axis=1)
    keep = np.linalg.norm(pos - centre, axis=1) >= g["a"] + (g["m"] + 0.5) * l0
    if g["channel"]:
        kind = np.where((J >= 1) & (J <= nrow - 1), 0, np.where((J == 0) | (J == nrow), 1, 2))
        wall_of = np.where(J <= 0, 1, np.where(J >= nrow, 2, -1))
        keep |= kind != 0
    else:
        kind = np.zeros(len(J), dtype=int)
        wall_of = np.full(len(J), -1)
    return pos[keep], kind[keep], wall_of[keep]


def cylinder_accel(p: dict, g: dict) -> float:
    """The body force [m/s^2] along x: ``accel`` if given, else from ``reynolds`` (module docstring)."""
    if p.get("accel") is not None:
        return float(p["accel"])
    if g["channel"]:
        raise SolverError(f"{NAME}: channel=true has no tabulated drag to choose the body force from reynolds: give --param accel=2.5e-4 (PySPH's periodic_cylinders), for example.")
    re = _positive("reynolds", p["reynolds"], NAME)
    nu = _positive("viscosity", p["viscosity"], NAME) / _positive("density", p["density"], NAME)
    U = re * nu / (2 * g["a"])
    return sangani_acrivos_drag(g["c"]) * nu * U / (g["L"] * g["L"])


def _peak_speed(p: dict, g: dict, accel: float) -> float:
    """An estimate [m/s] of the steady peak fluid speed: Sangani & Acrivos' superficial velocity
    times the gap's narrowing and a parabola's 3/2 (array); the Poiseuille centre-line speed
    without the cylinder, an upper bound (channel)."""
    nu = float(p["viscosity"]) / float(p["density"])
    if g["channel"]:
        return abs(accel) * g["H"] ** 2 / (8 * nu)
    U = abs(accel) * g["L"] ** 2 / (sangani_acrivos_drag(g["c"]) * nu)
    return 1.5 * U / (1 - 2 * g["a"] / g["L"])


def cylinder_tau(p: dict, g: dict) -> float:
    """Time constant [s] of the start-up from rest: the array's quasi-steady drag law,
    ``dU/dt = (1 - c) (g - K(c) nu U / L^2)``, gives ``tau = L^2 / ((1 - c) K(c) nu)``; the channel's
    slowest Poiseuille mode ``H^2 / (pi^2 nu)``."""
    nu = float(p["viscosity"]) / float(p["density"])
    if g["channel"]:
        return g["H"] ** 2 / (math.pi ** 2 * nu)
    return g["L"] ** 2 / ((1 - g["c"]) * sangani_acrivos_drag(g["c"]) * nu)


def steady_time(p: dict, g: dict) -> float:
    """The time [s] after which a Stokes start-up from rest stays within 0.5 % of its steady
    superficial velocity: :data:`STEADY_TAUS` (array, per solid fraction) or :data:`CHANNEL_STEADY`
    (channel, per L / H and a / H) interpolated linearly: the array's extended along its last interval
    above c = 0.4; the channel's held at its ends in a / H (above the largest: shorter still)."""
    def interp(table, x):
        return float(np.interp(x, np.array(list(table)), np.array(list(table.values()))))

    if not g["channel"]:
        cs, ys = list(STEADY_TAUS), list(STEADY_TAUS.values())
        c = g["c"]
        value = interp(STEADY_TAUS, c) if c <= cs[-1] else ys[-1] + (c - cs[-1]) * (ys[-1] - ys[-2]) / (cs[-1] - cs[-2])
        return value * cylinder_tau(p, g)
    # linear in H / L (the cylinders per unit length) between the rows, towards the cylinder-free
    # channel's value at H / L = 0 beyond the longest cell, the shortest row's below the shortest
    a_h, h_l = g["a"] / g["H"], g["H"] / g["L"]
    rows = sorted(CHANNEL_STEADY)  # L / H
    at = {1.0 / r: interp(CHANNEL_STEADY[r], a_h) for r in rows}
    at[0.0] = CHANNEL_STEADY[rows[0]][0.0]
    return interp(dict(sorted(at.items())), h_l) * cylinder_tau(p, g)


def cylinder_t_end(resolution: float, p: dict) -> float:
    """Default end time [s]: :data:`T_END_MARGIN` times :func:`steady_time`, so that the superficial
    velocity is steady to 0.5 % over the last third of the run. Measured with the finite elements'
    start-up and the solver's own U(t) (benchmarks/measure_cylinder_array_end_time.py): the default
    array (c = 0.196 built, a/l0 = 10) 1.68 s, where 8 quasi-steady time constants (1.13 s, the
    default before) left the FEM's U 0.46 % and the solver's 0.7 % below steady, 1.4 % and 1.1 % at
    0.8 of it; PySPH's channel (a / H = 0.25) 6.5 s, where 8 H^2 / (pi^2 nu) = 52 s was 8 times too long."""
    return T_END_MARGIN * steady_time(p, _geometry(resolution, p))


def cylinder_layout_size(resolution: float, p: dict) -> tuple[int, float]:
    """(particles, l0 [m]) without building the arrays (the builder's checks): an upper bound, the
    lattice counted before the cylinder is cut out of it."""
    g = _geometry(resolution, p)
    ring = sum(max(3, int(round(2 * math.pi * (g["a"] + k * g["l0"]) / g["l0"]))) for k in range(-2, g["m"] + 1))
    rows = g["nrow"] + 5 if g["channel"] else g["nrow"]
    return ring + g["ncol"] * rows, g["l0"]


def cylinder_speed_scale(resolution: float, p: dict, t_end: float) -> float:
    """Largest speed [m/s] a run from rest to ``t_end`` [s] should reach (feasibility.py)."""
    g = _geometry(resolution, p)
    accel = cylinder_accel(p, g)
    return min(_peak_speed(p, g, accel), abs(accel) * t_end)


def build_cylinder_array(resolution: float, p: dict, re_factor: float) -> Scene:
    """The scene (module docstring); its case declares the cylinder, the periodic box, the body force."""
    rho, mu = _positive("density", p["density"], NAME), _positive("viscosity", p["viscosity"], NAME)
    g = _geometry(resolution, p)
    accel = cylinder_accel(p, g)
    a, L, H, l0 = g["a"], g["L"], g["H"], g["l0"]
    centre = np.array([L / 2, H / 2])
    rpos, rkind, _ = _rings(g)
    lpos, lkind, lwall = _lattice(g, centre)
    pos = np.concatenate([rpos + centre, lpos])
    kind = np.concatenate([rkind, lkind]).astype(np.int32)
    wall_of = np.concatenate([np.where(rkind == 0, -1, 0), lwall])
    walls = [Wall("cylinder", "circle", centre, radius=a, fluid_outside=True)]
    periodic = {"x": [0.0, float(L)]}
    if g["channel"]:
        walls += [Wall("bottom", "plane", np.array([0.0, 0.0]), normal=np.array([0.0, 1.0])),
                  Wall("top", "plane", np.array([0.0, H]), normal=np.array([0.0, -1.0]))]
        box = Box.make(2, {0: (0.0, L)})
    else:
        periodic["y"] = [0.0, float(H)]
        box = Box.make(2, {0: (0.0, L), 1: (0.0, H)})
    case = {
        "schema": "mpsshear-case/1",
        "dimension": 2,
        "fluid": {"density": rho, "viscosity": mu},
        "spacing": float(l0),
        "periodic": periodic,
        "kinds": {"field": "kind", "fluid": [0], "wall": [1], "dummy": [2]},
        "walls": [w.case_entry() for w in walls],
        "body_force": [float(accel), 0.0],
    }

    def inside(x):
        ok = np.linalg.norm(x - centre, axis=1) > a
        if g["channel"]:
            ok &= (x[:, 1] > 0) & (x[:, 1] < H)
        return ok

    return Scene(NAME, pos, kind, wall_of, walls, box, l0, rho, mu, np.array([accel, 0.0]),
                 max(_peak_speed(p, g, accel), 1e-12), case, inside)


def describe(resolution: float, p: dict) -> dict:
    """The built cell's numbers for a report: radius, spacing, L, H [m], solid fraction, body force
    [m/s^2], the Reynolds number Sangani & Acrivos' drag predicts (array) and the time constant [s]."""
    g = _geometry(resolution, p)
    accel = cylinder_accel(p, g)
    out = {"radius": g["a"], "spacing": g["l0"], "length": g["L"], "height": g["H"], "solid_fraction": g["c"],
           "channel": g["channel"], "accel": accel, "tau": cylinder_tau(p, g)}
    if not g["channel"]:
        nu = float(p["viscosity"]) / float(p["density"])
        out["reynolds_expected"] = accel * g["L"] ** 2 / (sangani_acrivos_drag(g["c"]) * nu) * 2 * g["a"] / nu
    return out
