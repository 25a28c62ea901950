"""Remeshing (reference_solver/remesh.py, ``--param remesh=N``): the velocity transfer to the
initial layout and what the solver keeps across a remesh (issue 12)."""

import numpy as np
import pytest

from reference_solver.neighbors import Box, nearest
from reference_solver.remesh import remeshed_velocity
from reference_solver.run import split_params
from reference_solver.scenes import BUILDERS
from reference_solver.solver import Simulation

EPS = np.finfo(float).eps


def ring(radius, count, phase):
    theta = 2 * np.pi * (np.arange(count) + phase) / count
    return radius * np.c_[np.cos(theta), np.sin(theta)]


def rotation_field(x, omega):
    """Rigid rotation: u = omega (-y, x) [m/s], gradient [[0, -omega], [omega, 0]] [1/s]."""
    u = omega * np.c_[-x[:, 1], x[:, 0]]
    grad = np.broadcast_to(np.array([[0.0, -omega], [omega, 0.0]]), (len(x), 2, 2))
    return u, grad


def test_nodes_on_the_particles_take_their_velocities_exactly():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, (200, 2))
    u = rng.normal(size=(200, 2))
    grad = rng.normal(size=(200, 2, 2))
    for transfer in ("gradient", "streamwise", "none"):
        assert np.array_equal(remeshed_velocity(x, x, u, grad, Box.make(2), transfer=transfer), u)


def test_rotated_ring_transfer_orders():
    """A ring of 100 nodes, its particles rotated by 0.3 of a spacing: the full gradient transfer is
    exact for the (linear) rotation, the streamwise one misses only the chord's radial part
    (second order, omega |dr|^2 / (2 r)), the zeroth-order one the whole turn (omega |dr|)."""
    r, n, omega = 0.05, 100, 50.0
    nodes = ring(r, n, 0.0)
    x = ring(r, n, 0.3)
    u, grad = rotation_field(x, omega)
    exact, _ = rotation_field(nodes, omega)
    step = 2 * r * np.sin(np.pi * 0.3 / n)  # chord from particle to its node
    errors = {t: np.linalg.norm(remeshed_velocity(nodes, x, u, grad, Box.make(2), transfer=t) - exact, axis=1).max()
              for t in ("gradient", "streamwise", "none")}
    assert errors["gradient"] <= 16 * EPS * omega * r
    assert errors["streamwise"] <= 1.01 * omega * step**2 / (2 * r)
    assert errors["none"] == pytest.approx(omega * step, rel=1e-9)


def test_sliding_rows_keep_every_velocity_across_a_periodic_seam():
    """Rows of a periodic strip slid by up to half a spacing (some across the seam): each node takes
    its own row's particle, so a shear flow u = (f(y), 0) is transferred exactly and each row's
    momentum is kept."""
    l0, ncol, nrow = 0.01, 7, 6
    box = Box.make(2, {0: (0.0, ncol * l0)})
    ix, iy = np.meshgrid(np.arange(ncol), np.arange(1, nrow + 1))
    nodes = np.c_[ix.ravel() * l0, iy.ravel() * l0]
    slide = np.linspace(-0.45, 0.45, nrow)[iy.ravel() - 1] * l0
    x = box.wrap(nodes + np.c_[slide, np.zeros(len(nodes))])
    f = 3.0 * nodes[:, 1] * (0.07 - nodes[:, 1]) / 0.07**2
    u = np.c_[f, np.zeros(len(f))]
    grad = np.zeros((len(f), 2, 2))
    grad[:, 0, 1] = 3.0 * (0.07 - 2 * nodes[:, 1]) / 0.07**2
    j = nearest(x, nodes, box)
    assert np.array_equal(np.sort(j), np.arange(len(nodes)))  # one particle per node
    for transfer in ("gradient", "streamwise", "none"):
        out = remeshed_velocity(nodes, x, u, grad, box, transfer=transfer)
        assert np.abs(out - u).max() <= 4 * EPS * np.abs(u).max()


def test_nearest_takes_the_periodic_image():
    box = Box.make(2, {0: (0.0, 1.0)})
    points = np.array([[0.02, 0.5], [0.6, 0.5]])
    assert list(nearest(points, np.array([[0.97, 0.5], [0.5, 0.5]]), box)) == [0, 1]
    assert list(nearest(points, np.array([[0.97, 0.5]]), Box.make(2))) == [1]  # not periodic: no image


@pytest.mark.parametrize("transfer", ["streamwise", "none"])
def test_a_remesh_in_the_channel_restores_the_layout_and_keeps_the_momentum(transfer):
    scene_p, scheme = split_params("poiseuille", {"accel": 5.0, "remesh_transfer": transfer})
    sim = Simulation(BUILDERS["poiseuille"](20, scene_p, scheme["re_factor"]), scheme)
    n_init = sim.number_density.copy()
    for _ in range(150):  # t ~ 0.2 s: the rows have slid by up to 0.6 spacings relative to each other
        sim.step(sim.time_step())
    F = sim.fluid
    momentum = sim.vel[F, 0].sum()
    sim.remesh()
    assert np.array_equal(sim.pos[F], sim.scene.pos[F])
    np.testing.assert_allclose(sim.number_density, n_init, rtol=0, atol=64 * EPS * n_init.max())
    # the flow is uniform along x, so the transfer moves each row's velocities to its own nodes
    assert sim.vel[F, 0].sum() == pytest.approx(momentum, rel=1e-4)
    assert sim.check() is None


def test_remesh_on_disorder_by_default_off_in_the_paper_scheme():
    default, paper = split_params("poiseuille", {})[1], split_params("poiseuille", {"scheme": "paper"})[1]
    assert (default["remesh"], default["remesh_disorder"]) == (0, 0.004)
    assert (paper["remesh"], paper["remesh_disorder"]) == (0, 0.0)
    assert split_params("poiseuille", {"remesh": "25"})[1]["remesh"] == 25


@pytest.mark.parametrize("options, remeshes", [({"remesh": 5, "remesh_disorder": 0.0}, 2),
                                               ({"remesh": 0, "remesh_disorder": 1e-12}, 10),
                                               ({"remesh": 0, "remesh_disorder": 0.0}, 0)])
def test_remesh_triggers(options, remeshes):
    """Every ``remesh`` steps, or after any step whose disorder std(n/n0) exceeds ``remesh_disorder``."""
    scene_p, scheme = split_params("poiseuille", {"accel": 5.0, **options})
    sim = Simulation(BUILDERS["poiseuille"](20, scene_p, scheme["re_factor"]), scheme)
    for _ in range(10):
        sim.step(sim.time_step())
    assert sim.remeshes == remeshes
    on_nodes = np.array_equal(sim.pos[sim.fluid], sim.scene.pos[sim.fluid])
    assert on_nodes == (remeshes > 0)
