"""Finite-element reference for the periodic cylinder array (and its channel variant), with scikit-fem.

The cell ``[-L/2, L/2] x [-H/2, H/2]`` (H = L for the array), centred on a cylinder of radius ``a``;
a body force ``g`` [m/s^2] along x on the fluid; no slip on the cylinder; periodic in x, and in y
(array) or no-slip walls at y = 0 and H (``channel``). Steady incompressible flow,

    rho (u . grad) u = -grad p + mu lap u + rho g e_x,   div u = 0,

Taylor-Hood P2/P1 on the isoparametric O-grid of :mod:`mpsshear.references.mesh_ogrid` (the
circle curved); periodicity by identifying matching dofs (a condensation map P: A -> P^T A P);
the pressure pinned at one dof, then shifted to zero mean over the fluid. Stokes is one solve;
Navier-Stokes (``inertia=True``) is a Picard (Oseen) iteration from the Stokes solution to a
relative change below ``tol``.

Outputs (:class:`CylinderArraySolution`): the superficial velocity ``U = (1/(L H)) int u_x dA``;
on the cylinder, at the facet quadrature points sorted by angle ``theta`` (from the +x axis,
counter-clockwise), the wall shear stress ``tau_w = e_theta . mu (grad u + grad u^T) n`` (n out of
the cylinder into the fluid) and the wall pressure ``p_w``; the forces of the fluid on the
cylinder per unit depth [N/m]: ``force_pressure = -int p n ds``, ``force_viscous = int mu (grad u +
grad u^T) n ds``, ``force_total`` their sum (all by boundary integrals, converging with the mesh),
and ``force_residual`` (the discrete momentum residual tested with a function equal to e_x, e_y
on the cylinder: it equals the momentum balance ``rho g |Omega_h|`` to round-off in Stokes flow);
``balance = rho g (L H - pi a^2)``, the exact steady total force of the array (the channel's walls
take a share, so there it bounds nothing). Sangani & Acrivos' ``F/(mu U)`` of a pressure-gradient
driven cell is ``rho g L^2 / (mu U)`` (``drag_sa``): the gradient G = rho g drives the same flow,
and their F = G L^2 includes the buoyancy-like G pi a^2 the body-force cell lacks
(docs/cylinder_array.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: Sangani & Acrivos (1982) Table 1, solid fraction -> F/(mu U) (Stokes, pressure-gradient driven)
SANGANI_ACRIVOS = {0.05: 15.56, 0.10: 24.83, 0.20: 51.53, 0.30: 102.90, 0.40: 217.89, 0.50: 532.55}


@dataclass
class CylinderArraySolution:
    """The reference's numbers (module docstring): SI units, forces per unit depth [N/m], arrays (M,)."""

    params: dict
    superficial_velocity: float
    theta: np.ndarray
    tau_w: np.ndarray
    p_w: np.ndarray
    force_pressure: np.ndarray
    force_viscous: np.ndarray
    force_total: np.ndarray
    force_residual: np.ndarray
    balance: float
    drag_sa: float
    reynolds: float
    iterations: int
    dofs: int
    extra: dict = field(default_factory=dict)
    #: with ``solve(probe=points)``: ``{"velocity": (n, 2) [m/s], "pressure": (n,) [Pa]}`` of the
    #: finite-element field at those points (never cached)
    probed: dict | None = None

    def tau_w_at(self, theta: np.ndarray) -> np.ndarray:
        """tau_w [Pa] interpolated (periodically, linearly) at angles ``theta`` [rad] (M,)."""
        return np.interp(np.mod(theta, 2 * np.pi), self.theta, self.tau_w, period=2 * np.pi)

    def p_w_at(self, theta: np.ndarray) -> np.ndarray:
        """p_w [Pa] interpolated at angles ``theta`` [rad] (M,)."""
        return np.interp(np.mod(theta, 2 * np.pi), self.theta, self.p_w, period=2 * np.pi)


