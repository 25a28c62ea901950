"""The exact solutions, checked against independent 1-D numerical solutions and closed forms."""

import numpy as np
import pytest
from scipy.linalg import solve_banded

from mpsshear import analytic

RHO, MU = 1260.0, 1.412
NU = MU / RHO
R1, R2 = 0.05, 0.125


def crank_nicolson(x, u0, t_end, *, nu, source=0.0, left=0.0, right=0.0, radial=False, steps=4000):
    """Solve u_t = nu (u_xx [+ u_x/x - u/x^2]) + source on grid x, Dirichlet ends, by Crank-Nicolson.

    An independent check of the series solutions; the grid loop is over time steps only.
    """
    h = x[1] - x[0]
    xi = x[1:-1]
    lower = np.full(xi.size, nu / h**2)
    upper = np.full(xi.size, nu / h**2)
    diag = np.full(xi.size, -2 * nu / h**2)
    if radial:
        lower -= nu / (2 * h * xi)
        upper += nu / (2 * h * xi)
        diag -= nu / xi**2
    dt = t_end / steps
    ab = np.zeros((3, xi.size))
    ab[0, 1:] = -0.5 * dt * upper[:-1]
    ab[1] = 1 - 0.5 * dt * diag
    ab[2, :-1] = -0.5 * dt * lower[1:]
    u = u0.copy()
    u[0], u[-1] = left, right
    for _ in range(steps):
        lap = diag * u[1:-1] + lower * u[:-2] + upper * u[2:]
        rhs = u[1:-1] + 0.5 * dt * lap + dt * source
        rhs[0] += 0.5 * dt * lower[0] * left  # implicit half (the explicit half is in lap)
        rhs[-1] += 0.5 * dt * upper[-1] * right
        u[1:-1] = solve_banded((1, 1), ab, rhs)
    return u


def poiseuille_case(accel=0.5, height=0.2):
    return {
        "dimension": 2,
        "fluid": {"density": RHO, "viscosity": MU},
        "periodic": {"x": [0.0, 0.5]},
        "walls": [
            {"name": "bottom", "surface": {"plane": {"point": [0.0, 0.0], "normal": [0.0, 1.0]}}},
            {"name": "top", "surface": {"plane": {"point": [0.0, height], "normal": [0.0, -1.0]}}},
        ],
        "reference": {"flow": "poiseuille", "accel": accel, "height": height, "y0": 0.0, "start": 0.0},
    }


def taylor_couette_case(omega=5.0):
    return {
        "dimension": 2,
        "fluid": {"density": RHO, "viscosity": MU},
        "periodic": {},
        "walls": [
            {"name": "inner", "surface": {"cylinder": {"center": [0.0, 0.0], "radius": R1}},
             "motion": {"angular_velocity": omega, "center": [0.0, 0.0]}},
            {"name": "outer", "surface": {"cylinder": {"center": [0.0, 0.0], "radius": R2}}},
        ],
        "reference": {"flow": "taylor_couette", "omega": omega, "inner_radius": R1,
                      "outer_radius": R2, "center": [0.0, 0.0], "start": 0.0},
    }


@pytest.mark.parametrize("t", [0.05, 0.5, 3.0])
def test_poiseuille_startup_matches_numerical_solution(t):
    a, h = 0.5, 0.2
    y = np.linspace(0, h, 401)
    numeric = crank_nicolson(y, np.zeros_like(y), t, nu=NU, source=a, steps=2000)
    exact = analytic.poiseuille_velocity(y, t, accel=a, height=h, nu=NU)
    assert np.max(np.abs(exact - numeric)) <= 1e-4 * np.max(np.abs(exact))


