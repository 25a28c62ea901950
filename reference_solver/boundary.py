"""Walls: declared surfaces, rigid motion, mirror points and the no-slip velocities of wall and
dummy particles (2D).

Each wall is a plane (``point``, unit ``normal`` into the fluid) or a circle (``center``,
``radius``, fluid outside or inside), moving rigidly with ``velocity`` (2,) [m/s] and
``omega`` [rad/s] about ``axis_center``. Its wall particles lie ON the surface (the MPS
convention); its dummy particles sit behind it at depths l0 and 2 l0.

No-slip, switchable (``wall_velocity``):

- ``"mirror"`` (the source paper): a dummy at depth ``delta`` takes the fluid velocity at its
  mirror point (depth ``delta`` on the fluid side) mirrored relative to the wall velocity:
  ``v_d = v_w(x_d) - (v(x_m) - v_w(x_m))``. Exact for a profile linear in the wall distance.
- ``"extrapolate"``: quadratic extrapolation through the no-slip value,
  ``v_d = v_w(x_d) - 3 (v(x_m) - v_w(x_m)) + (v(x_m2) - v_w(x_m2))`` with ``x_m2`` at depth
  ``2 delta`` on the fluid side; exact for a profile quadratic in the wall distance (the
  parabola of Poiseuille flow), the ghost-particle idea of Marrone et al. (2011, CMAME 200)
  taken to second order.
- ``"rigid"``: dummies simply move with the wall (no mirroring).

Wall particles always carry the wall's rigid-body velocity ``v_w(x)``. Fluid velocities at
mirror points come from a moving-least-squares fit (quadratic, Wendland weight, over fluid and
wall particles; linear where the quadratic fit is ill-conditioned).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Wall:
    """One rigid wall in 2D. Lengths in m, velocities in m/s, ``omega`` in rad/s."""

    name: str
    shape: str  # "plane" or "circle"
    point: np.ndarray  # plane: a point on it; circle: its centre (2,)
    normal: np.ndarray | None = None  # plane: unit normal into the fluid (2,)
    radius: float | None = None  # circle radius [m]
    fluid_outside: bool = True  # circle: fluid at r > radius
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    omega: float = 0.0
    axis_center: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def velocity_at(self, x: np.ndarray) -> np.ndarray:
        """Rigid-body velocity (M, 2) [m/s] of the wall's motion at points ``x`` (M, 2)."""
        rel = x - self.axis_center
        return self.velocity + self.omega * np.stack([-rel[:, 1], rel[:, 0]], axis=1)

    def moved(self, x0: np.ndarray, t: float) -> np.ndarray:
        """Positions (M, 2) at time ``t`` [s] of wall-attached points that were at ``x0`` at t = 0."""
        c, s = np.cos(self.omega * t), np.sin(self.omega * t)
        rel = x0 - self.axis_center
        rot = np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], axis=1)
        return self.axis_center + rot + self.velocity * t

    def depth(self, x: np.ndarray) -> np.ndarray:
        """Distance (M,) [m] of points ``x`` behind the surface (negative on the fluid side)."""
        if self.shape == "plane":
            return -(x - self.point) @ self.normal
        s = np.linalg.norm(x - self.point, axis=1)
        return (self.radius - s) if self.fluid_outside else (s - self.radius)

    def inward(self, x: np.ndarray) -> np.ndarray:
        """Unit normal (M, 2) into the fluid at the surface point nearest each of ``x`` (M, 2)."""
        if self.shape == "plane":
            return np.broadcast_to(self.normal, x.shape).copy()
        rel = x - self.point
        e = rel / np.linalg.norm(rel, axis=1)[:, None]
        return e if self.fluid_outside else -e

    def case_entry(self) -> dict:
        """This wall in the case.json ``walls`` shape (DESIGN.md)."""
        if self.shape == "plane":
            surface = {"plane": {"point": [float(v) for v in self.point], "normal": [float(v) for v in self.normal]}}
        else:
            surface = {"cylinder": {"center": [float(v) for v in self.point], "radius": float(self.radius)}}
        entry = {"name": self.name, "surface": surface}
        if self.omega != 0.0:
            entry["motion"] = {"angular_velocity": float(self.omega), "center": [float(v) for v in self.axis_center]}
            if np.any(self.velocity != 0.0):
                entry["motion"]["velocity"] = [float(v) for v in self.velocity]
        else:
            entry["motion"] = {"velocity": [float(v) for v in self.velocity]}
        return entry


