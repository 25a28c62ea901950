"""MPS operators over a directed pair list (PHYSICS.md section 1), all by ``np.bincount``.

A :class:`PairGeometry` holds, for P directed pairs (i -> j), the arrays ``I``, ``J`` (P,),
``dx = x_j - x_i`` (P, d) [m] (minimum image), ``r`` (P,) [m] and ``w`` (P,) (the MPS weight,
0 beyond ``r_e``). Particle fields are (N,) or (N, k) arrays. No loop over particles or pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernel import weight
from .neighbors import Box


@dataclass
class PairGeometry:
    """Directed pairs at one configuration: I, J (P,), dx (P, d) [m], r (P,) [m], w (P,), n particles."""

    I: np.ndarray
    J: np.ndarray
    dx: np.ndarray
    r: np.ndarray
    w: np.ndarray
    n: int

    @classmethod
    def at(cls, I: np.ndarray, J: np.ndarray, pos: np.ndarray, box: Box, r_e: float) -> "PairGeometry":
        """Evaluate separations and weights of the pairs (I, J) at positions ``pos`` (N, d)."""
        dx = box.minimum_image(pos[J] - pos[I])
        r = np.sqrt(np.einsum("pk,pk->p", dx, dx))
        return cls(I, J, dx, r, weight(r, r_e), len(pos))

    def sum(self, values: np.ndarray) -> np.ndarray:
        """Per-particle sum over pairs of ``values`` (P,) or (P, k) -> (N,) or (N, k)."""
        if values.ndim == 1:
            return np.bincount(self.I, values, minlength=self.n)
        return np.stack([np.bincount(self.I, values[:, c], minlength=self.n) for c in range(values.shape[1])], axis=1)


def number_density(g: PairGeometry) -> np.ndarray:
    """Particle number density ``n_i = sum_j w_ij`` (N,), dimensionless."""
    return g.sum(g.w)


def laplacian(g: PairGeometry, phi: np.ndarray, n0: float, lam: float, dimension: int = 2) -> np.ndarray:
    """MPS Laplacian ``2d/(lam n0) sum_j (phi_j - phi_i) w_ij`` of ``phi`` (N,) or (N, k) [phi/m^2]."""
    coef = 2.0 * dimension / (lam * n0)
    wv = g.w if phi.ndim == 1 else g.w[:, None]
    return coef * (g.sum(wv * phi[g.J]) - g.sum(g.w)[(...,) + (None,) * (phi.ndim - 1)] * phi)


def divergence(g: PairGeometry, u: np.ndarray, n0: float, dimension: int = 2) -> np.ndarray:
    """MPS divergence ``d/n0 sum_j (u_j - u_i).(x_j - x_i)/r^2 w_ij`` of ``u`` (N, d) -> (N,) [1/s]."""
    du = u[g.J] - u[g.I]
    inv = np.divide(g.w, g.r**2, out=np.zeros_like(g.r), where=g.w > 0)
    return dimension / n0 * g.sum(np.einsum("pk,pk->p", du, g.dx) * inv)


def corrective_matrix(g: PairGeometry, n0: float) -> np.ndarray:
    """Khayyer & Gotoh (2011) corrective matrix ``C_i = [1/n0 sum_j w_ij dx dx^T / r^2]^-1`` (N, 2, 2).

    On an isotropic full neighbourhood ``C_i = 2 I`` and the corrected gradient equals the
    standard one; where the matrix is near-singular (eigenvalue ratio > 1e6, e.g. too few
    neighbours) the standard ``2 I`` is kept. 2D only (closed-form 2x2 inverse).
    """
    inv = np.divide(g.w, g.r**2, out=np.zeros_like(g.r), where=g.w > 0) / n0
    a = g.sum(inv * g.dx[:, 0] ** 2)
    b = g.sum(inv * g.dx[:, 0] * g.dx[:, 1])
    d = g.sum(inv * g.dx[:, 1] ** 2)
    det = a * d - b * b
    half_tr = 0.5 * (a + d)
    disc = np.sqrt(np.maximum(half_tr**2 - det, 0.0))
    good = (half_tr - disc) > 1e-6 * (half_tr + disc)
    c = np.zeros((g.n, 2, 2))
    c[:, 0, 0] = c[:, 1, 1] = 2.0
    dg = det[good]
    c[good, 0, 0] = d[good] / dg
    c[good, 1, 1] = a[good] / dg
    c[good, 0, 1] = c[good, 1, 0] = -b[good] / dg
    return c


def gradient(
    g: PairGeometry,
    p: np.ndarray,
    n0: float,
    dimension: int = 2,
    *,
    base: str = "min",
    correction: np.ndarray | None = None,
) -> np.ndarray:
    """MPS pressure gradient (N, d) [p/m] of ``p`` (N,).

    ``base="min"``: ``d/n0 sum_j (p_j - phat_i) dx/r^2 w`` with ``phat_i`` the minimum of p over
    i and its neighbours (Koshizuka et al. 1998, the repulsive, stable form);
    ``base="own"``: ``phat_i = p_i`` (first-order consistent, not repulsive).
    ``correction`` (N, d, d), e.g. from :func:`corrective_matrix`, replaces the factor ``d``.
    """
    if base == "min":
        phat = p.copy()
        near = g.w > 0
        np.minimum.at(phat, g.I[near], p[g.J[near]])
    elif base == "own":
        phat = p
    else:
        raise ValueError(f"unknown gradient base {base!r}")
    inv = np.divide(g.w, g.r**2, out=np.zeros_like(g.r), where=g.w > 0)
    s = g.sum(((p[g.J] - phat[g.I]) * inv)[:, None] * g.dx) / n0
    if correction is None:
        return dimension * s
    return np.einsum("nij,nj->ni", correction, s)