def test_poiseuille_steady_and_wall_shear_signs():
    a, h = 0.5, 0.2
    case = poiseuille_case(a, h)
    steady_rate = a * (h / 2) / NU
    assert analytic.wall_shear_rate(case, "bottom", np.inf) == pytest.approx(steady_rate, rel=1e-12)
    assert analytic.wall_shear_rate(case, "top", np.inf) == pytest.approx(-steady_rate, rel=1e-12)
    assert analytic.wall_shear_stress(case, "bottom", np.inf) == pytest.approx(RHO * a * h / 2, rel=1e-12)
    # PHYSICS.md: still 1 % below steady at t = 16 s, and zero at the start
    assert analytic.wall_shear_rate(case, "bottom", 16.0) / steady_rate == pytest.approx(0.99, abs=2e-3)
    assert analytic.wall_shear_rate(case, "bottom", 0.0) == 0.0
    # both walls are pulled along +x by the flow: the force per unit depth is rho a h L each
    for wall in ("bottom", "top"):
        np.testing.assert_allclose(analytic.drag_per_length(case, wall, np.inf), [RHO * a * h / 2 * 0.5, 0.0])


def test_couette_and_stokes_startup_match_numerical_solution():
    u_top, h, t = 0.3, 0.2, 0.4
    y = np.linspace(0, h, 401)
    numeric = crank_nicolson(y, np.zeros_like(y), t, nu=NU, right=u_top, steps=4000)
    exact = analytic.couette_velocity(y, t, speed=u_top, height=h, nu=NU)
    assert np.max(np.abs(exact - numeric)) <= 2e-3 * u_top
    # Stokes' first problem on a domain deep enough to be semi-infinite
    y = np.linspace(0, 0.1, 801)
    numeric = crank_nicolson(y, np.zeros_like(y), 0.2, nu=NU, left=1.0, steps=4000)
    exact = analytic.stokes_first_velocity(y, 0.2, speed=1.0, nu=NU)
    assert np.max(np.abs(exact - numeric)) <= 2e-3


def test_stokes_first_wall_shear():
    case = {"fluid": {"density": RHO, "viscosity": MU}, "walls": [{"name": "plate", "motion": {"velocity": [1.0, 0]}}],
            "reference": {"flow": "stokes_first", "speed": 1.0, "y0": 0.0}}
    for t in (0.01, 0.1, 1.0):
        assert analytic.wall_shear_rate(case, "plate", t) == pytest.approx(-1.0 / np.sqrt(np.pi * NU * t), rel=1e-12)


@pytest.mark.parametrize("t", [0.02, 0.1, 0.5])
def test_taylor_couette_startup_matches_numerical_solution(t):
    omega = 5.0
    r = np.linspace(R1, R2, 601)
    numeric = crank_nicolson(r, np.zeros_like(r), t, nu=NU, left=omega * R1, radial=True, steps=3000)
    exact = analytic.taylor_couette_velocity(r, t, omega=omega, inner_radius=R1, outer_radius=R2, nu=NU)
    assert np.max(np.abs(exact[1:-1] - numeric[1:-1])) <= 1e-4 * omega * R1


def test_taylor_couette_steady_wall_values():
    omega = 20.0
    case = taylor_couette_case(omega)
    denom = R2**2 - R1**2
    assert analytic.wall_shear_rate(case, "inner", np.inf) == pytest.approx(2 * omega * R2**2 / denom, rel=1e-12)
    assert analytic.wall_shear_rate(case, "outer", np.inf) == pytest.approx(2 * omega * R1**2 / denom, rel=1e-12)
    torque = analytic.torque_per_length(case, "inner", np.inf)
    assert torque == pytest.approx(-4 * np.pi * MU * omega * R1**2 * R2**2 / denom, rel=1e-12)
    # the torques on the two cylinders balance in the steady state
    assert analytic.torque_per_length(case, "outer", np.inf) == pytest.approx(-torque, rel=1e-12)
    np.testing.assert_array_equal(analytic.drag_per_length(case, "inner", np.inf), [0.0, 0.0])


