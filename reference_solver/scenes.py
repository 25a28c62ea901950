"""The scenes: particle layouts, walls, body force and case metadata, each modelling only what
it needs (2D, SI units).

Layouts (``l0`` the spacing, rows of wall particles ON the declared surfaces):

- channels (``poiseuille``, ``couette``, ``stokes_first``): a square lattice; the bottom wall row at
  ``y = 0``, fluid rows at ``y = l0 ... H - l0``, the top wall row at ``y = H``, two dummy rows
  behind each wall. So ``H = resolution * l0`` is exactly the distance between the declared wall
  surfaces. Periodic along x over ``ncol`` columns: by default the short strip
  ``ceil(3 r_e / l0)`` columns long (the flow is uniform along x), or ``length`` [m] rounded to
  whole columns (the paper's 0.5 m).
- ``taylor_couette``: concentric rings. The gap ``R2 - R1`` is split into ``K = round(resolution)``
  radial intervals of ``dr = (R2 - R1)/K`` (so the paper's 37.5 gives K = 38, dr = 1.97 mm); ring
  ``k`` has radius ``R1 + k dr`` (k = -2..K+2) and ``round(2 pi r_k / dr)`` particles, odd rings
  rotated by half a step. Rings 0 and K are the wall rows on the cylinders, rings -2, -1 and
  K+1, K+2 the dummies. The inner cylinder (wall and dummies) rotates rigidly at ``omega``.

Every builder returns a :class:`Scene`; :data:`SCENES` holds the defaults as data.
"""

from __future__ import annotations

import math

import numpy as np

from .boundary import Wall
from .cylinder_array import CYLINDER_ARRAY_SPEC, build_cylinder_array, cylinder_layout_size, cylinder_speed_scale, cylinder_t_end
from .errors import SolverError
from .neighbors import Box
from .scene_base import GLYCERIN, Scene, _positive


#: Scheme options common to all scenes (``--param K=V``), see solver.py for their meaning.
SCHEME_DEFAULTS = {
    "re_factor": 2.1,  # r_e / l0
    "courant": 0.2,  # dt <= courant * l0 / max|u|
    "diffusion": 0.2,  # dt <= diffusion * l0^2 / nu
    "source": "mixed",  # standard | mixed | divergence
    "gamma": 0.05,  # weight of the number-density term in the mixed source
    "gradient": "min",  # min | own
    "corrective": True,  # Khayyer & Gotoh corrective matrix on the pressure gradient
    "corrective_divergence": True,  # the same matrix on the divergence of the mixed source
    "shifting": 0.0,  # A of the Fickian particle shifting (0: off; Lind et al. 2012 use 1-6)
    "wall_velocity": "extrapolate",  # mirror | extrapolate | rigid
    "closure": "project",  # project | compressibility
    "compressibility": 1e-3,  # eps: diagonal shift relative to the Laplacian diagonal
    "n0_reference": "initial",  # initial (each particle's own initial n) | lattice
    "pressure_solver": "auto",  # auto | direct | amg
    "velocity_limit": 5.0,  # blow-up if max|u| > velocity_limit * characteristic speed
    "density_low": 0.5,  # blow-up if a fluid n_i/n0_i leaves [density_low, density_high]
    "density_high": 1.5,
    "laplacian": "mps",  # viscous Laplacian: mps (Koshizuka & Oka) | consistent (first-order, viscous.py)
    "residual_min": True,  # min-form repulsion of the pressure minus its local linear fit (gradient.py)
    "repulsion": 3.0,  # strength of that repulsion (1: the min form's)
    "gradient_at_start": True,  # pressure gradient on the step's start geometry, not x* (gradient.py)
    "density_positions": False,  # mixed source: the density term's pressure moves positions, not velocities
    "projection": "approximate",  # approximate (PPE matrix: MPS Laplacian) | exact (-D G of the operators used, projection.py)
    "exact_beta": 0.1,  # projection=exact: weight of the MPS Laplacian in the blended matrix (null-mode stabiliser)
    "exact_remove_mean": True,  # projection=exact: remove the source's mean first (measured: blow-up 0.57 s with, 0.26 s without)
    "exact_adjoint": 0.0,  # projection=exact: weight theta of -D^T in the gradient (1 - theta) G - theta D^T
    "exact_dummies": "rigid",  # projection=exact: dummy velocities in its divergence: rigid | tangential | same (as u*)
    "exact_geometry": "star",  # projection=exact: D and G at x* (star) or at the step's start (start)
    "exact_solve": "blend",  # projection=exact: solve the blend (blend) or -D G itself by GMRES, the blend preconditioning (gmres)
    "exact_density": "source",  # projection=exact etc.: the density term in the source (source) or moving the positions only (positions)
    "exact_repulsion": 0.0,  # projection=exact: strength of the residual min-form repulsion added to G (gradient.py)
    "remesh": 0,  # every this many steps the fluid is put back on its initial layout (remesh.py; 0: off)
    "remesh_disorder": 0.004,  # remesh when std(n/n0) over the fluid exceeds this after a step (0: off)
    "remesh_transfer": "streamwise",  # remesh: the velocity carried to the node by the gradient along the stream (streamwise), all of it (gradient) or none
}

