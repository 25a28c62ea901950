"""The Stokes start-up from rest of the cylinder-array cell (and its channel variant), by finite elements.

The cell, mesh, periodicity and no-slip dofs of :func:`mpsshear.references.cylinder_array.solve`
(Taylor-Hood P2/P1 on the isoparametric O-grid), stepped in time:

    rho du/dt = -grad p + mu lap u + rho g e_x,   div u = 0,   u(0) = 0,

by BDF2 at a constant step (the first step backward Euler), one LU factorisation per step size.
It measures how long the flow takes to become steady (issue 20: the reference solver's default
end time); inertia is left out: at the scene's Stokes Reynolds numbers (<= 0.1) it changes nothing
measurable, and at higher ones it raises the linearised drag, so the start-up is faster.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def startup(*, radius: float, length: float, height: float, accel: float, density: float, viscosity: float,
            channel: bool = False, t_end: float, steps: int, n_theta: int = 64, n_radial: int = 16):
    """``(times (steps + 1,) [s], U(t) (steps + 1,) [m/s], U_steady [m/s])``: the superficial velocity
    ``(1 / (L H)) int u_x dA`` of the start-up to ``t_end`` [s] in ``steps`` steps, and the steady
    Stokes solution's on the same mesh. Lengths [m], ``accel`` [m/s^2], ``density`` [kg/m^3],
    ``viscosity`` [Pa s]."""
    from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, asm

    from mpsshear.references import forms
    from mpsshear.references.cylinder_array import _master_map, _reduction
    from mpsshear.references.mesh_ogrid import ogrid

    @BilinearForm
    def mass(u, v, w):
        return u * v

    a, L, H, g, rho, mu = (float(v) for v in (radius, length, height, accel, density, viscosity))
    mesh = ogrid(a, L, H, n_theta, n_radial)
    ub, pb = Basis(mesh, ElementTriP2(), intorder=5), Basis(mesh, ElementTriP1(), intorder=5)
    tol = 1e-9 * max(L, H)
    xu = ub.doflocs
    fixed = np.abs(np.hypot(xu[0], xu[1]) - a) < tol  # the mesh is centred on the cylinder
    if channel:
        fixed |= np.abs(np.abs(xu[1]) - 0.5 * H) < tol
    Pu, _ = _reduction(_master_map(xu, L, H, not channel, tol), fixed)
    mp = _master_map(pb.doflocs, L, H, not channel, tol)
    pin = np.zeros(len(mp), dtype=bool)
    pin[mp[0]] = True
    Pp, _ = _reduction(mp, pin)
    K, M = Pu.T @ asm(forms.laplace, ub) @ Pu, Pu.T @ asm(mass, ub) @ Pu
    Bx, By = Pp.T @ asm(forms.dx_p, ub, pb) @ Pu, Pp.T @ asm(forms.dy_p, ub, pb) @ Pu
    M1 = asm(forms.unit_load, ub)
    nr, npr = Pu.shape[1], Pp.shape[1]
    load = np.concatenate([Pu.T @ (rho * g * M1), np.zeros(nr + npr)])
    Z = sp.csr_matrix((npr, npr))

    def factor(c):  # the step's operator c rho M + mu K (c = 0: steady)
        A = c * rho * M + mu * K
        return spla.splu(sp.bmat([[A, None, -Bx.T], [None, A, -By.T], [-Bx, -By, Z]], format="csc"))

    def flux(x):
        return float(M1 @ (Pu @ x[:nr])) / (L * H)

    def inertia(v):  # rho M v for both components, zero for the pressure rows
        return np.concatenate([rho * (M @ v[:nr]), rho * (M @ v[nr:]), np.zeros(npr)])

    steady = flux(factor(0.0).solve(load))
    dt = float(t_end) / int(steps)
    u_prev = np.zeros(2 * nr)
    u = factor(1.0 / dt).solve(load)[:2 * nr]  # backward Euler from rest
    speeds = [0.0, flux(u)]
    bdf2 = factor(1.5 / dt)
    for _ in range(2, int(steps) + 1):
        x = bdf2.solve(load + inertia((2.0 * u - 0.5 * u_prev) / dt))
        u_prev, u = u, x[:2 * nr]
        speeds.append(flux(x))
    return dt * np.arange(int(steps) + 1), np.array(speeds), steady


def settle_time(times: np.ndarray, speeds: np.ndarray, steady: float, level: float) -> float:
    """The first time [s] after which ``|U / steady - 1|`` stays below ``level`` (nan if it never does
    by the last time)."""
    off = np.abs(np.asarray(speeds) / steady - 1) >= level
    if off[-1]:
        return math.nan
    last = np.flatnonzero(off)
    return float(times[last[-1] + 1]) if len(last) else 0.0


def tail_rate(times: np.ndarray, speeds: np.ndarray, steady: float) -> float:
    """The slowest decay rate [1/s] of ``1 - U / steady``: minus the slope of its log over the last
    decade above 1e-6 (nan with fewer than 3 such points)."""
    e = np.abs(1 - np.asarray(speeds) / steady)
    ok = (e > 1e-6) & (np.asarray(times) > 0)
    if ok.sum() < 3:
        return math.nan
    sel = ok & (e < 10 * e[ok].min())
    if sel.sum() < 3:
        return math.nan
    return float(-np.polyfit(np.asarray(times)[sel], np.log(e[sel]), 1)[0])