def mirror_points(walls: list[Wall], wall_of: np.ndarray, x: np.ndarray, factor: float) -> np.ndarray:
    """Points (M, 2) at depth ``factor * delta`` on the fluid side of each boundary point ``x`` (M, 2).

    ``wall_of`` (M,) is the wall index of each point and ``delta`` its depth behind the surface;
    ``factor = 1`` gives the mirror image.
    """
    out = np.empty_like(x)
    for k, wall in enumerate(walls):  # a loop over the few walls, not over particles
        sel = wall_of == k
        if not sel.any():
            continue
        xs = x[sel]
        delta = wall.depth(xs)
        out[sel] = xs + (1.0 + factor) * delta[:, None] * wall.inward(xs)
    return out


def wall_velocity(walls: list[Wall], wall_of: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Rigid-body velocity (M, 2) [m/s] of each point's own wall at points ``x`` (M, 2)."""
    out = np.zeros_like(x)
    for k, wall in enumerate(walls):
        sel = wall_of == k
        if sel.any():
            out[sel] = wall.velocity_at(x[sel])
    return out


def mls_values(
    q_index: np.ndarray,
    dx: np.ndarray,
    r: np.ndarray,
    values: np.ndarray,
    m: int,
    h: float,
    scale: float,
) -> np.ndarray:
    """Moving-least-squares fit evaluated at M query points.

    ``q_index`` (P,) names the query point of each (query, data) pair, ``dx`` (P, 2) [m] the data
    point minus the query point, ``r`` (P,) [m] their distance, ``values`` (P, k) the data values.
    Quadratic basis with the Wendland C2 weight of support ``h`` [m]; ``scale`` [m] normalises
    the basis. Where the quadratic moment matrix is ill-conditioned (or has too few points) the
    linear fit is used, and the Shepard average where even that fails. Returns (m, k).
    """
    near = r < h  # pairs at or beyond the support add nothing
    if not near.all():
        q_index, dx, r, values = q_index[near], dx[near], r[near], values[near]
    q = r / h
    t = np.maximum(1.0 - q, 0.0)
    wt = t * t
    wt *= wt
    wt *= 1.0 + 4.0 * q
    ex, ey = dx[:, 0] / scale, dx[:, 1] / scale
    basis = [np.ones_like(ex), ex, ey, ex * ex, ex * ey, ey * ey]
    nb, k = len(basis), values.shape[1]
    weighted = [wt * c for c in basis]
    mom = np.empty((m, nb, nb))
    for i in range(nb):  # the 21 distinct moments and 6 k right-hand sides, one bincount each
        for j in range(i, nb):
            mom[:, i, j] = mom[:, j, i] = np.bincount(q_index, weighted[i] * basis[j], minlength=m)
    rhs = np.empty((m, nb, k))
    for i in range(nb):
        for c in range(k):
            rhs[:, i, c] = np.bincount(q_index, weighted[i] * values[:, c], minlength=m)
    out = np.full((m, k), np.nan)
    count = np.bincount(q_index, wt > 0, minlength=m)
    for size in (6, 3):  # quadratic, then linear where it fails
        todo = np.flatnonzero(np.isnan(out[:, 0]) & (count >= size + 1))
        if not len(todo):
            continue
        a = mom[todo][:, :size, :size]
        diag = np.sqrt(np.einsum("mii->mi", a))
        scaled = a / (diag[:, :, None] * diag[:, None, :])
        # determinant of the unit-diagonal scaling: in (0, 1], tiny when ill-conditioned
        good = np.linalg.det(scaled) > 1e-9
        idx = todo[good]
        if len(idx):
            out[idx] = np.linalg.solve(a[good], rhs[idx][:, :size, :])[:, 0, :]
    rest = np.isnan(out[:, 0]) & (mom[:, 0, 0] > 0)
    out[rest] = rhs[rest][:, 0, :] / mom[rest][:, 0, 0][:, None]
    return out