#: What an option's absence means in a solver.json written before the option existed: the value
#: that reproduces how that code behaved, where it is not the option's default (remeshing was added
#: on by default; the runs before it never remeshed).
ABSENT_MEANS = {"remesh": 0, "remesh_disorder": 0.0}

#: The source paper's own configuration (``--param scheme=paper``).
PAPER_SCHEME = {
    "source": "standard",
    "gradient": "min",
    "corrective": False,
    "corrective_divergence": False,
    "residual_min": False,
    "repulsion": 1.0,
    "gradient_at_start": False,
    "remesh": 0,
    "remesh_disorder": 0.0,
    "wall_velocity": "mirror",
    "n0_reference": "lattice",
    "closure": "compressibility",
    # not the paper's (it states no closure for its periodic channel): with the standard source
    # the weak default (1e-3) lets the closed-domain pressure grow until the run blows up at
    # t ~ 0.5 s (Poiseuille, resolution 20); 0.05 keeps it bounded (see README.md)
    "compressibility": 0.05,
}

#: Scene name -> defaults: ``resolution`` (what it counts), ``t_end`` and ``dt_out`` [s], ``params``.
SCENES = {
    "poiseuille": {
        "description": "plane Poiseuille flow started from rest by a body force along x, periodic strip",
        "resolution": 20, "resolution_means": "H / l0", "t_end": 1.0, "dt_out": 0.1,
        "params": {"accel": 0.5, "height": 0.2, "length": None, **GLYCERIN},
    },
    "couette": {
        "description": "plane Couette flow started from rest, top wall moving at speed along x, periodic strip",
        "resolution": 20, "resolution_means": "H / l0", "t_end": 1.0, "dt_out": 0.1,
        "params": {"speed": 0.5, "height": 0.2, "length": None, **GLYCERIN},
    },
    "taylor_couette": {
        "description": "Taylor-Couette flow started from rest, inner cylinder rotating at omega, outer fixed",
        "resolution": 15, "resolution_means": "(R2 - R1) / l0", "t_end": 0.5, "dt_out": 0.05,
        "params": {"omega": 5.0, "inner_radius": 0.05, "outer_radius": 0.125, **GLYCERIN},
    },
    "stokes_first": {
        "description": "Stokes' first problem: bottom plate started impulsively at speed, fixed wall far above",
        "resolution": 40, "resolution_means": "height / l0", "t_end": 0.5, "dt_out": 0.05,
        "params": {"speed": 0.5, "height": 0.2, "length": None, **GLYCERIN},
    },
    "cylinder_array": CYLINDER_ARRAY_SPEC,  # t_end and dt_out from the parameters: default_times
}


def _channel_grid(scene: str, resolution: float, p: dict, re_factor: float) -> tuple[int, int, float, float]:
    """(rows, columns, l0 [m], height [m]) of a channel's lattice, parameters checked."""
    height = _positive("height", p["height"], scene)
    rows = int(round(resolution))
    if abs(rows - resolution) > 1e-9 or rows < 4:
        raise SolverError(f"{scene}: resolution {resolution} must be a whole number >= 4 (rows across the channel): give --resolution 20, for example.")
    l0 = height / rows
    if p.get("length") is None:
        ncol = int(math.ceil(3.0 * re_factor))
    else:
        ncol = int(round(_positive("length", p["length"], scene) / l0))
        ncol = max(ncol, int(math.ceil(2.0 * (re_factor + 0.5))))
    return rows, ncol, l0, height


