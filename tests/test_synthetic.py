"""Synthetic scenes: layouts, wall rows, case dicts and sampled velocities."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mpsshear import analytic, synthetic
from mpsshear.case import load_case
from mpsshear.datamodel import DUMMY, FLUID, WALL, case_of


@pytest.mark.parametrize("wall_style,n_wall,n_dummy,first", [("mps", 32, 64, 1.0), ("sph", 96, 0, 0.5)])
def test_channel_rows(wall_style, n_wall, n_dummy, first):
    ds = synthetic.poiseuille_channel(20, wall_style=wall_style)
    kind = ds["kind"].values[0]
    y = ds["position"].values[0, :, 1]
    l0 = case_of(ds)["spacing"]
    assert (kind == WALL).sum() == n_wall and (kind == DUMMY).sum() == n_dummy
    assert y[kind == FLUID].min() == pytest.approx(first * l0)
    assert ds.attrs["wall_surface_offset_spacings"] == {"mps": 0.0, "sph": 0.5}[wall_style]
    load_case(case_of(ds))  # the case validates


def test_velocities_are_the_analytic_field():
    ds = synthetic.taylor_couette_annulus(15, omega=7.0, t=0.4)
    case = case_of(ds)
    fluid = ds["kind"].values[0] == FLUID
    pos = ds["position"].values[0]
    np.testing.assert_allclose(ds["velocity"].values[0][fluid], analytic.velocity(case, pos[fluid], 0.4))
    inner = (~fluid) & (np.hypot(pos[:, 0], pos[:, 1]) < 0.06)
    np.testing.assert_allclose(np.hypot(*ds["velocity"].values[0][inner].T), 7.0 * np.hypot(*pos[inner].T))


def test_rings_have_near_uniform_arc_spacing():
    ds = synthetic.taylor_couette_annulus(37.5)
    l0 = case_of(ds)["spacing"]
    pos = ds["position"].values[0][ds["kind"].values[0] == FLUID]
    d, _ = cKDTree(pos).query(pos, k=2)
    assert np.abs(d[:, 1] / l0 - 1).max() < 0.05  # (the outer wall sits half a spacing off: 37.5 rings)


@pytest.mark.parametrize("layout", ["jittered", "relaxed"])
def test_disordered_layouts_keep_particles_apart(layout):
    ds = synthetic.poiseuille_channel(20, layout=layout, jitter=0.25, seed=4)
    l0 = case_of(ds)["spacing"]
    pos = ds["position"].values[0][ds["kind"].values[0] == FLUID]
    box = np.array([16 * l0, 10.0])
    d, _ = cKDTree(np.mod(pos, box), boxsize=box).query(np.mod(pos, box), k=2)
    assert d[:, 1].min() > 0.3 * l0
    assert 0.0 < pos[:, 1].min() and pos[:, 1].max() < 0.2
    assert pos[:, 0].min() >= 0 and pos[:, 0].max() < 16 * l0
    ordered = synthetic.poiseuille_channel(20)
    assert abs(len(pos) - (ordered["kind"].values[0] == FLUID).sum()) == 0


def test_slip_shift_moves_the_no_slip_point():
    l0 = 0.2 / 20
    ds = synthetic.poiseuille_channel(20, slip_shift=0.3 * l0)
    fluid = ds["kind"].values[0] == FLUID
    pos = ds["position"].values[0][fluid]
    u = ds["velocity"].values[0][fluid, 0]
    a, nu, h = 0.5, 1.412 / 1260, 0.2 + 0.6 * l0
    np.testing.assert_allclose(u, a / (2 * nu) * (pos[:, 1] + 0.3 * l0) * (h - pos[:, 1] - 0.3 * l0), rtol=1e-12)
    assert case_of(ds)["reference"]["height"] == 0.2  # the case keeps the declared walls


def test_bad_layout_is_an_input_error():
    from mpsshear.errors import InputError

    with pytest.raises(InputError, match="layout 'hex' is unknown"):
        synthetic.poiseuille_channel(10, layout="hex")
    with pytest.raises(InputError, match="jitter"):
        synthetic.poiseuille_channel(10, jitter=0.7)