def test_taylor_couette_series_starts_from_rest():
    r = np.linspace(R1, R2, 51)[1:-1]
    u = analytic.taylor_couette_velocity(r, 1e-4, omega=10.0, inner_radius=R1, outer_radius=R2, nu=NU)
    assert np.max(np.abs(u[5:])) <= 1e-3 * 10.0 * R1  # away from the moving wall, still at rest


@pytest.mark.parametrize("flow", ["poiseuille", "taylor_couette"])
def test_velocity_gradient_matches_finite_differences(flow):
    case = poiseuille_case() if flow == "poiseuille" else taylor_couette_case(10.0)
    rng = np.random.default_rng(1)
    angle = rng.uniform(0, 2 * np.pi, 20)
    radius = rng.uniform(R1 * 1.1, R2 * 0.9, 20)
    pts = np.c_[radius * np.cos(angle), radius * np.sin(angle)]
    if flow == "poiseuille":
        pts = np.c_[rng.uniform(0, 0.5, 20), rng.uniform(0.01, 0.19, 20)]
    t, eps = 0.3, 1e-6
    grad = analytic.velocity_gradient(case, pts, t)
    for j in range(2):
        step = np.zeros(2)
        step[j] = eps
        fd = (analytic.velocity(case, pts + step, t) - analytic.velocity(case, pts - step, t)) / (2 * eps)
        np.testing.assert_allclose(grad[:, :, j], fd, rtol=1e-5, atol=1e-6 * np.abs(grad).max())


def test_unknown_or_missing_reference_is_a_case_error():
    from mpsshear.errors import CaseError

    with pytest.raises(CaseError, match="no reference flow"):
        analytic.wall_shear_rate({"walls": []}, "bottom", 1.0)
    bad = poiseuille_case()
    bad["reference"] = {"flow": "poiseuile"}
    with pytest.raises(CaseError, match="unknown"):
        analytic.wall_shear_rate(bad, "bottom", 1.0)
    with pytest.raises(CaseError, match="no wall named"):
        analytic.wall_shear_rate(poiseuille_case(), "left", 1.0)


def test_taylor_couette_wall_without_declared_motion_spins_with_the_reference():
    case = taylor_couette_case(20.0)
    expected = analytic.wall_shear_rate(case, "inner", np.inf)
    case["walls"][0]["motion"] = None
    assert analytic.wall_shear_rate(case, "inner", np.inf) == pytest.approx(expected, rel=1e-12)


def test_walls_found_from_particles_are_matched_by_position():
    case = poiseuille_case(0.5, 0.2)
    case["walls"] = []  # nothing declared: walls named by the estimator, matched by where they are
    assert analytic.wall_shear_rate(case, "wall1", np.inf, near=[0.3, 0.201]) == pytest.approx(
        analytic.wall_shear_rate(poiseuille_case(0.5, 0.2), "top", np.inf), rel=1e-12)
    tc = taylor_couette_case(10.0)
    tc["walls"] = []
    assert analytic.wall_shear_rate(tc, "wall0", np.inf, near=[0.0, -0.049]) == pytest.approx(
        analytic.wall_shear_rate(taylor_couette_case(10.0), "inner", np.inf), rel=1e-12)


def test_stokes_first_far_wall_is_evaluated_where_it_is():
    case = {"fluid": {"density": RHO, "viscosity": MU},
            "walls": [{"name": "plate", "surface": {"plane": {"point": [0, 0], "normal": [0, 1]}},
                       "motion": {"velocity": [0.5, 0]}},
                      {"name": "top", "surface": {"plane": {"point": [0, 0.2], "normal": [0, -1]}}}],
            "reference": {"flow": "stokes_first", "speed": 0.5, "y0": 0.0}}
    plate = analytic.wall_shear_rate(case, "plate", 0.5)
    assert plate == pytest.approx(-0.5 / np.sqrt(np.pi * NU * 0.5), rel=1e-12)
    # the far wall sees the tail of the erfc layer, not the plate's shear
    assert abs(analytic.wall_shear_rate(case, "top", 0.5)) < 1e-6 * abs(plate)