def _channel(scene: str, resolution: float, p: dict, re_factor: float, moving: dict[str, float]) -> tuple:
    """Square-lattice channel: positions, kinds, wall index, walls, box, l0, ncol."""
    rows, ncol, l0, height = _channel_grid(scene, resolution, p, re_factor)
    j = np.arange(-2, rows + 3)
    i = np.arange(ncol)
    X, Y = np.meshgrid((i + 0.5) * l0, j * l0, indexing="xy")
    jj = np.broadcast_to(j[:, None], X.shape)
    pos = np.stack([X.ravel(), Y.ravel()], axis=1)
    jj = jj.ravel()
    kind = np.where((jj >= 1) & (jj <= rows - 1), 0, np.where((jj == 0) | (jj == rows), 1, 2)).astype(np.int32)
    wall_of = np.where(jj <= 0, 0, np.where(jj >= rows, 1, -1))
    walls = [
        Wall("bottom", "plane", np.array([0.0, 0.0]), normal=np.array([0.0, 1.0]), velocity=np.array([moving.get("bottom", 0.0), 0.0])),
        Wall("top", "plane", np.array([0.0, height]), normal=np.array([0.0, -1.0]), velocity=np.array([moving.get("top", 0.0), 0.0])),
    ]
    box = Box.make(2, {0: (0.0, ncol * l0)})
    return pos, kind, wall_of, walls, box, l0, ncol, height


def _channel_case(p: dict, walls: list, l0: float, ncol: int, reference: dict, accel: float = 0.0) -> dict:
    return {
        "schema": "mpsshear-case/1",
        "dimension": 2,
        "fluid": {"density": float(p["density"]), "viscosity": float(p["viscosity"])},
        "spacing": float(l0),
        "periodic": {"x": [0.0, float(ncol * l0)]},
        "kinds": {"field": "kind", "fluid": [0], "wall": [1], "dummy": [2]},
        "walls": [w.case_entry() for w in walls],
        "reference": reference,
        "body_force": [float(accel), 0.0],
    }


def _fluid(p: dict, scene: str) -> tuple[float, float]:
    return _positive("density", p["density"], scene), _positive("viscosity", p["viscosity"], scene)


def build_poiseuille(resolution: float, p: dict, re_factor: float) -> Scene:
    rho, mu = _fluid(p, "poiseuille")
    accel = float(p["accel"])
    pos, kind, wall_of, walls, box, l0, ncol, H = _channel("poiseuille", resolution, p, re_factor, {})
    nu = mu / rho
    case = _channel_case(p, walls, l0, ncol, {"flow": "poiseuille", "accel": accel, "height": H, "y0": 0.0}, accel)
    return Scene("poiseuille", pos, kind, wall_of, walls, box, l0, rho, mu, np.array([accel, 0.0]),
                 max(abs(accel) * H * H / (8 * nu), 1e-12), case, lambda x: (x[:, 1] > 0) & (x[:, 1] < H))


def build_couette(resolution: float, p: dict, re_factor: float) -> Scene:
    rho, mu = _fluid(p, "couette")
    speed = float(p["speed"])
    pos, kind, wall_of, walls, box, l0, ncol, H = _channel("couette", resolution, p, re_factor, {"top": speed})
    case = _channel_case(p, walls, l0, ncol, {"flow": "couette", "speed": speed, "height": H, "y0": 0.0})
    return Scene("couette", pos, kind, wall_of, walls, box, l0, rho, mu, np.zeros(2), max(abs(speed), 1e-12),
                 case, lambda x: (x[:, 1] > 0) & (x[:, 1] < H))


def build_stokes_first(resolution: float, p: dict, re_factor: float) -> Scene:
    rho, mu = _fluid(p, "stokes_first")
    speed = float(p["speed"])
    pos, kind, wall_of, walls, box, l0, ncol, H = _channel("stokes_first", resolution, p, re_factor, {"bottom": speed})
    walls[0].name = "plate"
    case = _channel_case(p, walls, l0, ncol, {"flow": "stokes_first", "speed": speed, "y0": 0.0})
    return Scene("stokes_first", pos, kind, wall_of, walls, box, l0, rho, mu, np.zeros(2), max(abs(speed), 1e-12),
                 case, lambda x: (x[:, 1] > 0) & (x[:, 1] < H))


def _annulus_rings(resolution: float, p: dict) -> tuple[int, float, float, float, np.ndarray]:
    """(K radial intervals, dr [m], R1, R2 [m], particles per ring (K + 5,) for rings -2..K+2),
    parameters checked."""
    R1 = _positive("inner_radius", p["inner_radius"], "taylor_couette")
    R2 = _positive("outer_radius", p["outer_radius"], "taylor_couette")
    if R2 <= R1:
        raise SolverError(f"taylor_couette: outer_radius {R2} must exceed inner_radius {R1}: fix --param outer_radius=... or inner_radius=...")
    K = int(round(resolution))
    if K < 4:
        raise SolverError(f"taylor_couette: resolution {resolution} gives fewer than 4 radial intervals: give --resolution 15, for example.")
    dr = (R2 - R1) / K
    if R1 - 2 * dr <= 0:
        raise SolverError(f"taylor_couette: resolution {resolution} is too coarse for inner_radius {R1} (the dummy rings need R1 > 2 l0): raise --resolution.")
    radii = R1 + np.arange(-2, K + 3) * dr
    counts = np.maximum(3, np.round(2 * np.pi * radii / dr)).astype(np.int64)
    return K, dr, R1, R2, counts


