"""The fits' bases in non-dimensional coordinates (``d / radius``, ``s / radius``) and the Wendland weight.

Each ``basis_*(d (P,), s (P, d-1) | None) -> (P, p)`` builds a design whole; :data:`BLOCKS` holds the block
forms (:class:`mpsshear.estimators.lsq.BlockBasis`) of those in d alone, which the fit can form block by block
from d where no column is modified per pair (:func:`mpsshear.estimators.profile.fit_once`).
"""

from __future__ import annotations

import numpy as np

from mpsshear.estimators.lsq import BlockBasis



def _design(cols: list[np.ndarray]) -> np.ndarray:
    """(P, p) Fortran-ordered design from its columns (the fit reads columns)."""
    out = np.empty((len(cols), len(cols[0]))).T
    for c, col in enumerate(cols):
        out[:, c] = col
    return out


def basis_quadratic(d: np.ndarray, s: np.ndarray | None) -> np.ndarray:
    """``[1, d, d^2]``: the source paper's profile, (P, 3) Fortran-ordered, formed in place."""
    out = np.empty((3, len(d))).T
    out[:, 0] = 1.0
    out[:, 1] = d
    np.multiply(d, d, out=out[:, 2])
    return out


def basis_cubic(d: np.ndarray, s: np.ndarray | None) -> np.ndarray:
    """``[1, d, d^2, d^3]`` (P, 4) Fortran-ordered, formed in place: the free cubic profile (the resolution
    indicator's fit, and the balance check's, whose d^2 term is compared with the imposed one)."""
    out = np.empty((4, len(d))).T
    out[:, 0] = 1.0
    out[:, 1] = d
    np.multiply(d, d, out=out[:, 2])
    np.multiply(out[:, 2], d, out=out[:, 3])
    return out


def _fill_quadratic(variables: list, ones: np.ndarray, out: np.ndarray) -> None:
    """:func:`basis_quadratic`'s columns into ``out`` (3, *S) from ``variables = [d]``: the same products."""
    d = variables[0]
    out[0] = ones
    out[1] = d
    np.multiply(d, d, out=out[2])


def _fill_cubic(variables: list, ones: np.ndarray, out: np.ndarray) -> None:
    """:func:`basis_cubic`'s columns into ``out`` (4, *S) from ``variables = [d]``: the same products."""
    _fill_quadratic(variables, ones, out)
    np.multiply(out[2], variables[0], out=out[3])


def basis_compatible(d: np.ndarray, s: np.ndarray | None) -> np.ndarray:
    """``[1, d, d^3]``: the profile whose d^2 term is known from the wall momentum balance (``compatible``)."""
    out = np.empty((3, len(d))).T
    out[:, 0] = 1.0
    out[:, 1] = d
    np.multiply(d, d, out=out[:, 2])
    out[:, 2] *= d
    return out


def basis_compatible_along(d: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``[1, d, d^3, s, s d, s^2, s d^2, s^2 d]`` (2D, P x 8): ``compatible``'s profile with the along-wall
    terms a body's flow needs (the d^2 term at s = 0 is known; its variation along the wall, ``s d^2``, and
    the ``s^2 d`` term of a slope that varies along it are free; measured on the exact cylinder flows,
    docs/bodies.md)."""
    s1 = s[:, 0]
    return _design([np.ones_like(d), d, d * d * d, s1, s1 * d, s1 * s1, s1 * d * d, s1 * s1 * d])


def basis_linear(d: np.ndarray, s: np.ndarray | None) -> np.ndarray:
    """``[d]``: a line through the no-slip point."""
    return d[:, None]


def basis_tangential(d: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Quadratic in ``d`` and the tangential coordinates: 2D ``[1, d, d^2, s, s d, s^2]``;
    3D ``[1, d, d^2, s1, s2, s1 d, s2 d, s1^2, s1 s2, s2^2]``."""
    k = s.shape[1]
    # formed in place, column by column (no list of temporaries: P is every sample pair of the fit)
    out = np.empty((3 + 2 * k + k * (k + 1) // 2, len(d))).T
    out[:, 0] = 1.0
    out[:, 1] = d
    np.multiply(d, d, out=out[:, 2])
    sc = [np.ascontiguousarray(s[:, i]) for i in range(k)]  # strided columns read once each
    c = 3
    for i in range(k):  # loops over the few tangential axes, not samples
        out[:, c] = sc[i]
        c += 1
    for i in range(k):
        np.multiply(sc[i], d, out=out[:, c])
        c += 1
    for i in range(k):
        for j in range(i, k):
            np.multiply(sc[i], sc[j], out=out[:, c])
            c += 1
    return out


#: the bases in d alone whose design :func:`mpsshear.estimators.profile.fit_once` lets the fit form block by block (never the whole (P, p)
#: array) where no column is modified per pair
BLOCKS = {basis_quadratic: BlockBasis(3, _fill_quadratic), basis_cubic: BlockBasis(4, _fill_cubic)}


def wendland(q: np.ndarray) -> np.ndarray:
    """Wendland C2 weight ``(1 - q)^4 (1 + 4 q)`` of q = r / radius in [0, 1]."""
    q = np.clip(q, 0.0, 1.0)
    return (1 - q) ** 4 * (1 + 4 * q)
