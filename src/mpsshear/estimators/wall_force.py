"""``wall_force``: the classical particle-interaction estimate (how MPS codes get body forces).

Formula: the MPS viscous Laplacian force between every solid particle k (wall and dummy rows of a
body) and every fluid particle j within ``r_e`` (the radius, default 2.1 spacings),
``F_k = mu (2 d / (lambda n0)) l0^d sum_j (v_j - V_wall(x_k)) w(r_kj)``, ``w(r) = r_e / r - 1``,
with ``n0`` and ``lambda`` of the ideal square (cubic) lattice. Each solid particle's force goes to
the nearest facing wall particle of its body; the stress there is ``tau = F . t / dS`` and the shear
rate ``tau / mu``.

When it fits: as the baseline to beat. It needs the solver's own kernel and lattice constants, is
first order at best, and is biased wherever the wall rows do not carry the no-slip velocity the
solver used (mirrored dummies, SPH wall rows). No fit: ``condition`` and ``std_error`` are NaN.

Walls whose rows start inside the surface (SPH codes: the surface half a spacing beyond the first
wall row, ``wall_surface_offset_spacings = 0.5``) break its premise that the wall row carries the
wall velocity ON the surface: the fluid's velocity differences to the rows are those of a profile
shifted by the offset, and the sum reads about half the stress (exactly -50.0 % on plane Couette,
-51 to -59 % on the issue-18 bodies). No correction follows from the sum alone, so every wall point
whose surface point lies more than :data:`ROW_OFFSET_LIMIT` spacings from its wall particle is
``assumption_violated`` (NaN), with one warning naming the fix (a fit method, e.g. ``compatible``).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial import cKDTree

from mpsshear import geometry
from mpsshear.estimators import status as st
from mpsshear.neighbors import finite_rows

DEFAULT_RADIUS = 2.1  # spacings
DEFAULT_FALLBACK = ()
#: [spacings] a surface point this far from its wall particle: the rows start inside the surface
ROW_OFFSET_LIMIT = 0.25


def lattice_constants(spacing: float, radius: float, dimension: int) -> tuple[float, float]:
    """``(n0, lambda)`` of the MPS weight ``r_e / r - 1`` on the ideal lattice; lambda in [m^2]."""
    m = int(np.ceil(radius / spacing)) + 1
    grid = np.stack(np.meshgrid(*[np.arange(-m, m + 1)] * dimension, indexing="ij"), -1).reshape(-1, dimension)
    r = np.linalg.norm(grid, axis=1) * spacing
    r = r[(r > 0) & (r < radius)]
    w = radius / r - 1.0
    return float(w.sum()), float((r * r * w).sum() / w.sum())


def estimate(scene, *, radius, fallback=(), intercept=None, max_condition=None):
    """Shear rate per facing wall particle: the summed Laplacian force per unit viscosity, per element."""
    dim, l0 = scene.dimension, scene.spacing
    m = scene.n_walls
    n0, lam = lattice_constants(l0, radius, dim)
    coef = 2 * dim / (lam * n0) * l0**dim  # [m^(d-2)]: times mu * velocity * weight -> force
    pairs = scene.neighbors(scene.fluid_position, scene.solid_position, radius, box=scene.box)
    k, j = pairs.query, pairs.index
    body = scene.solid_body[k]
    wall_v = np.zeros((len(scene.solid_position), dim))
    for b, spec in enumerate(scene.bodies):
        mine = scene.solid_body == b
        if mine.any():
            wall_v[mine] = geometry.rigid_velocity(spec.motion, scene.solid_position[mine])
    dv = scene.fluid_velocity[j] - wall_v[k]
    good = finite_rows(dv)
    w = np.where(good, radius / np.maximum(pairs.distance, 1e-12 * l0) - 1.0, 0.0)
    dv = np.where(good[:, None], dv, 0.0)
    force_k = np.stack([np.bincount(k, w * dv[:, a], len(scene.solid_position)) for a in range(dim)], axis=1)
    force_k *= coef  # per unit viscosity
    count_k = np.bincount(k[good], minlength=len(scene.solid_position))

    # each solid particle's force goes to the nearest facing wall particle of the same body
    owner = np.full(len(scene.solid_position), -1)
    for b in range(len(scene.bodies)):
        facing = np.flatnonzero((scene.body == b) & ~scene.bad)
        solids = np.flatnonzero(scene.solid_body == b)
        if not len(facing) or not len(solids):
            continue
        from mpsshear.neighbors import _frame, _tree_coordinates

        origin, span = _frame(scene.solid_position[solids], scene.wall_position[facing])
        pts, size = _tree_coordinates(scene.wall_position[facing], scene.box, origin, span)
        qs, _ = _tree_coordinates(scene.solid_position[solids], scene.box, origin, span)
        _, nearest = cKDTree(pts, boxsize=size).query(qs, k=1)
        owner[solids] = facing[nearest]
    has = owner >= 0
    force = np.stack([np.bincount(owner[has], force_k[has, a], m) for a in range(dim)], axis=1)
    count = np.bincount(owner[has], count_k[has], m)
    traction = force / scene.element[:, None]
    rate = np.einsum("mkd,md->mk", scene.tangents, traction)
    status = np.where(count > 0, st.OK, st.NO_FLUID).astype(np.int8)
    status[scene.bad] = st.BAD_INPUT
    offset = np.linalg.norm(scene.point - scene.wall_position, axis=1) / l0
    inside = (offset > ROW_OFFSET_LIMIT) & ~scene.bad
    if inside.any():
        status[inside] = st.ASSUMPTION_VIOLATED
        warnings.warn(f"wall_force: {int(inside.sum())} wall particles lie {np.median(offset[inside]):.2g} spacings "
                      "inside their wall surface (SPH-style wall rows); the MPS interaction sum assumes the wall row "
                      "on the surface and reads about half the stress there: flagged assumption_violated; use a fit "
                      "method (--method compatible)", stacklevel=2)
    rate[status >= st.FAILED] = np.nan
    return {"shear_rate": rate, "std_error": np.full_like(rate, np.nan), "condition": np.full(m, np.nan),
            "n_neighbors": count.astype(np.int64), "status": status, "radius": np.full(m, float(radius))}
