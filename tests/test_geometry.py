"""Wall geometry: signed distances, estimated normals, facing rows, surface elements, rigid motion."""

import numpy as np
import pytest

from mpsshear import geometry
from mpsshear.neighbors import make_box


def test_cylinder_distance_and_normals_are_exact():
    surf = geometry.parse_surface({"cylinder": {"center": [1.0, 2.0], "radius": 0.5}}, 2)
    rng = np.random.default_rng(0)
    theta = rng.uniform(0, 2 * np.pi, 100)
    r = rng.uniform(0.6, 1.0, 100)
    x = np.column_stack([1 + r * np.cos(theta), 2 + r * np.sin(theta)])
    surf["side"] = geometry.cylinder_side(surf, x, 1.0)
    assert surf["side"] == 1.0
    d, n = geometry.signed_distance(surf, x)
    np.testing.assert_allclose(d, r - 0.5, atol=1e-14)
    np.testing.assert_allclose(n, np.column_stack([np.cos(theta), np.sin(theta)]), atol=1e-14)
    t = geometry.tangent_basis(n)[:, 0]
    np.testing.assert_allclose(t, np.column_stack([n[:, 1], -n[:, 0]]))


def test_3d_cylinder_with_tilted_axis():
    axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    surf = geometry.parse_surface({"cylinder": {"center": [0, 0, 0], "radius": 1.0, "axis": axis.tolist()}}, 3)
    surf["side"] = -1.0  # fluid inside
    x = np.array([[0.3, 0.3, 0.5], [2.0, 2.0, -0.2]])
    d, n = geometry.signed_distance(surf, x)
    np.testing.assert_allclose(d, [0.5, 0.8])
    np.testing.assert_allclose(n, [[0, 0, -1], [0, 0, 1]], atol=1e-14)
    basis = geometry.tangent_basis(n, surf)
    np.testing.assert_allclose(np.einsum("mkd,md->mk", basis, n), 0, atol=1e-14)
    np.testing.assert_allclose(np.abs(basis[:, 1] @ axis), 1, atol=1e-14)


def test_pca_normals_on_a_flat_wall_and_a_corner():
    s = 0.01
    xs = np.arange(-20, 21) * s
    wall = np.column_stack([xs, np.zeros_like(xs)])
    corner = np.concatenate([wall[xs <= 0], np.column_stack([np.zeros(20), np.arange(1, 21) * s])])
    fluid = np.stack(np.meshgrid(np.arange(-20, 21) * s, np.arange(1, 10) * s), -1).reshape(-1, 2)
    n, quality, oriented = geometry.estimate_normals(wall, fluid, 3.5 * s)
    np.testing.assert_allclose(n, np.tile([0.0, 1.0], (len(wall), 1)), atol=1e-12)
    assert quality.max() < 1e-12 and oriented.all()
    fluid_c = fluid[fluid[:, 0] > 0]
    n, quality, _ = geometry.estimate_normals(corner, fluid_c, 3.5 * s)
    at_corner = np.linalg.norm(corner, axis=1) < 1e-12
    assert quality[at_corner][0] > 0.15  # flagged as poor (estimators.scene.POOR_NORMAL_QUALITY)
    far = corner[:, 0] < -5 * s
    np.testing.assert_allclose(n[far], np.tile([0.0, 1.0], (far.sum(), 1)), atol=1e-12)


def test_facing_rows_and_elements():
    s = 0.01
    xs = (np.arange(10) + 0.5) * s
    rows = [np.column_stack([xs, np.full(10, -k * s)]) for k in range(3)]
    solid = np.concatenate(rows)
    normal = np.tile([0.0, 1.0], (len(solid), 1))
    box = make_box({"x": [0.0, 0.1]}, 2)
    facing = geometry.facing_mask(solid, normal, solid, s, box=box)
    np.testing.assert_array_equal(facing, np.arange(30) < 10)
    t = geometry.tangent_basis(normal[:10])
    np.testing.assert_allclose(geometry.surface_elements(rows[0], t, np.zeros(10, int), s, box=box), s)
    # without periodicity the two ends stand for their one neighbour's distance
    el = geometry.surface_elements(rows[0], t, np.zeros(10, int), s)
    np.testing.assert_allclose(el, s)


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_motion_fit_recovers_translation_and_rotation(dim):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, dim))
    if dim == 2:
        motion = {"velocity": np.array([0.3, -0.1]), "angular_velocity": 2.5, "center": np.array([0.2, 0.1])}
    else:
        motion = {"velocity": np.array([0.3, -0.1, 0.2]), "angular_velocity": np.array([1.0, -2.0, 0.5]),
                  "center": np.array([0.2, 0.1, -0.3])}
    v = geometry.rigid_velocity(motion, x)
    fit = geometry.fit_rigid_motion(x, v)
    np.testing.assert_allclose(geometry.rigid_velocity(fit, x), v, atol=1e-12)
    np.testing.assert_allclose(fit["angular_velocity"], motion["angular_velocity"], atol=1e-12)
    assert fit["residual"] < 1e-12
    grad = geometry.rigid_gradient(motion, dim)
    np.testing.assert_allclose(grad @ (x[1] - x[0]), v[1] - v[0], atol=1e-12)


