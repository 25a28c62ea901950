"""The pressure Poisson equation: assembly from the pair list and its solution.

Unknowns are the pressures [Pa] of the particles in ``ppe`` (fluid and wall particles; dummy
particles only complete the number density). The system solved is

    A p = b,   A = coef * (diag(sum_j w_ij) - W) + shift * I,   coef = 2d/(lam n0),

i.e. ``-<lap p> + shift p = b``, with ``b`` from the source term (see ``solver.py``).

Closed domains (no free surface) make ``-<lap>`` a pure-Neumann operator, singular with the
constants as null space. Two sound closures, switchable:

- ``"compressibility"`` (default): ``shift = eps * 2d/lam`` [1/m^2], a small artificial
  compressibility as in the quasi-compressible MPS of Ikeda et al. (2001) and the
  compressibility term of Kondo & Koshizuka (2011): the relation ``(n* - n0)/n0 = alpha p``
  with ``alpha = eps (2d/lam) dt^2/rho`` [1/Pa]. A is then symmetric positive definite.
- ``"project"``: ``b`` is projected onto the range of A (its mean removed: the compatibility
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

AUTO_DIRECT_MAX = 20000


def assemble(I: np.ndarray, J: np.ndarray, w: np.ndarray, index: np.ndarray, m: int, coef: float, shift: float) -> sp.csr_matrix:
    """``A`` (m, m) from directed pairs (I, J, w) (P,); ``index`` (N,) maps particles to unknowns or -1."""
    a, b = index[I], index[J]
    keep = (a >= 0) & (b >= 0) & (w > 0)
    a, b, wk = a[keep], b[keep], w[keep]
    diag = coef * np.bincount(a, wk, minlength=m) + shift
    rows = np.concatenate([a, np.arange(m)])
    cols = np.concatenate([b, np.arange(m)])
    vals = np.concatenate([-coef * wk, diag])
    return sp.csr_matrix((vals, (rows, cols)), shape=(m, m))


class PressureSolver:
    """Solves ``A p = b`` step after step; keeps the AMG hierarchy and last solution between calls."""

    def __init__(self, method: str = "auto", closure: str = "compressibility", tol: float = 1e-8, amg_reuse: int = 10):
        if method not in ("auto", "direct", "amg"):
            raise SolverError(f"pressure solver {method!r} is unknown: use --param pressure_solver=auto, direct or amg.")
        if closure not in ("compressibility", "project"):
            raise SolverError(f"closure {closure!r} is unknown: use --param closure=compressibility or project.")
        self.method, self.closure, self.tol, self.amg_reuse = method, closure, tol, amg_reuse
        self._ml = None
        self._age = 0
        self._last = None
        self.iterations = 0

    def solve(self, A: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        """Pressure (m,) [Pa]; raises SolverError when the iterative solver does not converge."""
        m = A.shape[0]
        if self.closure == "project":
            b = b - b.mean()
            # pin unknown 0: zero its row and column, put 1 on the diagonal (keeps A symmetric)
            A = _pin_first(A)
            b = b.copy()
            b[0] = 0.0
        method = self.method
        if method == "auto":
            method = "direct" if m <= AUTO_DIRECT_MAX else "amg"
        if method == "direct":
            p = spla.spsolve(A.tocsc(), b)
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
            self._ml = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric", max_coarse=200)
            self._age = 0
        self._age += 1
        M = self._ml.aspreconditioner(cycle="V")
        x0 = self._last if self._last is not None and len(self._last) == len(b) else None
        count = [0]

        def cb(_):
            count[0] += 1

        scale = np.linalg.norm(b) or 1.0
        p, info = spla.cg(A, b, x0=x0, rtol=self.tol, atol=self.tol * scale * 1e-3, maxiter=500, M=M, callback=cb)
        self.iterations = count[0]
        if info != 0:
            # the stale hierarchy may be the cause: rebuild once and retry before giving up
            self._ml = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric", max_coarse=200)
            self._age = 1
            p, info = spla.cg(A, b, x0=p, rtol=self.tol, maxiter=1000, M=self._ml.aspreconditioner(cycle="V"))
            if info != 0:
                raise SolverError("the pressure equation did not converge in 1000 CG iterations: lower the time step (--param courant=...) or use --param pressure_solver=direct.")
        return p


def _pin_first(A: sp.csr_matrix) -> sp.csr_matrix:
    """A copy of A with row and column 0 replaced by the identity's (symmetric pinning)."""
    m = A.shape[0]
    keep = np.ones(m)
    keep[0] = 0.0
    D = sp.diags(keep)
    return (D @ A @ D + sp.csr_matrix(([1.0], ([0], [0])), shape=(m, m))).tocsr()