def build_taylor_couette(resolution: float, p: dict, re_factor: float) -> Scene:
    rho, mu = _fluid(p, "taylor_couette")
    omega = float(p["omega"])
    K, dr, R1, R2, counts = _annulus_rings(resolution, p)
    parts = []
    for k, n in zip(range(-2, K + 3), counts):  # a loop over rings (tens), not particles
        r = R1 + k * dr
        theta = 2 * np.pi * (np.arange(n) + 0.5 * (k % 2)) / n
        kind = 0 if 0 < k < K else (1 if k in (0, K) else 2)
        wall = -1 if kind == 0 else (0 if k <= 0 else 1)
        parts.append((np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1), np.full(n, kind), np.full(n, wall)))
    pos = np.concatenate([a for a, _, _ in parts])
    kind = np.concatenate([b for _, b, _ in parts]).astype(np.int32)
    wall_of = np.concatenate([c for _, _, c in parts])
    centre = np.zeros(2)
    walls = [
        Wall("inner", "circle", centre, radius=R1, fluid_outside=True, omega=omega, axis_center=centre),
        Wall("outer", "circle", centre, radius=R2, fluid_outside=False),
    ]
    case = {
        "schema": "mpsshear-case/1",
        "dimension": 2,
        "fluid": {"density": rho, "viscosity": mu},
        "spacing": float(dr),
        "periodic": {},
        "kinds": {"field": "kind", "fluid": [0], "wall": [1], "dummy": [2]},
        "walls": [w.case_entry() for w in walls],
        "reference": {"flow": "taylor_couette", "omega": omega, "inner_radius": R1, "outer_radius": R2, "center": [0.0, 0.0]},
        "body_force": [0.0, 0.0],
    }

    def inside(x):
        r = np.linalg.norm(x, axis=1)
        return (r > R1) & (r < R2)

    return Scene("taylor_couette", pos, kind, wall_of, walls, Box.make(2), dr, rho, mu, np.zeros(2),
                 max(abs(omega) * R1, 1e-12), case, inside)


BUILDERS = {
    "poiseuille": build_poiseuille,
    "couette": build_couette,
    "taylor_couette": build_taylor_couette,
    "stokes_first": build_stokes_first,
    "cylinder_array": build_cylinder_array,
}


def default_times(scene: str, resolution: float, p: dict) -> tuple[float, float]:
    """(t_end, dt_out) [s] of a scene by default: its SCENES entry, or where that is None computed
    from the parameters (cylinder_array: steady to 0.5 %, ten snapshots)."""
    spec = SCENES[scene]
    if spec["t_end"] is not None:
        return float(spec["t_end"]), float(spec["dt_out"])
    t_end = float(f"{cylinder_t_end(resolution, p):.3g}")
    return t_end, t_end / 10


def layout_size(scene: str, resolution: float, p: dict, re_factor: float) -> tuple[int, float]:
    """(particles, l0 [m]) of a scene's layout without building it (the same rules and checks as
    its builder), so that a run too big to make is refused before any array is allocated."""
    if scene == "cylinder_array":
        return cylinder_layout_size(resolution, p)
    if scene == "taylor_couette":
        _, dr, _, _, counts = _annulus_rings(resolution, p)
        return int(counts.sum()), dr
    rows, ncol, l0, _ = _channel_grid(scene, resolution, p, re_factor)
    return ncol * (rows + 5), l0


def speed_scale(scene: str, p: dict, t_end: float, resolution: float | None = None) -> float:
    """The largest speed [m/s] a run from rest to ``t_end`` [s] should reach: the moving wall's
    speed (Couette, Stokes), ``omega R1`` (Taylor-Couette), or for Poiseuille the smaller of the
    steady centre-line speed ``|a| H^2/(8 nu)`` and ``|a| t_end`` (the start-up is monotone and
    no faster than free acceleration); cylinder_array: its own (cylinder_array.py, needs ``resolution``)."""
    if scene == "cylinder_array":
        return cylinder_speed_scale(resolution, p, t_end)
    if scene == "taylor_couette":
        return abs(float(p["omega"])) * float(p["inner_radius"])
    if scene == "poiseuille":
        a, H = abs(float(p["accel"])), float(p["height"])
        nu = float(p["viscosity"]) / float(p["density"])
        return min(a * H * H / (8.0 * nu), a * t_end)
    return abs(float(p["speed"]))

