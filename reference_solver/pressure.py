"""The pressure Poisson equation: assembly from the pair list and its solution.

Unknowns are the pressures [Pa] of the particles in ``ppe`` (fluid and wall particles; dummy
particles only complete the number density). The system solved is

    A p = b,   A = coef * (diag(sum_j w_ij) - W) + shift * I,   coef = 2d/(lam n0),

i.e. ``-<lap p> + shift p = b``, with ``b`` from the source term (see ``solver.py``).

Closed domains (no free surface) make ``-<lap>`` a pure-Neumann operator, singular with the
constants as null space. Two sound closures, switchable:

- ``"compressibility"``: ``shift = eps * 2d/lam`` [1/m^2], a small artificial
  compressibility as in the quasi-compressible MPS of Ikeda et al. (2001) and the
  compressibility term of Kondo & Koshizuka (2011): the relation ``(n* - n0)/n0 = alpha p``
  with ``alpha = eps (2d/lam) dt^2/rho`` [1/Pa]. A is then symmetric positive definite.
- ``"project"`` (default): ``b`` is projected onto the range of A (its mean removed: the compatibility
  condition of the Neumann problem), one pressure is pinned to make the matrix definite, and
  the solution is shifted to zero mean (a null-space projection).

Solvers: ``"direct"`` (SuperLU), ``"amg"`` (CG preconditioned by a pyamg smoothed-aggregation
hierarchy, rebuilt every few steps and reused between, warm-started), ``"auto"`` (direct below
``AUTO_DIRECT_MAX`` unknowns, measured faster there, amg above).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import SolverError

AUTO_DIRECT_MAX = 500


def assemble(I: np.ndarray, J: np.ndarray, w: np.ndarray, index: np.ndarray, m: int, coef: float, shift: float,
             pin: bool = False) -> sp.csr_matrix:
    """``A`` (m, m) from unordered pairs (I, J, w) (P,), each pair once; ``index`` (N,) maps
    particles to unknowns or -1.

    ``pin=True`` replaces row and column 0 by those of the identity (the ``"project"`` closure),
    which keeps A symmetric and makes it definite.
    """
    a, b = index[I], index[J]
    keep = (a >= 0) & (b >= 0) & (w > 0)
    a, b, wk = a[keep], b[keep], w[keep]
    diag = coef * (np.bincount(a, wk, minlength=m) + np.bincount(b, wk, minlength=m)) + shift
    if pin:
        off = (a != 0) & (b != 0)
        a, b, wk = a[off], b[off], wk[off]
        diag[0] = 1.0
    rows = np.concatenate([a, b, np.arange(m)])
    cols = np.concatenate([b, a, np.arange(m)])
    off = -coef * wk
    vals = np.concatenate([off, off, diag])
    return sp.csr_matrix((vals, (rows, cols)), shape=(m, m))


class PressureSolver:
    """Solves ``A p = b`` step after step; keeps the AMG hierarchy and last solution between calls."""

    def __init__(self, method: str = "auto", closure: str = "project", tol: float = 1e-4, amg_reuse: int = 10):
        if method not in ("auto", "direct", "amg"):
            raise SolverError(f"pressure solver {method!r} is unknown: use --param pressure_solver=auto, direct or amg.")
        if closure not in ("compressibility", "project"):
            raise SolverError(f"closure {closure!r} is unknown: use --param closure=compressibility or project.")
        self.method, self.closure, self.tol, self.amg_reuse = method, closure, tol, amg_reuse
        self._ml = None
        self._age = 0
        self._last = None
        self.iterations = 0

    @property
    def pin(self) -> bool:
        """Whether :func:`assemble` must pin unknown 0 (the ``"project"`` closure)."""
        return self.closure == "project"

    def solve(self, A: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        """Pressure (m,) [Pa] from A (assembled with ``pin=self.pin``) and the source ``b`` (m,).

        Raises SolverError when the iterative solver does not converge.
        """
        m = A.shape[0]
        if self.closure == "project":
            b = b - b.mean()  # the compatibility condition of the Neumann problem
            b[0] = 0.0  # the pinned unknown
        method = self.method
        if method == "auto":
            method = "direct" if m <= AUTO_DIRECT_MAX else "amg"
        if method == "direct":
            # symmetric mode with a minimum-degree ordering of A + A^T: measured 2-3x faster than
            # spsolve's default COLAMD on these matrices
            lu = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
            p = lu.solve(b)
            self.iterations = 0
        else:
            p = self._amg_cg(A, b)
        if self.closure == "project":
            p = p - p.mean()
        self._last = p
        return p

    def _amg_cg(self, A: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        import pyamg

        if self._ml is None or self._age >= self.amg_reuse or self._ml.levels[0].A.shape != A.shape:
            self._ml = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric", max_coarse=500)
            self._age = 0
        self._age += 1
        x0 = self._last if self._last is not None and len(self._last) == len(b) else np.zeros_like(b)
        if self.closure == "project":
            x0 = x0 - x0[0]  # the pinned unknown is 0
        p, its, ok = pcg(A, b, x0, lambda r: self._ml.solve(r, maxiter=1, cycle="V", tol=1e-30), self.tol, 200)
        if not ok:  # the reused hierarchy may be stale: rebuild once and retry
            self._ml = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric", max_coarse=500)
            self._age = 1
            p, more, ok = pcg(A, b, p, lambda r: self._ml.solve(r, maxiter=1, cycle="V", tol=1e-30), self.tol, 1000)
            its += more
            if not ok:
                raise SolverError("the pressure equation did not converge in 1200 CG iterations: lower the time step (--param courant=...) or use --param pressure_solver=direct.")
        self.iterations = its
        return p


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    # einsum, not BLAS: BLAS threads on a shared 2-core machine cost more than they give here
    return float(np.einsum("i,i->", a, b))


def pcg(A, b: np.ndarray, x: np.ndarray, precondition, tol: float, maxiter: int) -> tuple[np.ndarray, int, bool]:
    """Preconditioned conjugate gradients for SPD ``A`` (m, m): (x, iterations, converged).

    Stops when ``|b - A x| <= tol |b|``. ``precondition(r)`` applies M^-1. A loop over
    iterations (tens), each one vectorised.
    """
    x = np.array(x, dtype=float, copy=True)
    r = b - A @ x
    bnorm = np.sqrt(_dot(b, b)) or 1.0
    if np.sqrt(_dot(r, r)) <= tol * bnorm:
        return x, 0, True
    z = precondition(r)
    d = z.copy()
    rz = _dot(r, z)
    for k in range(1, maxiter + 1):
        Ad = A @ d
        alpha = rz / _dot(d, Ad)
        x += alpha * d
        r -= alpha * Ad
        if np.sqrt(_dot(r, r)) <= tol * bnorm:
            return x, k, True
        z = precondition(r)
        rz_new = _dot(r, z)
        d *= rz_new / rz
        d += z
        rz = rz_new
    return x, maxiter, False
