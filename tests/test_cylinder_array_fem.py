"""The finite-element reference of the periodic cylinder array (mpsshear.references.cylinder_array).

Tolerances from benchmarks/measure_cylinder_array_fem.py (Stokes, c = 0.2, K = rho g L^2/(mu U)):
32x8: 51.5492, 64x16: 51.5287, 128x32: 51.5271, 192x48: 51.5270 (second order; the 64x16 mesh is
within 2e-3 / 51.5 = 4e-5 of the finest). Sangani & Acrivos print 51.53, so +-0.005 (1e-4) of
rounding: the coarse mesh must agree within 4e-5 + 1e-4, taken as 2e-4. The boundary-integral total
force converges at second order, -3.9e-4 of the balance at 64x16: bounded by 1e-3 here.
"""

import math

import numpy as np
import pytest

pytest.importorskip("skfem")

from mpsshear.references.cylinder_array import SANGANI_ACRIVOS, cell_for, reference, solve  # noqa: E402


@pytest.fixture(scope="module")
def stokes_02():
    """c = 0.2 on the 64x16 O-grid, dimensionless (a = rho = mu = g = 1): about 1 s."""
    return solve(radius=1.0, length=cell_for(0.2), accel=1.0, density=1.0, viscosity=1.0, n_theta=64, n_radial=16)


def test_coarse_mesh_reproduces_sangani_acrivos_at_c_02(stokes_02):
    assert stokes_02.drag_sa == pytest.approx(SANGANI_ACRIVOS[0.2], rel=2e-4)


def test_residual_force_is_the_momentum_balance_to_round_off(stokes_02):
    s = stokes_02
    # the discrete residual tested with e_x on the cylinder equals rho g |Omega_h| exactly in Stokes
    # flow (the viscous and pressure terms of a constant test function vanish): round-off of sums
    # over 1e4 dofs of O(1) terms, 1e-10 relative
    assert s.force_residual[0] == pytest.approx(s.extra["fluid_area"], rel=1e-10)
    assert abs(s.force_residual[1]) < 1e-10 * s.balance
    # the mesh's area (isoparametric circle) against the exact L^2 - pi a^2: O(h^4) geometry, 1e-6
    assert s.extra["fluid_area"] == pytest.approx(cell_for(0.2) ** 2 - math.pi, rel=1e-6)
    assert s.balance == pytest.approx(cell_for(0.2) ** 2 - math.pi, rel=1e-14)


def test_boundary_integral_force_converges_to_the_balance(stokes_02):
    s = stokes_02
    assert s.force_total[0] == pytest.approx(s.balance, rel=1e-3)
    np.testing.assert_allclose(s.force_total, s.force_viscous + s.force_pressure, rtol=1e-14)
    # the wall shear stress integrates to the viscous force: F_v,x = -int tau_w sin(theta) ds on r = a
    # (the traction is tangential on a rigid no-slip wall); trapezoid over the sorted quadrature points
    th = np.concatenate([s.theta, s.theta[:1] + 2 * np.pi])
    f = np.concatenate([-s.tau_w * np.sin(s.theta), -s.tau_w[:1] * np.sin(s.theta[:1])])
    assert np.trapezoid(f, th) == pytest.approx(s.force_viscous[0], rel=2e-3)


def test_stokes_flow_is_fore_aft_symmetric(stokes_02):
    s = stokes_02
    # Stokes flow past the cylinder is symmetric under x -> -x (theta -> pi - theta): tau_w along
    # e_theta is even about pi/2, the pressure odd; discretisation error of the coarse mesh only
    th = np.linspace(0.1, 3.0, 30)
    scale = np.abs(s.tau_w).max()
    assert np.max(np.abs(s.tau_w_at(th) - s.tau_w_at(np.pi - th))) < 0.02 * scale
    assert np.max(np.abs(s.p_w_at(th) + s.p_w_at(np.pi - th))) < 0.02 * np.abs(s.p_w).max()


