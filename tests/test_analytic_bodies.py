"""Exact body flows of PHYSICS.md section 7, derived and checked symbolically (sympy), then the numpy
functions of mpsshear.analytic checked against the symbolic expressions at random points.

Symbolic checks are exact (the residuals simplify to 0). The numeric comparisons use a relative
tolerance of 1e-12 of the field's largest magnitude: each value is a few dozen flops of O(1) terms,
so round-off is a few hundred eps (2.2e-16) at most.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from mpsshear import analytic

RTOL = 1e-12

x, y, z = sp.symbols("x y z", real=True)
r, th, ph = sp.symbols("r theta phi", positive=True)
a, mu, E, gam, U = sp.symbols("a mu E gamma U", positive=True)


# ----------------------------------------------------------------------------------------------
# 2D: the stream functions and pressures of PHYSICS.md section 7 in polar form (u_r = psi_theta / r,
# u_theta = -psi_r, i.e. u = psi_y, v = -psi_x), checked in polar coordinates

FLOWS_2D = {
    "strain": dict(psi=E / 2 * (r**2 - 2 * a**2 + a**4 / r**2) * sp.sin(2 * th),
                   p=-4 * mu * E * a**2 * sp.cos(2 * th) / r**2,
                   far=lambda: (E * x, -E * y),
                   stress_theta=-4 * mu * E * sp.sin(2 * th)),
    "shear": dict(psi=(-(gam / 4) * (r**2 - 2 * a**2 + a**4 / r**2) * sp.cos(2 * th) + gam / 4 * r**2
                       - gam / 2 * a**2 * sp.log(r / a)),
                  p=-2 * mu * gam * a**2 * sp.sin(2 * th) / r**2,
                  far=lambda: (gam * y, 0),
                  stress_theta=mu * gam * (2 * sp.cos(2 * th) - 1)),
}


def _lap_polar(f):
    return sp.diff(f, r, 2) + sp.diff(f, r) / r + sp.diff(f, th, 2) / r**2


@pytest.fixture(scope="module", params=["strain", "shear"])
def flow2d(request):
    spec = FLOWS_2D[request.param]
    ur = sp.diff(spec["psi"], th) / r
    ut = -sp.diff(spec["psi"], r)
    return request.param, spec, ur, ut, spec["p"]


def test_2d_divergence_free_and_stokes_momentum(flow2d):
    _, _, ur, ut, p = flow2d
    div = sp.diff(r * ur, r) / r + sp.diff(ut, th) / r
    # polar components of mu lap u - grad p
    m_r = mu * (_lap_polar(ur) - ur / r**2 - 2 / r**2 * sp.diff(ut, th)) - sp.diff(p, r)
    m_t = mu * (_lap_polar(ut) - ut / r**2 + 2 / r**2 * sp.diff(ur, th)) - sp.diff(p, th) / r
    assert [sp.simplify(e) for e in (div, m_r, m_t)] == [0, 0, 0]


def test_2d_no_slip_and_far_field(flow2d):
    _, spec, ur, ut, p = flow2d
    assert sp.simplify(ur.subs(r, a)) == 0 and sp.simplify(ut.subs(r, a)) == 0
    # far away the disturbance decays: u - u_inf -> 0 and p -> 0 along every ray
    fx, fy = (sp.sympify(c).subs({x: r * sp.cos(th), y: r * sp.sin(th)}) for c in spec["far"]())
    ux = ur * sp.cos(th) - ut * sp.sin(th)
    uy = ur * sp.sin(th) + ut * sp.cos(th)
    for diff in (ux - fx, uy - fy, p):
        assert sp.limit(sp.expand(sp.simplify(diff)), r, sp.oo) == 0


def test_2d_wall_stress_formula_and_forces(flow2d):
    name, spec, ur, ut, p = flow2d
    s_rt = sp.simplify((mu * (r * sp.diff(ut / r, r) + sp.diff(ur, th) / r)).subs(r, a))
    visc_rr = sp.simplify((2 * mu * sp.diff(ur, r)).subs(r, a))
    assert sp.simplify(s_rt - spec["stress_theta"]) == 0
    assert visc_rr == 0  # the viscous traction is tangential on the no-slip wall
    p_a = p.subs(r, a)

    def ring(f):
        return sp.simplify(sp.integrate(sp.expand(f * a), (th, 0, 2 * sp.pi)))

    # force components from sigma . e_r = (sigma_rr, sigma_rtheta) in polar components
    fv = [ring(-s_rt * sp.sin(th)), ring(s_rt * sp.cos(th))]
    fp = [ring(-p_a * sp.cos(th)), ring(-p_a * sp.sin(th))]
    torque = ring(a * s_rt)
    assert fv + fp == [0, 0, 0, 0]
    expected = 0 if name == "strain" else -2 * sp.pi * mu * gam * a**2
    assert sp.simplify(torque - expected) == 0
    # the numpy exact forces say the same
    forces = (analytic.cylinder_strain_forces(strain_rate=2.5, radius=0.07, mu=1.3) if name == "strain"
              else analytic.cylinder_shear_forces(shear_rate=2.5, radius=0.07, mu=1.3))
    want = float(sp.sympify(expected).subs({mu: 1.3, a: 0.07, gam: 2.5}))
    assert forces["torque"] == pytest.approx(want, rel=RTOL, abs=1e-300)
    assert np.all(forces["total_force"] == 0) and forces["pressure_torque"] == 0


def _cartesian_psi(name):
    """The same stream function written in x, y (for the velocity gradient by plain differentiation)."""
    r2 = x**2 + y**2
    if name == "strain":
        return E / 2 * (r2 - 2 * a**2 + a**4 / r2) * (2 * x * y / r2)
    return (-(gam / 4) * (r2 - 2 * a**2 + a**4 / r2) * ((x**2 - y**2) / r2) + gam / 4 * r2
            - gam / 4 * a**2 * sp.log(r2 / a**2))


def _numeric_2d(name):
    kw = dict(radius=0.07, center=[0.3, -0.2])
    if name == "strain":
        kw["strain_rate"] = 2.5
        return (kw, analytic.cylinder_strain_velocity, analytic.cylinder_strain_velocity_gradient,
                analytic.cylinder_strain_pressure, analytic.cylinder_strain_wall_traction)
    kw["shear_rate"] = 2.5
    return (kw, analytic.cylinder_shear_velocity, analytic.cylinder_shear_velocity_gradient,
            analytic.cylinder_shear_pressure, analytic.cylinder_shear_wall_traction)


def test_2d_numpy_matches_symbolic(flow2d):
    name, spec, ur, ut, p = flow2d
    kw, vel_fn, grad_fn, p_fn, trac_fn = _numeric_2d(name)
    vals = {a: 0.07, mu: 1.3, E: 2.5, gam: 2.5}
    rng = np.random.default_rng(3)
    rad = 0.07 * (1 + 3 * rng.random(50))
    t = rng.uniform(0, 2 * np.pi, 50)
    rel = np.column_stack([rad * np.cos(t), rad * np.sin(t)])
    pts = rel + kw["center"]
    f_ur, f_ut, f_p = (sp.lambdify((r, th), e.subs(vals), "numpy") for e in (ur, ut, p))
    psi = _cartesian_psi(name).subs(vals)
    vel = sp.Matrix([sp.diff(psi, y), -sp.diff(psi, x)])
    f_g = sp.lambdify((x, y), vel.jacobian([x, y]), "numpy")
    er = np.column_stack([np.cos(t), np.sin(t)])
    e_theta = np.column_stack([-np.sin(t), np.cos(t)])
    want_u = f_ur(rad, t)[:, None] * er + f_ut(rad, t)[:, None] * e_theta
    want_g = np.array([np.asarray(f_g(*q), float) for q in rel])
    want_p = f_p(rad, t)
    np.testing.assert_allclose(vel_fn(pts, **kw), want_u, rtol=0, atol=RTOL * np.abs(want_u).max())
    np.testing.assert_allclose(grad_fn(pts, **kw), want_g, rtol=0, atol=RTOL * np.abs(want_g).max())
    np.testing.assert_allclose(p_fn(pts, mu=1.3, **kw), want_p, rtol=0, atol=RTOL * np.abs(want_p).max())
    # traction at the foot points, from the e_theta formula; signed along t = (n_y, -n_x) = -e_theta
    stress = sp.lambdify(th, spec["stress_theta"].subs(vals), "numpy")(t)
    trac = trac_fn(pts, mu=1.3, **kw)
    np.testing.assert_allclose(trac, stress[:, None] * e_theta, rtol=0, atol=RTOL * 1.3 * 2.5 * 4)
    np.testing.assert_allclose(analytic.signed_wall_shear_stress(trac, er), -stress, rtol=0,
                               atol=RTOL * 1.3 * 2.5 * 4)


# ----------------------------------------------------------------------------------------------
# 3D Stokes sphere in a uniform stream U e_x: the Cartesian form of PHYSICS.md, checked in spherical
# coordinates about the x axis (theta from e_x)

def _sphere():
    dist = sp.sqrt(x**2 + y**2 + z**2)
    xv = sp.Matrix([x, y, z])
    ex = sp.Matrix([1, 0, 0])
    u = (U * ex - 3 * a / 4 * (U * ex / dist + U * x * xv / dist**3)
         - a**3 / 4 * (U * ex / dist**3 - 3 * U * x * xv / dist**5))
    p = -sp.Rational(3, 2) * mu * a * U * x / dist**3
    return u, u.jacobian([x, y, z]), p


@pytest.fixture(scope="module")
def sphere():
    return _sphere()


def _spherical_components(u, p):
    """(u_r, u_theta, u_phi, p) of the Cartesian fields in spherical coordinates about the x axis."""
    sub = {x: r * sp.cos(th), y: r * sp.sin(th) * sp.cos(ph), z: r * sp.sin(th) * sp.sin(ph)}
    er = sp.Matrix([sp.cos(th), sp.sin(th) * sp.cos(ph), sp.sin(th) * sp.sin(ph)])
    et = sp.Matrix([-sp.sin(th), sp.cos(th) * sp.cos(ph), sp.cos(th) * sp.sin(ph)])
    ep = sp.Matrix([0, -sp.sin(ph), sp.cos(ph)])
    dist = sp.sqrt(x**2 + y**2 + z**2).subs(sub, simultaneous=True)

    def reduce(e):  # sin^2 = 1 - cos^2 for both angles, then factor (far cheaper than simplify)
        e = sp.expand(sp.expand(e.xreplace({dist: r})).subs(sp.sin(ph) ** 2, 1 - sp.cos(ph) ** 2))
        return sp.factor(sp.expand(e.subs(sp.sin(th) ** 2, 1 - sp.cos(th) ** 2)))

    us = u.subs(sub, simultaneous=True)
    comps = [reduce((us.T * e)[0]) for e in (er, et, ep)]
    return (*comps, reduce(p.subs(sub, simultaneous=True)))


@pytest.fixture(scope="module")
def sphere_polar(sphere):
    u, _, p = sphere
    return _spherical_components(u, p)


def test_sphere_divergence_free_and_stokes_momentum(sphere_polar):
    ur, ut, up, p = sphere_polar
    assert up == 0  # axisymmetric about the stream

    def lap(f):
        return (sp.diff(r**2 * sp.diff(f, r), r) / r**2
                + sp.diff(sp.sin(th) * sp.diff(f, th), th) / (r**2 * sp.sin(th)))

    div = sp.diff(r**2 * ur, r) / r**2 + sp.diff(sp.sin(th) * ut, th) / (r * sp.sin(th))
    m_r = mu * (lap(ur) - 2 * ur / r**2 - 2 / (r**2 * sp.sin(th)) * sp.diff(ut * sp.sin(th), th)) - sp.diff(p, r)
    m_t = mu * (lap(ut) + 2 / r**2 * sp.diff(ur, th) - ut / (r**2 * sp.sin(th) ** 2)) - sp.diff(p, th) / r
    assert [sp.simplify(e) for e in (div, m_r, m_t)] == [0, 0, 0]


def test_sphere_no_slip_far_field_traction_and_drag(sphere_polar):
    ur, ut, _, p = sphere_polar
    assert sp.simplify(ur.subs(r, a)) == 0 and sp.simplify(ut.subs(r, a)) == 0
    # far field U e_x = U (cos theta e_r - sin theta e_theta); p -> 0
    for diff in (ur - U * sp.cos(th), ut + U * sp.sin(th), p):
        assert sp.limit(sp.expand(diff), r, sp.oo) == 0
    s_rt = sp.simplify((mu * (r * sp.diff(ut / r, r) + sp.diff(ur, th) / r)).subs(r, a))
    visc_rr = sp.simplify((2 * mu * sp.diff(ur, r)).subs(r, a))
    # the tangential traction (3 mu U / 2a)(e_x - (e_x . n) n) = -(3 mu U / 2a) sin theta e_theta
    assert visc_rr == 0 and sp.simplify(s_rt + 3 * mu * U / (2 * a) * sp.sin(th)) == 0
    p_a = p.subs(r, a)

    def sphere_integral(f):  # axisymmetric: the phi integral is 2 pi
        return sp.simplify(sp.integrate(sp.expand(f * 2 * sp.pi * a**2 * sp.sin(th)), (th, 0, sp.pi)))

    fv = sphere_integral(-s_rt * sp.sin(th))
    fp = sphere_integral(-p_a * sp.cos(th))
    assert sp.simplify(fv - 4 * sp.pi * mu * a * U) == 0
    assert sp.simplify(fp - 2 * sp.pi * mu * a * U) == 0
    forces = analytic.sphere_stokes_forces(stream=[0.4, 0, 0], radius=0.05, mu=1.3)
    vals = {U: 0.4, a: 0.05, mu: 1.3}
    assert forces["viscous_force"][0] == pytest.approx(float((4 * sp.pi * mu * a * U).subs(vals)), rel=RTOL)
    assert forces["pressure_force"][0] == pytest.approx(float((2 * sp.pi * mu * a * U).subs(vals)), rel=RTOL)
    assert forces["total_force"][0] == pytest.approx(float((6 * sp.pi * mu * a * U).subs(vals)), rel=RTOL)
    assert np.all(forces["total_force"][1:] == 0) and np.all(forces["torque"] == 0)


def _random_shell(rng, n, radius, centre):
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * radius * (1 + 3 * rng.random(n))[:, None] + centre, d


def test_sphere_numpy_matches_symbolic(sphere):
    u, g, p = sphere
    vals = {U: 0.4, a: 0.05, mu: 1.3}
    centre = np.array([0.1, -0.3, 0.2])
    rng = np.random.default_rng(5)
    pts, d = _random_shell(rng, 40, 0.05, centre)
    rel = pts - centre
    kw = dict(stream=[0.4, 0.0, 0.0], radius=0.05, center=centre)
    f_u, f_g, f_p = (sp.lambdify((x, y, z), e.subs(vals), "numpy") for e in (u, g, p))
    want_u = np.array([np.ravel(f_u(*q)) for q in rel])
    want_g = np.array([np.asarray(f_g(*q), float) for q in rel])
    want_p = np.array([f_p(*q) for q in rel])
    np.testing.assert_allclose(analytic.sphere_stokes_velocity(pts, **kw), want_u, rtol=0,
                               atol=RTOL * np.abs(want_u).max())
    np.testing.assert_allclose(analytic.sphere_stokes_velocity_gradient(pts, **kw), want_g, rtol=0,
                               atol=RTOL * np.abs(want_g).max())
    np.testing.assert_allclose(analytic.sphere_stokes_pressure(pts, mu=1.3, **kw), want_p, rtol=0,
                               atol=RTOL * np.abs(want_p).max())
    trac = analytic.sphere_stokes_wall_traction(pts, mu=1.3, **kw)
    want_t = 1.5 * 1.3 * 0.4 / 0.05 * (np.array([1.0, 0, 0]) - d[:, :1] * d)
    np.testing.assert_allclose(trac, want_t, rtol=0, atol=RTOL * np.abs(want_t).max())


def test_sphere_any_stream_direction_is_the_rotated_flow():
    """u(x; Q U) = Q u(Q^T x; U), G likewise, p(x; Q U) = p(Q^T x; U), for a rotation Q."""
    rng = np.random.default_rng(8)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    pts, _ = _random_shell(rng, 30, 0.05, np.zeros(3))
    base = np.array([0.4, 0.0, 0.0])
    kw = dict(radius=0.05)
    got = analytic.sphere_stokes_velocity(pts, stream=q @ base, **kw)
    want = analytic.sphere_stokes_velocity(pts @ q, stream=base, **kw) @ q.T
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * 0.4)
    g1 = analytic.sphere_stokes_velocity_gradient(pts, stream=q @ base, **kw)
    g0 = q @ analytic.sphere_stokes_velocity_gradient(pts @ q, stream=base, **kw) @ q.T
    np.testing.assert_allclose(g1, g0, rtol=0, atol=RTOL * np.abs(g0).max())
    p1 = analytic.sphere_stokes_pressure(pts, stream=q @ base, mu=1.3, **kw)
    p0 = analytic.sphere_stokes_pressure(pts @ q, stream=base, mu=1.3, **kw)
    np.testing.assert_allclose(p1, p0, rtol=0, atol=RTOL * np.abs(p0).max())


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="3 components"):
        analytic.sphere_stokes_velocity(np.ones((2, 2)), stream=[1, 0, 0], radius=1.0)
    with pytest.raises(ValueError, match="stream must be a 3-vector"):
        analytic.sphere_stokes_velocity(np.ones((2, 3)) * 3, stream=[1, 0], radius=1.0)
    with pytest.raises(ValueError, match="body centre"):
        analytic.cylinder_strain_wall_traction([[0.0, 0.0]], strain_rate=1.0, radius=1.0, mu=1.0)
