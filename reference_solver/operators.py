"""MPS operators over an unordered pair list (PHYSICS.md section 1), all by ``np.bincount``.

A :class:`PairGeometry` holds, for P unordered pairs (a < b), the arrays ``a``, ``b`` (P,),
``dx = x_b - x_a`` (P, d) [m] (minimum image), ``r`` (P,) [m] and ``w`` (P,) (the MPS weight,
0 beyond ``r_e``). Each pair is evaluated once and scattered to both particles: symmetric
quantities (``w``, ``dx dx^T``) with the same sign, antisymmetric ones with opposite signs.
Particle fields are (N,) or (N, k) arrays. No loop over particles or pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernel import weight
from .neighbors import Box


@dataclass
class PairGeometry:
    """Unordered pairs at one configuration: a, b (P,), dx = x_b - x_a (P, d) [m], r, w (P,), n particles."""

    a: np.ndarray
    b: np.ndarray
    dx: np.ndarray
    r: np.ndarray
    w: np.ndarray
    n: int

    @classmethod
    def at(cls, a: np.ndarray, b: np.ndarray, pos: np.ndarray, box: Box, r_e: float) -> "PairGeometry":
        """Evaluate separations and weights of the pairs (a, b) at positions ``pos`` (N, d)."""
        dx = box.minimum_image(pos[b] - pos[a])
        r = np.sqrt(np.einsum("pk,pk->p", dx, dx))
        return cls(a, b, dx, r, weight(r, r_e), len(pos))

    def symmetric(self, v: np.ndarray) -> np.ndarray:
        """``sum_j v_ij`` (N,) for a pair quantity with ``v_ji = v_ij``, ``v`` (P,)."""
        return np.bincount(self.a, v, minlength=self.n) + np.bincount(self.b, v, minlength=self.n)

    def antisymmetric(self, v: np.ndarray) -> np.ndarray:
        """``sum_j v_ij`` (N,) for a pair quantity with ``v_ji = -v_ij``, ``v`` (P,) given for (a, b)."""
        return np.bincount(self.a, v, minlength=self.n) - np.bincount(self.b, v, minlength=self.n)

    def w_over_r2(self) -> np.ndarray:
        """``w_ij / r_ij^2`` (P,) [1/m^2], 0 where w = 0 (computed once per geometry)."""
        cached = self.__dict__.get("_w_over_r2")
        if cached is None:
            cached = np.divide(self.w, self.r**2, out=np.zeros_like(self.r), where=self.w > 0)
            self.__dict__["_w_over_r2"] = cached
        return cached


def number_density(g: PairGeometry) -> np.ndarray:
    """Particle number density ``n_i = sum_j w_ij`` (N,), dimensionless."""
    return g.symmetric(g.w)


def laplacian(g: PairGeometry, phi: np.ndarray, n0: float, lam: float, dimension: int = 2) -> np.ndarray:
    """MPS Laplacian ``2d/(lam n0) sum_j (phi_j - phi_i) w_ij`` of ``phi`` (N,) or (N, k) [phi/m^2]."""
    coef = 2.0 * dimension / (lam * n0)
    if phi.ndim == 1:
        return coef * g.antisymmetric((phi[g.b] - phi[g.a]) * g.w)
    d = (phi[g.b] - phi[g.a]) * g.w[:, None]
    return coef * np.stack([g.antisymmetric(d[:, c]) for c in range(phi.shape[1])], axis=1)


def divergence(g: PairGeometry, u: np.ndarray, n0: float, dimension: int = 2, correction: np.ndarray | None = None) -> np.ndarray:
    """MPS divergence ``d/n0 sum_j (u_j - u_i).(x_j - x_i)/r^2 w_ij`` of ``u`` (N, d) -> (N,) [1/s].

    With ``correction`` (N, d, d) from :func:`corrective_matrix`, the velocity-gradient tensor
    ``1/n0 sum_j (u_j - u_i) (x_j - x_i)^T w/r^2`` is multiplied by ``C_i`` before the trace,
    which makes the divergence exact for linear fields (a shear flow has none) on disordered
    neighbourhoods.
    """
    k = g.w_over_r2()
    du = u[g.b] - u[g.a]
    if correction is None:
        s = np.einsum("pk,pk->p", du, g.dx) * k
        return dimension / n0 * g.symmetric(s)
    # G_i = 1/n0 sum_j du_ij dx_ij^T w/r^2 (symmetric in the pair), div = trace(G_i C_i)
    d = g.dx.shape[1]
    G = np.stack([g.symmetric(du[:, m] * g.dx[:, c] * k) for m in range(d) for c in range(d)], axis=1).reshape(g.n, d, d) / n0
    return np.einsum("nmc,ncm->n", G, correction)


def corrective_matrix(g: PairGeometry, n0: float) -> np.ndarray:
    """Khayyer & Gotoh (2011) corrective matrix ``C_i = [1/n0 sum_j w_ij dx dx^T / r^2]^-1`` (N, 2, 2).

    On an isotropic full neighbourhood ``C_i = 2 I`` and the corrected gradient equals the
    standard one; where the matrix is near-singular (eigenvalue ratio > 1e6, e.g. too few
    neighbours) the standard ``2 I`` is kept. 2D only (closed-form 2x2 inverse).
    """
    inv = g.w_over_r2() / n0
    a = g.symmetric(inv * g.dx[:, 0] ** 2)
    b = g.symmetric(inv * g.dx[:, 0] * g.dx[:, 1])
    d = g.symmetric(inv * g.dx[:, 1] ** 2)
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
    rows: np.ndarray | None = None,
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
        np.minimum.at(phat, g.a[near], p[g.b[near]])
        np.minimum.at(phat, g.b[near], p[g.a[near]])
    elif base == "own":
        phat = p
    else:
        raise ValueError(f"unknown gradient base {base!r}")
    k = g.w_over_r2()
    fa = (p[g.b] - phat[g.a]) * k  # contribution to a, times dx
    fb = (p[g.a] - phat[g.b]) * k  # contribution to b, times -dx
    s = np.stack([np.bincount(g.a, fa * g.dx[:, c], minlength=g.n) - np.bincount(g.b, fb * g.dx[:, c], minlength=g.n)
                  for c in range(g.dx.shape[1])], axis=1) / n0
    if correction is None:
        return dimension * s
    return np.einsum("nij,nj->ni", correction, s)


def velocity_gradient(g: PairGeometry, u: np.ndarray, n0: float, correction: np.ndarray) -> np.ndarray:
    """Corrected velocity-gradient tensor ``G_i = [1/n0 sum_j (u_j - u_i) dx^T w/r^2] C_i`` (N, d, d) [1/s],
    ``G[i, m, c] = du_m/dx_c``; exact for linear fields where ``C_i`` is the corrective matrix."""
    k = g.w_over_r2()
    du = u[g.b] - u[g.a]
    d = g.dx.shape[1]
    raw = np.stack([g.symmetric(du[:, m] * g.dx[:, c] * k) for m in range(d) for c in range(d)], axis=1).reshape(g.n, d, d) / n0
    return np.einsum("nmk,nkc->nmc", raw, correction)