def test_refined_normals_from_the_facing_row_of_multirow_walls():
    """Four SPH rows (2D) and four layers (3D) with open ends: the facing row alone gives exact normals
    and quality 0 at the ends too, where the PCA over all rows tilts and scores poorly."""
    s = 0.01
    xs = (np.arange(12) + 0.5) * s
    solid = np.column_stack([np.repeat(xs, 4), np.tile(-(np.arange(4) + 0.5) * s, 12)])
    fluid = np.column_stack([np.repeat(xs, 5), np.tile((np.arange(5) + 0.5) * s, 12)])
    rough, rough_q, _ = geometry.estimate_normals(solid, fluid, 4.8 * s, orient_radius=12 * s)
    assert rough_q.max() > 0.15 and np.abs(rough[:, 0]).max() > np.sin(np.radians(5))  # the old shortfall
    facing = geometry.facing_mask(solid, rough, solid, s)
    assert facing.sum() == 12 and np.allclose(solid[facing, 1], -0.5 * s)
    n, q = geometry.refine_normals(solid[facing], rough[facing], 3.5 * s)
    np.testing.assert_allclose(n, np.tile([0.0, 1.0], (12, 1)), atol=1e-12)
    assert q.max() < 1e-12
    g = (np.arange(8) + 0.5) * s
    gx, gy = np.meshgrid(g, g)
    top = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, -0.5 * s)])
    n3, q3 = geometry.refine_normals(top, np.tile([0.3, -0.2, 0.9], (len(top), 1)), 3.5 * s)
    np.testing.assert_allclose(n3, np.tile([0.0, 0.0, 1.0], (len(top), 1)), atol=1e-12)
    assert q3.max() < 1e-12


def test_refined_normals_flag_corners_and_keep_the_faces_of_a_thin_plate_apart():
    s = 0.01
    arm = np.arange(1, 15) * s
    corner = np.concatenate([[[0.0, 0.0]], np.column_stack([arm, 0 * arm]), np.column_stack([0 * arm, arm])])
    rough = geometry._unit(np.where(corner[:, :1] > corner[:, 1:], [0.0, 1.0], [1.0, 0.0]) + 1e-3)
    _, q = geometry.refine_normals(corner, rough, 3.5 * s)
    dist = np.linalg.norm(corner, axis=1)
    assert (q[dist < 2.5 * s] > 0.15).all()  # within reach of the other arm: poor_normal
    assert (q[dist > 4 * s] < 1e-12).all()  # beyond it: a clean straight row
    # a plate one spacing thick, fluid on both sides: each face keeps its own normal
    xs = np.arange(20) * s
    plate = np.concatenate([np.column_stack([xs, 0 * xs]), np.column_stack([xs, 0 * xs + s])])
    rough = np.concatenate([np.tile([0.1, -1.0], (20, 1)), np.tile([-0.1, 1.0], (20, 1))])
    n, q = geometry.refine_normals(plate, rough, 3.5 * s)
    np.testing.assert_allclose(n, np.concatenate([np.tile([0.0, -1.0], (20, 1)), np.tile([0.0, 1.0], (20, 1))]),
                               atol=1e-12)
    assert q.max() < 1e-12


def test_curvature_of_a_jittered_straight_row_is_not_significant_but_a_circle_is():
    s = 0.01
    rng = np.random.default_rng(4)
    xs = np.arange(40) * s
    row = np.column_stack([xs, rng.uniform(-0.1, 0.1, 40) * s])
    normal = np.tile([0.0, 1.0], (40, 1))
    tangents = geometry.tangent_basis(normal)
    body = np.zeros(40, dtype=np.intp)
    raw = geometry.local_curvature(row, normal, tangents, body, 3.1 * s)
    assert (np.abs(raw) > 0.5).mean() > 0.5  # the through-the-point fit reads the jitter as curvature
    kept = geometry.local_curvature(row, normal, tangents, body, 3.1 * s, min_t=4.0)
    assert (kept == 0).mean() > 0.9
    radius = 15 * s
    angle = np.arange(0, 2 * np.pi, s / radius)
    ring = radius * np.column_stack([np.cos(angle), np.sin(angle)])
    n_ring = ring / radius  # fluid outside: convex, c = 1/R
    curv = geometry.local_curvature(ring, n_ring, geometry.tangent_basis(n_ring), np.zeros(len(ring), np.intp),
                                    3.1 * s, min_t=4.0)
    np.testing.assert_allclose(curv, 1.0 / radius, rtol=1e-10)
