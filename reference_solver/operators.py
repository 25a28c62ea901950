"""MPS operators over an unordered pair list (PHYSICS.md section 1), all by ``np.bincount``.

A :class:`PairGeometry` holds, for the P unordered pairs (a < b) that interact (w > 0), the
arrays ``a``, ``b`` (P,), ``dx = x_b - x_a`` (P, d) [m] (minimum image), ``r`` (P,) [m] and
``w`` (P,) (the MPS weight). Each pair is evaluated once and scattered to both particles: symmetric
quantities (``w``, ``dx dx^T``) with the same sign, antisymmetric ones with opposite signs.
Particle fields are (N,) or (N, k) arrays. No loop over particles or pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernel import weight
from .neighbors import Box


def separations(pos_a: np.ndarray, a: np.ndarray, pos_b: np.ndarray, b: np.ndarray, box: Box):
    """``dx = pos_b[b] - pos_a[a]`` (P, d) [m] (minimum image, Fortran order: each column
    contiguous) and ``r = |dx|`` (P,) [m], column by column (gathers of 1-D columns are several
    times faster than of (N, d) rows)."""
    dim = pos_a.shape[1]
    dx = np.empty((dim, len(a))).T
    for c in range(dim):  # a loop over axes
        np.subtract(np.take(np.ascontiguousarray(pos_b[:, c]), b), np.take(np.ascontiguousarray(pos_a[:, c]), a),
                    out=dx[:, c])
    box.minimum_image(dx)
    r2 = dx[:, 0] * dx[:, 0]
    for c in range(1, dim):
        r2 += dx[:, c] * dx[:, c]
    return dx, np.sqrt(r2)


@dataclass
class PairGeometry:
    """The interacting pairs (w > 0) of a pair list at one configuration: ``a``, ``b`` (P,),
    ``dx = x_b - x_a`` (P, d) [m] (minimum image, Fortran order: each column contiguous), ``r``,
    ``w`` (P,), ``n`` particles, and ``keep`` (P,): the position of each pair in the list given to
    :meth:`at` (pairs of the Verlet skin, where w = 0, are dropped: they add nothing to any sum)."""

    a: np.ndarray
    b: np.ndarray
    dx: np.ndarray
    r: np.ndarray
    w: np.ndarray
    n: int
    keep: np.ndarray

    @classmethod
    def at(cls, a: np.ndarray, b: np.ndarray, pos: np.ndarray, box: Box, r_e: float) -> "PairGeometry":
        """Evaluate separations and weights of the pairs (a, b) at positions ``pos`` (N, d)."""
        dim = pos.shape[1]
        dx, r = separations(pos, a, pos, b, box)
        w = weight(r, r_e)
        keep = np.flatnonzero(w > 0)
        dx_kept = np.empty((dim, len(keep))).T
        for c in range(dim):
            np.take(dx[:, c], keep, out=dx_kept[:, c])
        return cls(np.take(a, keep), np.take(b, keep), dx_kept, np.take(r, keep), np.take(w, keep), len(pos), keep)

    def pair_values(self, v: np.ndarray, n_pairs: int) -> np.ndarray:
        """A pair quantity ``v`` (P,) scattered back onto the full pair list (n_pairs,), 0 elsewhere."""
        out = np.zeros(n_pairs)
        out[self.keep] = v
        return out

    def symmetric(self, v: np.ndarray) -> np.ndarray:
        """``sum_j v_ij`` (N,) for a pair quantity with ``v_ji = v_ij``, ``v`` (P,)."""
        return np.bincount(self.a, v, minlength=self.n) + np.bincount(self.b, v, minlength=self.n)

    def antisymmetric(self, v: np.ndarray) -> np.ndarray:
        """``sum_j v_ij`` (N,) for a pair quantity with ``v_ji = -v_ij``, ``v`` (P,) given for (a, b)."""
        return np.bincount(self.a, v, minlength=self.n) - np.bincount(self.b, v, minlength=self.n)

    def difference(self, phi: np.ndarray) -> np.ndarray:
        """``phi_b - phi_a`` (P,) of a particle field ``phi`` (N,)."""
        phi = np.ascontiguousarray(phi)
        return np.take(phi, self.b) - np.take(phi, self.a)

    def w_over_r2(self) -> np.ndarray:
        """``w_ij / r_ij^2`` (P,) [1/m^2] (computed once per geometry)."""
        cached = self.__dict__.get("_w_over_r2")
        if cached is None:
            cached = self.w / (self.r * self.r)
            self.__dict__["_w_over_r2"] = cached
        return cached


def number_density(g: PairGeometry) -> np.ndarray:
    """Particle number density ``n_i = sum_j w_ij`` (N,), dimensionless."""
    return g.symmetric(g.w)


def laplacian(g: PairGeometry, phi: np.ndarray, n0: float, lam: float, dimension: int = 2) -> np.ndarray:
    """MPS Laplacian ``2d/(lam n0) sum_j (phi_j - phi_i) w_ij`` of ``phi`` (N,) or (N, k) [phi/m^2]."""
    coef = 2.0 * dimension / (lam * n0)
    if phi.ndim == 1:
        return coef * g.antisymmetric(g.difference(phi) * g.w)
    return coef * np.stack([g.antisymmetric(g.difference(phi[:, c]) * g.w) for c in range(phi.shape[1])], axis=1)


def divergence(g: PairGeometry, u: np.ndarray, n0: float, dimension: int = 2, correction: np.ndarray | None = None) -> np.ndarray:
    """MPS divergence ``d/n0 sum_j (u_j - u_i).(x_j - x_i)/r^2 w_ij`` of ``u`` (N, d) -> (N,) [1/s].

    With ``correction`` (N, d, d) from :func:`corrective_matrix`, the velocity-gradient tensor
    ``1/n0 sum_j (u_j - u_i) (x_j - x_i)^T w/r^2`` is multiplied by ``C_i`` before the trace,
    which makes the divergence exact for linear fields (a shear flow has none) on disordered
    neighbourhoods.
    """
    k = g.w_over_r2()
    d = g.dx.shape[1]
    du = [g.difference(u[:, m]) for m in range(d)]
    if correction is None:
        s = du[0] * g.dx[:, 0]
        for m in range(1, d):
            s += du[m] * g.dx[:, m]
        return dimension / n0 * g.symmetric(s * k)
    # G_i = 1/n0 sum_j du_ij dx_ij^T w/r^2 (symmetric in the pair), div = trace(G_i C_i)
    G = np.stack([g.symmetric(du[m] * g.dx[:, c] * k) for m in range(d) for c in range(d)], axis=1).reshape(g.n, d, d) / n0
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
) -> np.ndarray:
    """MPS pressure gradient (N, d) [p/m] of ``p`` (N,).

    ``base="min"``: ``d/n0 sum_j (p_j - phat_i) dx/r^2 w`` with ``phat_i`` the minimum of p over
    i and its neighbours (Koshizuka et al. 1998, the repulsive, stable form);
    ``base="own"``: ``phat_i = p_i`` (first-order consistent, not repulsive).
    ``correction`` (N, d, d), e.g. from :func:`corrective_matrix`, replaces the factor ``d``.
    """
    p = np.ascontiguousarray(p)
    p_a, p_b = np.take(p, g.a), np.take(p, g.b)
    if base == "min":
        phat = p.copy()
        np.minimum.at(phat, g.a, p_b)
        np.minimum.at(phat, g.b, p_a)
    elif base == "own":
        phat = p
    else:
        raise ValueError(f"unknown gradient base {base!r}")
    k = g.w_over_r2()
    fa = (p_b - np.take(phat, g.a)) * k  # contribution to a, times dx
    fb = (p_a - np.take(phat, g.b)) * k  # contribution to b, times -dx
    s = np.stack([np.bincount(g.a, fa * g.dx[:, c], minlength=g.n) - np.bincount(g.b, fb * g.dx[:, c], minlength=g.n)
                  for c in range(g.dx.shape[1])], axis=1) / n0
    if correction is None:
        return dimension * s
    return np.einsum("nij,nj->ni", correction, s)


def velocity_gradient(g: PairGeometry, u: np.ndarray, n0: float, correction: np.ndarray) -> np.ndarray:
    """Corrected velocity-gradient tensor ``G_i = [1/n0 sum_j (u_j - u_i) dx^T w/r^2] C_i`` (N, d, d) [1/s],
    ``G[i, m, c] = du_m/dx_c``; exact for linear fields where ``C_i`` is the corrective matrix."""
    k = g.w_over_r2()
    d = g.dx.shape[1]
    du = [g.difference(u[:, m]) for m in range(d)]
    raw = np.stack([g.symmetric(du[m] * g.dx[:, c] * k) for m in range(d) for c in range(d)], axis=1).reshape(g.n, d, d) / n0
    return np.einsum("nmk,nkc->nmc", raw, correction)
