"""The MPS weight function and the lattice constants n0 and lambda (PHYSICS.md section 1).

Lengths in metres; ``r_e`` is the effective radius (the paper uses ``2.1 l0``).
"""

from __future__ import annotations

import numpy as np


def weight(r: np.ndarray, r_e: float) -> np.ndarray:
    """Koshizuka-Oka weight ``w(r) = r_e/r - 1`` for ``0 < r < r_e``, else 0; ``r`` any shape [m]."""
    r = np.asarray(r, dtype=float)
    out = np.divide(r_e, r, out=np.zeros_like(r), where=r > 0.0)
    out -= 1.0
    np.maximum(out, 0.0, out=out)  # r >= r_e gives r_e/r - 1 <= 0; r = 0 gives 0 - 1
    return out


def lattice_constants(l0: float, r_e: float, dimension: int = 2) -> tuple[float, float]:
    """``(n0, lam)`` of an interior particle of the square lattice of spacing ``l0`` [m].

    ``n0 = sum_j w(r_ij)`` (dimensionless) and ``lam = sum_j r_ij^2 w_ij / sum_j w_ij`` [m^2].
    """
    k = int(np.ceil(r_e / l0)) + 1
    axis = np.arange(-k, k + 1) * l0
    grid = np.stack(np.meshgrid(*([axis] * dimension), indexing="ij"), axis=-1).reshape(-1, dimension)
    r = np.linalg.norm(grid, axis=1)
    w = weight(r, r_e)
    n0 = float(w.sum())
    return n0, float((r**2 * w).sum() / n0)