def test_navier_stokes_converges_and_keeps_the_balance():
    c = 0.2
    g = SANGANI_ACRIVOS[c] * 5.0 / cell_for(c) ** 2  # Stokes would give U = 5, Re = 10
    s = solve(radius=1.0, length=cell_for(c), accel=g, density=1.0, viscosity=1.0, inertia=True, n_theta=32, n_radial=8)
    # inertia raises the drag: Re below the Stokes 10, K above the Stokes K
    assert 1.0 < s.reynolds < 10.0
    assert s.drag_sa > SANGANI_ACRIVOS[c]
    # the convective term of a constant test function vanishes only up to the discrete divergence:
    # bounded by the Stokes mesh error of the balance at this mesh (2e-3)
    assert s.force_residual[0] == pytest.approx(g * s.extra["fluid_area"], rel=2e-3)
    assert s.iterations > 2


def test_channel_variant_is_slower_than_the_empty_channel():
    a, L, H, nu, g = 0.02, 0.12, 0.08, 1e-4, 2.5e-4  # PySPH's periodic_cylinders
    s = solve(radius=a, length=L, height=H, accel=g, density=1000.0, viscosity=0.1, channel=True, n_theta=32, n_radial=8)
    poiseuille_mean = g * H * H / (12 * nu)  # the channel without the cylinder, superficial
    assert 0 < s.superficial_velocity < poiseuille_mean
    # the walls take a share of the balance: the cylinder alone carries less than rho g A
    assert 0 < s.force_total[0] < s.balance


def test_reference_is_cached_on_disk(tmp_path):
    kw = dict(radius=1.0, length=cell_for(0.3), accel=1.0, density=1.0, viscosity=1.0, n_theta=32, n_radial=8)
    first = reference(cache_dir=tmp_path, **kw)
    files = list((tmp_path / "references").glob("*.npz"))
    assert len(files) == 1
    second = reference(cache_dir=tmp_path, **kw)
    assert second.superficial_velocity == first.superficial_velocity
    np.testing.assert_array_equal(second.tau_w, first.tau_w)
    np.testing.assert_array_equal(second.force_viscous, first.force_viscous)
    assert second.params == first.params


def test_probe_near_the_wall_agrees_with_the_boundary_values():
    """``solve(probe=...)`` samples the field inside elements (curved ones at the circle included):
    at r = a (1 + delta) the pressure is the wall pressure to O(delta) and u . e_theta / (a delta) the
    wall shear rate tau_w / mu to O(delta) (the profile's own curvature), delta = 1e-2; wrapped
    points on the cell's edges and corners are found too, and the sampled mean of u_x over a fine
    lattice is the superficial velocity over the fluid fraction to the lattice's quadrature error."""
    L, delta = cell_for(0.2), 1e-2
    th = np.linspace(0.0, 2 * np.pi, 40, endpoint=False) + 0.01
    near = (1 + delta) * np.stack([np.cos(th), np.sin(th)], axis=1)
    h = L / 80
    g = np.arange(-L / 2 + h / 2, L / 2, h)
    X, Y = np.meshgrid(g, g)
    grid = np.stack([X.ravel(), Y.ravel()], axis=1)
    grid = grid[np.hypot(grid[:, 0], grid[:, 1]) > 1.0 + 1e-6]
    edges = np.array([[-L / 2, -L / 2], [L / 2, 0.0], [0.0, -L / 2], [L / 2 - 1e-12, L / 2 - 1e-12]])
    s = solve(radius=1.0, length=L, accel=1.0, density=1.0, viscosity=1.0, n_theta=64, n_radial=16,
              probe=np.concatenate([near, edges, grid]))
    u, p = s.probed["velocity"], s.probed["pressure"]
    e_theta = np.stack([-np.sin(th), np.cos(th)], axis=1)
    rate = np.sum(u[:40] * e_theta, axis=1) / delta
    assert np.abs(rate - s.tau_w_at(th)).max() <= 3 * delta * np.abs(s.tau_w).max()
    assert np.abs(p[:40] - s.p_w_at(th)).max() <= 3 * delta * np.abs(s.p_w).max()
    assert np.isfinite(u[40:44]).all() and np.isfinite(p[40:44]).all()
    # the cells cut by the circle make the lattice sum first order in h: a few per cent of U
    lattice_U = np.mean(u[44:, 0]) * len(grid) * h * h / L ** 2
    assert abs(lattice_U / s.superficial_velocity - 1) <= 0.03
