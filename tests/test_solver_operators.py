"""Unit tests of the reference solver's numerics: kernel, neighbour pairs, operators, MLS, walls, PPE."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from reference_solver.boundary import Wall, mirror_points, mls_values
from reference_solver.kernel import lattice_constants, weight
from reference_solver.neighbors import Box, query_pairs
from reference_solver.operators import PairGeometry, corrective_matrix, divergence, gradient, laplacian, number_density
from reference_solver.pressure import PressureSolver, assemble, pcg

L0 = 0.01
RE = 2.1 * L0


def lattice(n=15, jitter=0.0, seed=0):
    """A square lattice (n*n, 2) of spacing L0, optionally jittered by jitter*L0."""
    i = np.arange(n) * L0
    x = np.stack(np.meshgrid(i, i, indexing="ij"), -1).reshape(-1, 2)
    return x + jitter * L0 * np.random.default_rng(seed).uniform(-1, 1, x.shape)


def geometry(x, box=None):
    box = box or Box.make(2)
    pairs = query_pairs(x, RE * 1.1, box)
    return PairGeometry.at(pairs[:, 0], pairs[:, 1], x, box, RE)


def interior(x, margin=3):
    lo, hi = x.min(0) + margin * L0, x.max(0) - margin * L0
    return np.all((x > lo - 1e-12) & (x < hi + 1e-12), axis=1)


def test_weight_vanishes_outside_and_lattice_constants_match_a_direct_sum():
    r = np.array([0.0, 0.5, 1.0, 2.0, 2.1, 3.0]) * L0
    np.testing.assert_allclose(weight(r, RE), [0.0, 3.2, 1.1, 0.05, 0.0, 0.0], rtol=1e-12)
    n0, lam = lattice_constants(L0, RE)
    x = lattice(9)
    g = geometry(x)
    centre = np.argmin(np.linalg.norm(x - x.mean(0), axis=1))
    assert number_density(g)[centre] == pytest.approx(n0, rel=1e-12)
    sel = (g.a == centre) | (g.b == centre)
    assert (g.r[sel] ** 2 * g.w[sel]).sum() / g.w[sel].sum() == pytest.approx(lam, rel=1e-12)


def test_periodic_pairs_equal_brute_force_minimum_image():
    rng = np.random.default_rng(1)
    box = Box.make(2, {0: (-0.05, 0.07)})
    x = np.stack([rng.uniform(-0.05, 0.07, 300), rng.uniform(0.0, 0.1, 300)], 1)
    got = {tuple(p) for p in query_pairs(x, RE, box)}
    d = x[None] - x[:, None]
    d[..., 0] -= 0.12 * np.round(d[..., 0] / 0.12)
    close = np.linalg.norm(d, axis=-1) < RE
    want = {(i, j) for i, j in zip(*np.nonzero(np.triu(close, 1)))}
    assert got == want and len(want) > 100


def test_laplacian_of_a_quadratic_is_exact_on_the_lattice():
    x = lattice()
    g = geometry(x)
    n0, lam = lattice_constants(L0, RE)
    phi = 3.0 * x[:, 0] ** 2 - 2.0 * x[:, 0] * x[:, 1] + 5.0 * x[:, 1] ** 2 + x[:, 0]
    lap = laplacian(g, phi, n0, lam)
    np.testing.assert_allclose(lap[interior(x)], 16.0, rtol=1e-10)
    vec = laplacian(g, np.stack([phi, 2 * phi], 1), n0, lam)
    np.testing.assert_allclose(vec[interior(x)], [[16.0, 32.0]] * interior(x).sum(), rtol=1e-10)


def test_divergence_and_gradient_of_linear_fields_are_exact_on_the_lattice():
    x = lattice()
    g = geometry(x)
    n0, _ = lattice_constants(L0, RE)
    u = np.stack([2.0 * x[:, 0] + x[:, 1], -0.5 * x[:, 1]], 1)
    np.testing.assert_allclose(divergence(g, u, n0)[interior(x)], 1.5, rtol=1e-10)
    p = 7.0 * x[:, 0] - 3.0 * x[:, 1]
    np.testing.assert_allclose(gradient(g, p, n0, base="own")[interior(x)], [[7.0, -3.0]] * interior(x).sum(), rtol=1e-10)


def test_corrective_matrix_makes_the_gradient_exact_on_a_disordered_cloud():
    x = lattice(jitter=0.25)
    g = geometry(x)
    n0, _ = lattice_constants(L0, RE)
    p = 7.0 * x[:, 0] - 3.0 * x[:, 1]
    inner = interior(x)
    plain = gradient(g, p, n0, base="own")[inner]
    fixed = gradient(g, p, n0, base="own", correction=corrective_matrix(g, n0))[inner]
    np.testing.assert_allclose(fixed, [[7.0, -3.0]] * inner.sum(), rtol=1e-9, atol=1e-9)
    assert np.abs(plain - [7.0, -3.0]).max() > 0.1  # the uncorrected gradient is not exact there


def test_min_gradient_gives_no_force_for_a_uniform_pressure():
    x = lattice()
    g = geometry(x)
    n0, _ = lattice_constants(L0, RE)
    grad = gradient(g, np.full(len(x), 100.0), n0, base="min")
    np.testing.assert_allclose(grad, 0.0, atol=1e-9)  # phat = p: no force from a uniform pressure


def test_mls_reproduces_a_quadratic_field_at_arbitrary_points():
    data = lattice(jitter=0.2)
    rng = np.random.default_rng(3)
    q = rng.uniform(0.04, 0.1, (40, 2))
    pts = np.concatenate([data, q])
    pairs = query_pairs(pts, RE, Box.make(2))
    a, b = pairs[:, 0], pairs[:, 1]
    cross = (a < len(data)) & (b >= len(data))
    di, qi = a[cross], b[cross] - len(data)
    dx = data[di] - q[qi]
    r = np.linalg.norm(dx, axis=1)
    f = lambda x: np.stack([1 + 2 * x[:, 0] - x[:, 1] ** 2 * 40, 3 * x[:, 0] * x[:, 1] * 50], 1)
    got = mls_values(qi, dx, r, f(data)[di], len(q), RE, L0)
    np.testing.assert_allclose(got, f(q), rtol=1e-8, atol=1e-10)


def test_mirror_points_of_plane_and_circle_walls():
    plane = Wall("bottom", "plane", np.zeros(2), normal=np.array([0.0, 1.0]))
    circle = Wall("outer", "circle", np.zeros(2), radius=0.1, fluid_outside=False)
    x = np.array([[0.3, -0.02], [0.0, 0.12]])
    m1 = mirror_points([plane, circle], np.array([0, 1]), x, 1)
    m2 = mirror_points([plane, circle], np.array([0, 1]), x, 2)
    np.testing.assert_allclose(m1, [[0.3, 0.02], [0.0, 0.08]], atol=1e-15)
    np.testing.assert_allclose(m2, [[0.3, 0.04], [0.0, 0.06]], atol=1e-15)


def test_rotating_wall_moves_rigidly_and_carries_its_rigid_velocity():
    wall = Wall("inner", "circle", np.zeros(2), radius=0.05, omega=5.0, axis_center=np.zeros(2))
    x0 = np.array([[0.05, 0.0], [0.0, 0.04]])
    t = 0.1
    np.testing.assert_allclose(wall.moved(x0, t)[0], 0.05 * np.array([np.cos(0.5), np.sin(0.5)]), atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(wall.moved(x0, t), axis=1), [0.05, 0.04], rtol=1e-14)
    np.testing.assert_allclose(wall.velocity_at(x0), [[0.0, 0.25], [-0.2, 0.0]], atol=1e-15)


@pytest.mark.parametrize("closure", ["project", "compressibility"])
@pytest.mark.parametrize("method", ["direct", "amg"])
def test_closed_domain_pressure_equation_is_solved_soundly(closure, method):
    """The pure-Neumann PPE: 'project' solves the compatible part with zero mean, 'compressibility'
    the shifted definite system; both solvers agree."""
    x = lattice(30, jitter=0.1)
    g = geometry(x)
    n0, lam = lattice_constants(L0, RE)
    coef = 4.0 / (lam * n0)
    index = np.arange(len(x))
    b = np.sin(40 * x[:, 0]) * np.cos(30 * x[:, 1]) + 0.3  # not compatible: mean 0.3
    solver = PressureSolver(method, closure, tol=1e-10)
    shift = 1e-3 * 4.0 / lam if closure == "compressibility" else 0.0
    A = assemble(g.a, g.b, g.w, index, len(x), coef, shift, pin=solver.pin)
    p = solver.solve(A, b)
    plain = assemble(g.a, g.b, g.w, index, len(x), coef, shift)
    if closure == "project":
        assert abs(p.mean()) < 1e-9 * np.abs(p).max()
        res = plain @ p - (b - b.mean())
    else:
        res = plain @ p - b
    assert np.linalg.norm(res) < 1e-8 * np.linalg.norm(b) * 10


def test_pcg_matches_a_direct_solve():
    x = lattice(12)
    g = geometry(x)
    A = assemble(g.a, g.b, g.w, np.arange(len(x)), len(x), 1.0, 0.5)
    b = np.random.default_rng(0).normal(size=len(x))
    p, its, ok = pcg(A, b, np.zeros_like(b), lambda r: r / A.diagonal(), 1e-12, 500)
    assert ok and its > 1
    np.testing.assert_allclose(p, spla.spsolve(A.tocsc(), b), rtol=1e-9, atol=1e-12)


def test_corrected_divergence_of_a_shear_flow_vanishes_on_a_disordered_cloud():
    x = lattice(jitter=0.25)
    g = geometry(x)
    n0, _ = lattice_constants(L0, RE)
    u = np.stack([5.0 * x[:, 1] + 2.0 * x[:, 0], -2.0 * x[:, 1] + 3.0 * x[:, 0]], 1)  # divergence-free
    inner = interior(x)
    fixed = divergence(g, u, n0, correction=corrective_matrix(g, n0))[inner]
    plain = divergence(g, u, n0)[inner]
    np.testing.assert_allclose(fixed, 0.0, atol=1e-9)
    assert np.abs(plain).max() > 0.1


@pytest.mark.parametrize("scene,resolution", [("couette", 10), ("taylor_couette", 8)])
def test_verlet_list_holds_every_interacting_pair_and_ignores_a_common_drift(scene, resolution):
    """After every step the Verlet list holds exactly the pairs a fresh search finds within r_e
    (no pair is missed however the list was kept), and a displacement shared by every point
    triggers no rebuild while the fluid sliding past the walls by more than the skin does."""
    from reference_solver.scenes import BUILDERS, SCENES, SCHEME_DEFAULTS
    from reference_solver.solver import Simulation

    params = dict(SCENES[scene]["params"])
    params.update({"speed": 5.0} if scene == "couette" else {"omega": 50.0})  # fast: pairs change every few steps
    sim = Simulation(BUILDERS[scene](resolution, params, 2.1), dict(SCHEME_DEFAULTS))
    for _ in range(40):
        sim.step(sim.time_step())
        sim._ensure_pairs(sim.pos, sim.t)
        listed = PairGeometry.at(sim.I, sim.J, sim.pos, sim.scene.box, sim.r_e)
        fresh = query_pairs(sim.pos, sim.r_e, sim.scene.box)
        assert set(zip(listed.a.tolist(), listed.b.tolist())) == set(map(tuple, fresh.tolist()))
    assert sim.builds > 1
    if scene == "couette":  # a periodic strip: shift everything along the walls by 0.7 l0
        builds = sim.builds
        sim._ensure_pairs(sim.pos + [0.7 * sim.l0, 0.0], None)
        assert sim.builds == builds
        moved = sim.pos.copy()
        moved[sim.fluid, 0] += 0.2 * sim.l0  # the fluid slides past the walls by 0.2 l0 < skin: still valid
        sim._ensure_pairs(moved, None)
        assert sim.builds == builds
        moved[sim.fluid, 0] += 0.15 * sim.l0  # 0.35 l0 > skin = 0.3 l0: rebuilt
        sim._ensure_pairs(moved, None)
        assert sim.builds == builds + 1


def test_ppe_matrices_of_one_pattern_are_independent_and_canonical():
    """Matrices filled from one pattern equal a direct assembly, and an in-place operation on one
    (as spsolve's canonicalisation or eliminate_zeros do) leaves the next intact."""
    from reference_solver.pressure import PPEPattern

    x = lattice(14, jitter=0.2)
    pairs = query_pairs(x, 1.2 * RE, Box.make(2))  # a Verlet list: skin pairs carry w = 0
    pattern = PPEPattern(pairs[:, 0], pairs[:, 1], np.arange(len(x)), len(x), pin=True)
    g = PairGeometry.at(pairs[:, 0], pairs[:, 1], x, Box.make(2), RE)
    w = g.pair_values(g.w, len(pairs))
    first = pattern.matrix(w, 2.0, 0.0)
    first.sort_indices()
    first.eliminate_zeros()
    first.data[:] = 0.0
    second = pattern.matrix(w, 2.0, 0.0)
    W = np.zeros((len(x), len(x)))
    np.add.at(W, (g.a, g.b), g.w)
    W += W.T
    expected = 2.0 * (np.diag(W.sum(axis=1)) - W)  # coef (diag(n) - W), then the pinned unknown 0
    expected[0, :] = expected[:, 0] = 0.0
    expected[0, 0] = 1.0
    np.testing.assert_allclose(second.toarray(), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(second.toarray(), second.toarray().T, rtol=0, atol=0)
