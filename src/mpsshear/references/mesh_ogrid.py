"""A structured O-grid around a circle in a rectangle, as an isoparametric quadratic triangle mesh.

The rectangle ``[-L/2, L/2] x [-H/2, H/2]`` holds a circle of radius ``a`` at its centre, the
origin (centred coordinates keep scikit-fem's inverse isoparametric map, an absolute Newton
tolerance of 1e-12, within reach of round-off on fine meshes). Vertex (k, j):
angle ``phi_k`` (uniform within each of the four sides' angular ranges, the rectangle's corners
on mesh lines) and ray parameter ``t_j`` in [0, 1] (graded towards the circle); the point is
``((1 - t) a + t R(phi)) e(phi)``, ``R(phi)`` the distance from the centre to the rectangle
along the ray. Each quad is split into two triangles. The quadratic mesh's edge nodes are the
images of the edges' parameter midpoints, so the circle is represented by parabolic arcs
through exact points (geometric error O(h^3) per edge) and the x = -+L/2 and y = -+H/2
boundaries carry matching nodes for periodicity. Lengths in m.
"""

from __future__ import annotations

import math

import numpy as np


def _angles(L: float, H: float, n_theta: int) -> np.ndarray:
    """(n_theta,) angles [rad] from -phi_c upward: ``n_lr`` per vertical side, ``n_tb`` per horizontal
    side, uniform within each, the corners ``+-phi_c``, ``pi -+ phi_c`` included."""
    pc = math.atan2(H, L)
    n_lr = max(2, int(round(n_theta * pc / math.pi)))  # per side: share of the angle 4 pc of 2 pi
    n_tb = max(2, n_theta // 2 - n_lr)
    sides = [(-pc, pc, n_lr), (pc, math.pi - pc, n_tb), (math.pi - pc, math.pi + pc, n_lr), (math.pi + pc, 2 * math.pi - pc, n_tb)]
    return np.concatenate([lo + (hi - lo) * np.arange(n) / n for lo, hi, n in sides])


def ray_length(phi: np.ndarray, L: float, H: float) -> np.ndarray:
    """Distance [m] from the rectangle's centre to its boundary along angles ``phi`` (M,)."""
    c, s = np.abs(np.cos(phi)), np.abs(np.sin(phi))
    with np.errstate(divide="ignore"):
        return np.minimum(np.where(c > 0, 0.5 * L / c, np.inf), np.where(s > 0, 0.5 * H / s, np.inf))


def _map(phi: np.ndarray, t: np.ndarray, a: float, L: float, H: float) -> np.ndarray:
    R = ray_length(phi, L, H)
    r = (1 - t) * a + t * R
    return np.stack([r * np.cos(phi), r * np.sin(phi)])


def ogrid(a: float, L: float, H: float, n_theta: int, n_radial: int, grading: float = 1.6):
    """Quadratic triangle mesh (skfem ``MeshTri2``) of the rectangle minus the circle.

    ``n_theta`` vertices around the circle, ``n_radial`` cells along each ray, ``t_j = (j/n)^grading``
    (cells small at the circle, where the gradients are). Returns the mesh.
    """
    from skfem import Basis, ElementTriP2, MeshTri1, MeshTri2

    phi = _angles(L, H, n_theta)
    nt = len(phi)
    tj = (np.arange(n_radial + 1) / n_radial) ** grading
    K, J = np.meshgrid(np.arange(nt), np.arange(n_radial + 1), indexing="ij")
    idx = K * (n_radial + 1) + J
    points = _map(phi[K.ravel()], tj[J.ravel()], a, L, H)
    k0, j0 = np.meshgrid(np.arange(nt), np.arange(n_radial), indexing="ij")
    k1 = (k0 + 1) % nt
    v00, v10, v01, v11 = idx[k0, j0], idx[k1, j0], idx[k0, j0 + 1], idx[k1, j0 + 1]
    tri = np.concatenate([np.stack([v00, v10, v11]).reshape(3, -1), np.stack([v00, v11, v01]).reshape(3, -1)], axis=1)
    m1 = MeshTri1(points, tri)
    # the edge nodes: the map at the parameter midpoint of each edge (angles unwrapped across 2 pi)
    kv = np.arange(m1.p.shape[1]) // (n_radial + 1)
    jv = np.arange(m1.p.shape[1]) % (n_radial + 1)
    f0, f1 = m1.facets
    p0, p1 = phi[kv[f0]], phi[kv[f1]]
    p1 = np.where(p1 - p0 > math.pi, p1 - 2 * math.pi, np.where(p0 - p1 > math.pi, p1 + 2 * math.pi, p1))
    mid = _map(0.5 * (p0 + p1), 0.5 * (tj[jv[f0]] + tj[jv[f1]]), a, L, H)
    doflocs = Basis(m1, ElementTriP2()).doflocs.copy()
    doflocs[:, m1.p.shape[1]:] = mid
    return MeshTri2(doflocs, m1.t)