def _master_map(x: np.ndarray, L: float, H: float, periodic_y: bool, tol: float) -> np.ndarray:
    """(N,) for each dof at coordinates ``x`` (2, N) the dof it is identified with (itself if none)."""
    from scipy.spatial import cKDTree

    n = x.shape[1]
    master = np.arange(n)
    tree = cKDTree(x.T)
    shifts = [(0, L)] + ([(1, H)] if periodic_y else [])
    for axis, length in shifts:  # the cell is centred: x = L/2 is x = -L/2
        slave = np.flatnonzero(np.abs(x[axis] - 0.5 * length) < tol)
        target = x[:, slave].copy()
        target[axis] -= length
        d, j = tree.query(target.T)
        if np.any(d > tol):
            raise RuntimeError(f"periodic dofs do not match along axis {axis} (largest offset {d.max():.3g} m)")
        master[slave] = j
    for _ in range(2):  # a corner maps through both axes
        master = master[master]
    return master


#: SuperLU's column ordering and pivot threshold: the ordering on A^T + A with diagonal pivots (the
#: system's structure is symmetric) measured 2.5x faster than the default COLAMD / partial pivoting
#: at 2e4 unknowns, the same solution to 1e-13; the residual is checked after every solve
PERMC, PIVOT = "MMD_AT_PLUS_A", 0.0


def _solve_linear(A: sp.csc_matrix, b: np.ndarray) -> np.ndarray:
    """The saddle-point system ``A x = b`` by SuperLU (:data:`PERMC`, :data:`PIVOT`); RuntimeError if the
    relative residual exceeds 1e-8 (a pivot lost to the diagonal choice)."""
    x = spla.splu(A, permc_spec=PERMC, diag_pivot_thresh=PIVOT).solve(b)
    res = float(np.linalg.norm(A @ x - b)) / max(float(np.linalg.norm(b)), 1e-300)
    if not res < 1e-8:
        x = spla.splu(A).solve(b)  # partial pivoting: slower, robust
        res = float(np.linalg.norm(A @ x - b)) / max(float(np.linalg.norm(b)), 1e-300)
        if not res < 1e-8:
            raise RuntimeError(f"the finite-element system was solved only to a relative residual {res:.3g}")
    return x


def _mapping(mesh):
    """The mesh's isoparametric mapping with a sturdier inverse map than scikit-fem's (Newton from
    the centroid, clipped to the unit square, absolute tolerance 1e-12: measured to fail on the
    192x48 O-grid at c = 0.2 and on every mesh at c = 0.4): Newton from the inverse of the
    element's affine (vertex) map, unclipped, to a step below 1e-12 of the reference element."""
    from skfem.mapping import MappingIsoparametric

    class _Sturdy(MappingIsoparametric):
        def invF(self, x, tind=None, newton_max_iters=30, newton_tol=1e-12):
            t = self.mesh.t if tind is None else self.mesh.t[:, tind]
            v = self.mesh.p[:, t]  # (2, 3, ne)
            e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
            det = e1[0] * e2[1] - e1[1] * e2[0]
            d = x - v[:, 0][:, :, None]
            X = np.stack([(e2[1][:, None] * d[0] - e2[0][:, None] * d[1]) / det[:, None],
                          (-e1[1][:, None] * d[0] + e1[0][:, None] * d[1]) / det[:, None]])
            for _ in range(newton_max_iters):
                dX = np.einsum("ijkl,jkl->ikl", self.invDF(X, tind), x - self.F(X, tind))
                X = X + dX
                if np.abs(dX).max() < newton_tol:
                    return X
            raise RuntimeError(f"the inverse isoparametric map did not converge (last step {np.abs(dX).max():.3g})")

    return _Sturdy(mesh, mesh.elem(), mesh.bndelem)


def _reduction(master: np.ndarray, fixed: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Prolongation P (N, Nr): reduced unknowns (masters not fixed) -> all dofs (fixed ones 0)."""
    keep = (master == np.arange(len(master))) & ~fixed
    number = np.full(len(master), -1)
    number[keep] = np.arange(int(keep.sum()))
    col = number[master]
    rows = np.flatnonzero(col >= 0)
    P = sp.csr_matrix((np.ones(len(rows)), (rows, col[rows])), shape=(len(master), int(keep.sum())))
    return P, keep


def solve(
    *,
    radius: float,
    length: float,
    height: float | None = None,
    accel: float,
    density: float,
    viscosity: float,
    channel: bool = False,
    inertia: bool = False,
    n_theta: int = 64,
    n_radial: int = 16,
    tol: float = 1e-10,
    max_iterations: int = 60,
    probe: np.ndarray | None = None,
) -> CylinderArraySolution:
    """Solve the cell (module docstring) on an O-grid of ``n_theta`` x ``n_radial`` quads (2 triangles each).

    ``radius``, ``length``, ``height`` [m] (height = length if None), ``accel`` [m/s^2], ``density``
    [kg/m^3], ``viscosity`` [Pa s] (dynamic). RuntimeError if the Picard iteration does not converge.
    ``probe`` (n, 2) [m]: points of the fluid in cell coordinates (the cylinder at the origin; wrap
    periodic images first) where the velocity and the (zero-mean) pressure are sampled into
    ``probed``.
    """
    from skfem import Basis, ElementTriP1, ElementTriP2, FacetBasis, asm

    from mpsshear.references import forms
    from mpsshear.references.mesh_ogrid import ogrid

    a, L = float(radius), float(length)
    H = L if height is None else float(height)
    rho, mu, g = float(density), float(viscosity), float(accel)
    mesh = ogrid(a, L, H, n_theta, n_radial)
    ub, pb = Basis(mesh, ElementTriP2(), intorder=5), Basis(mesh, ElementTriP1(), intorder=5)
    tol_x = 1e-9 * max(L, H)
    xu, xp = ub.doflocs, pb.doflocs
    centre = np.zeros(2)  # the mesh is centred on the cylinder (mesh_ogrid)
    on_cyl_u = np.abs(np.hypot(xu[0] - centre[0], xu[1] - centre[1]) - a) < tol_x
    fixed_u = on_cyl_u.copy()
    if channel:
        fixed_u |= np.abs(np.abs(xu[1]) - 0.5 * H) < tol_x
    Pu, _ = _reduction(_master_map(xu, L, H, not channel, tol_x), fixed_u)
    mp = _master_map(xp, L, H, not channel, tol_x)
    pin = np.zeros(len(mp), dtype=bool)
    pin[mp[0]] = True  # the pressure's constant: pinned here, mean removed afterwards
    Pp, _ = _reduction(mp, pin)
    Nu = ub.N
    K = asm(forms.laplace, ub)
    Bx, By = asm(forms.dx_p, ub, pb), asm(forms.dy_p, ub, pb)  # (Np, Nu): int q d_k u
    M1 = asm(forms.unit_load, ub)  # int v
    Z = sp.csr_matrix((Pp.shape[1], Pp.shape[1]))

    def system(Cv):
        Auu = (mu * K + rho * Cv) if Cv is not None else mu * K
        A = sp.bmat([[Pu.T @ Auu @ Pu, None, -(Pu.T @ Bx.T @ Pp)],
                     [None, Pu.T @ Auu @ Pu, -(Pu.T @ By.T @ Pp)],
                     [-(Pp.T @ Bx @ Pu), -(Pp.T @ By @ Pu), Z]], format="csc")
        return A, Auu

    rhs = np.concatenate([Pu.T @ (rho * g * M1), np.zeros(Pu.shape[1]), np.zeros(Pp.shape[1])])
    nr = Pu.shape[1]

    def unpack(sol):
        return Pu @ sol[:nr], Pu @ sol[nr:2 * nr], Pp @ sol[2 * nr:]

    A, Auu = system(None)
    ux, uy, p = unpack(_solve_linear(A, rhs))
    iterations = 1
    if inertia:
        for iterations in range(2, max_iterations + 2):
            w = ub.interpolate(ux), ub.interpolate(uy)
            Cv = asm(forms.convection, ub, w0=w[0], w1=w[1])
            A, Auu = system(Cv)
            nx, ny, p = unpack(_solve_linear(A, rhs))
            change = math.sqrt(float(np.sum((nx - ux) ** 2 + (ny - uy) ** 2)) / max(float(np.sum(nx ** 2 + ny ** 2)), 1e-300))
            ux, uy = nx, ny
            if change < tol:
                break
        else:
            raise RuntimeError(f"the Picard iteration did not converge in {max_iterations} steps (last change {change:.3g}): the Reynolds number may be too high for a steady solution")
    area = float(asm(forms.unit_functional, pb))
    p = p - float(asm(forms.unit_load, pb) @ p) / area
    U = float(M1 @ ux) / (L * H)
    # the residual force: R(u, p)[v] with v = e_k at the cylinder's dofs, 0 elsewhere
    Cv = asm(forms.convection, ub, w0=ub.interpolate(ux), w1=ub.interpolate(uy)) if inertia else sp.csr_matrix((Nu, Nu))
    v = on_cyl_u.astype(float)
    load = rho * g * M1
    Rx = v @ (mu * K @ ux + rho * Cv @ ux - Bx.T @ p - load)
    Ry = v @ (mu * K @ uy + rho * Cv @ uy - By.T @ p)
    force_residual = -np.array([Rx, Ry])
    # boundary integrals on the cylinder
    bf = mesh.boundary_facets()
    ends = mesh.p[:, mesh.facets[:, bf]]  # (2, 2, nb): both vertices of a boundary facet on the circle
    cyl_facets = bf[np.all(np.abs(np.hypot(ends[0] - centre[0], ends[1] - centre[1]) - a) < tol_x, axis=0)]
    mapping = _mapping(mesh)
    fu = FacetBasis(mesh, ElementTriP2(), mapping=mapping, facets=cyl_facets, intorder=6)
    fp = FacetBasis(mesh, ElementTriP1(), mapping=mapping, facets=cyl_facets, intorder=6)
    gx, gy = fu.interpolate(ux).grad, fu.interpolate(uy).grad
    pw = np.asarray(fp.interpolate(p))
    n = -fu.normals  # outward from the fluid is into the cylinder: n out of the cylinder is minus that
    sxx, syy, sxy = 2 * mu * gx[0], 2 * mu * gy[1], mu * (gx[1] + gy[0])
    tvx, tvy = sxx * n[0] + sxy * n[1], sxy * n[0] + syy * n[1]
    dS = fu.dx  # quadrature weights times the facet Jacobian (nfacets, nqp)
    force_viscous = np.array([np.sum(tvx * dS), np.sum(tvy * dS)])
    force_pressure = np.array([-np.sum(pw * n[0] * dS), -np.sum(pw * n[1] * dS)])
    xq = np.asarray(fu.global_coordinates())
    th = np.mod(np.arctan2(xq[1] - centre[1], xq[0] - centre[0]), 2 * np.pi).ravel()
    tau = (-np.sin(th) * tvx.ravel() + np.cos(th) * tvy.ravel())
    order = np.argsort(th)
    balance = rho * g * (L * H - math.pi * a * a)
    params = {"radius": a, "length": L, "height": H, "accel": g, "density": rho, "viscosity": mu, "channel": bool(channel),
              "inertia": bool(inertia), "n_theta": int(n_theta), "n_radial": int(n_radial)}
    probed = None if probe is None else _sample(mesh, ux, uy, p, np.asarray(probe, float))
    return CylinderArraySolution(
        probed=probed, params=params, superficial_velocity=U, theta=th[order], tau_w=tau[order], p_w=pw.ravel()[order],
        force_pressure=force_pressure, force_viscous=force_viscous, force_total=force_pressure + force_viscous,
        force_residual=force_residual, balance=balance, drag_sa=rho * g * L * L / (mu * U) if U else math.nan,
        reynolds=U * 2 * a * rho / mu, iterations=iterations, dofs=2 * nr + Pp.shape[1],
        extra={"fluid_area": area, "solid_fraction": math.pi * a * a / (L * H)})


def _sample(mesh, ux, uy, p, points: np.ndarray) -> dict:
    """The P2 velocity and P1 pressure at ``points`` (n, 2), through the sturdy isoparametric map
    (scikit-fem has no element finder for quadratic meshes: the element is the one among the 12
    nearest by centroid whose vertex triangle holds the point best)."""
    from scipy.spatial import cKDTree
    from skfem import Basis, ElementTriP1, ElementTriP2

    mapping = _mapping(mesh)
    xs = points.T.copy()
    tree = cKDTree(np.mean(mesh.p[:, mesh.t], axis=1).T)
    cells = np.empty(xs.shape[1], dtype=np.int64)
    v = mesh.p[:, mesh.t]  # (2, 3, ne): the vertices; candidates ranked by their affine barycentrics
    e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    det = e1[0] * e2[1] - e1[1] * e2[0]
    for start in range(0, xs.shape[1], 256):
        chunk = xs[:, start:start + 256]
        cand = tree.query(chunk.T, 12)[1]  # (m, 12)
        dx = chunk[:, :, None] - v[:, 0][:, cand]  # (2, m, 12)
        b1 = (e2[1][cand] * dx[0] - e2[0][cand] * dx[1]) / det[cand]
        b2 = (-e1[1][cand] * dx[0] + e1[0][cand] * dx[1]) / det[cand]
        worst = np.minimum(np.minimum(b1, b2), 1 - b1 - b2)
        best = worst.argmax(axis=1)
        # a point in a curved element's bulge (between chord and arc) is just outside its affine triangle
        if not (worst[np.arange(len(best)), best] > -0.1).all():
            raise RuntimeError("a probe point lies outside the finite-element mesh (inside the cylinder or the cell)")
        cells[start:start + 256] = cand[np.arange(len(best)), best]
    out = []
    for elem, values in ((ElementTriP2(), (ux, uy)), (ElementTriP1(), (p,))):
        basis = Basis(mesh, elem, mapping=mapping)
        pts = mapping.invF(xs[:, :, None], tind=cells)
        phis = np.array([elem.gbasis(mapping, pts, k, tind=cells)[0].value[:, 0] for k in range(basis.Nbfun)])  # (nb, n)
        dofs = basis.element_dofs[:, cells]  # (nb, n)
        out.append([np.sum(phis * np.asarray(v)[dofs], axis=0) for v in values])
    return {"velocity": np.stack(out[0], axis=1), "pressure": out[1][0]}


def cell_for(solid_fraction: float, radius: float = 1.0) -> float:
    """The square cell's side L [m] for a solid fraction ``c = pi a^2 / L^2``."""
    return radius * math.sqrt(math.pi / solid_fraction)


_SCALARS = ("superficial_velocity", "balance", "drag_sa", "reynolds", "iterations", "dofs")
_VECTORS = ("theta", "tau_w", "p_w", "force_pressure", "force_viscous", "force_total", "force_residual")


def reference(*, cache_dir=None, **params) -> CylinderArraySolution:
    """:func:`solve` with ``params``, cached on disk (:mod:`mpsshear.references.cache`): a second call
    with the same parameters reads the stored solution instead of solving again."""
    from mpsshear.references import cache

    key = {k: (float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v) for k, v in params.items()}
    path = cache.path_for("cylinder_array", key, cache_dir)
    data = cache.load(path)
    if data is not None:
        meta = json.loads(str(data["meta"]))
        return CylinderArraySolution(params=meta["params"], extra=meta["extra"],
                                     **{k: data[k] for k in _VECTORS},
                                     **{k: (int(data[k]) if k in ("iterations", "dofs") else float(data[k])) for k in _SCALARS})
    sol = solve(**params)
    meta = json.dumps({"params": sol.params, "extra": sol.extra})
    cache.save(path, {"meta": np.array(meta), **{k: getattr(sol, k) for k in _VECTORS + _SCALARS}})
    return sol
