"""Hard cases, each with its expected flag or bound."""

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import DUMMY, FLUID, WALL, case_of, snapshot_dataset
from mpsshear.estimators import noise
from mpsshear.estimators import status as st


def _bottom(res, ds):
    sel = res["body"].values[0] == "bottom"
    exact = analytic.wall_shear_rate(case_of(ds), "bottom", ds["time"].values[0])
    return res["shear_rate"].values[0][sel] / exact - 1, res["status"].values[0][sel], sel


def test_regular_lattice_at_radius_2_1_is_flagged_and_recovered():
    ds = synthetic.poiseuille_channel(20)
    l0 = case_of(ds)["spacing"]
    # the paper's fit at the kernel radius: singular, flagged and NaN (its number depends on units)
    err, status, _ = _bottom(mpsshear.wall_shear(ds, method="paper", radius=2.1 * l0), ds)
    assert (status == st.RANK_DEFICIENT).all() and np.isnan(err).all()
    # the default at the same radius: flagged failure without fallbacks (NaN, never an unflagged number)
    err, status, _ = _bottom(mpsshear.wall_shear(ds, radius=2.1 * l0, fallback=()), ds)
    assert (status == st.RANK_DEFICIENT).all() and np.isnan(err).all()
    # with the fallback chain: a larger radius, reported per particle, exact again
    res = mpsshear.wall_shear(ds, radius=2.1 * l0)
    err, status, sel = _bottom(res, ds)
    assert (status == st.FALLBACK_RADIUS).all() and np.abs(err).max() < 1e-8
    assert np.allclose(res["radius"].values[0][sel], 2.1 * 1.5 * l0)
    # or the no-slip-constrained fit
    err, status, _ = _bottom(mpsshear.wall_shear(ds, radius=2.1 * l0, fallback=("constrained",)), ds)
    assert (status == st.FALLBACK_CONSTRAINED).all() and np.abs(err).max() < 1e-8


def _sparse_scene(n_fluid_at):
    """A wall row (10 particles, periodic) with 0, 1, 2... fluid particles above chosen wall particles."""
    l0 = 0.01
    xs = (np.arange(10) + 0.5) * l0
    wall = np.column_stack([xs, np.zeros(10)])
    dummies = np.concatenate([np.column_stack([xs, np.full(10, -k * l0)]) for k in (1, 2)])
    fluid = []
    for i, count in n_fluid_at.items():
        for k in range(count):
            fluid.append([xs[i] + 0.1 * l0 * k, (1 + 0.4 * k) * l0])
    fluid = np.array(fluid).reshape(-1, 2)
    pos = np.concatenate([fluid, wall, dummies])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(10, WALL), np.full(20, DUMMY)])
    vel = np.zeros_like(pos)
    vel[: len(fluid), 0] = 100.0 * pos[: len(fluid), 1]
    case = {"fluid": {"density": 1000.0, "viscosity": 1e-3}, "spacing": l0, "periodic": {"x": [0.0, 0.1]},
            "walls": [{"name": "bottom", "surface": {"plane": {"point": [0, 0], "normal": [0, 1]}}, "motion": None}]}
    return snapshot_dataset(pos, vel, kind, 0.0, case=case)


def test_zero_one_two_fluid_neighbours():
    ds = _sparse_scene({2: 1, 7: 2})
    radius = 0.015  # 1.5 spacings: each wall particle sees at most the fluid above it and its neighbours'
    res = mpsshear.wall_shear(ds, fallback=(), radius=radius)
    status = res["status"].values[0]
    count = res["n_neighbors"].values[0]
    rate = res["shear_rate"].values[0]
    assert set(count.tolist()) <= {0, 1, 2}
    assert (status[count == 0] == st.NO_FLUID).all()
    assert (status[(count == 1) | (count == 2)] == st.TOO_FEW).all()
    assert np.isnan(rate).all()
    # the default chain: no larger radius finds more fluid; the two-parameter no-slip fit takes the
    # particles with two neighbours (flagged), the others stay failed and NaN
    res = mpsshear.wall_shear(ds, radius=radius)
    status = res["status"].values[0]
    count = res["n_neighbors"].values[0]
    rate = res["shear_rate"].values[0]
    assert st.FALLBACK_CONSTRAINED in status and set(status.tolist()) <= {st.FALLBACK_CONSTRAINED, st.TOO_FEW, st.NO_FLUID}
    assert (count[status == st.FALLBACK_CONSTRAINED] >= 2).all()
    np.testing.assert_allclose(rate[status == st.FALLBACK_CONSTRAINED], 100.0, rtol=1e-10)
    assert np.isnan(rate[status >= st.TOO_FEW]).all()
    # the one-parameter linear baseline works from a single neighbour: u = 100 y exactly
    res = mpsshear.wall_shear(ds, method="linear", fallback=(), radius=radius)
    ok = res["status"].values[0] == st.OK
    assert ok.sum() >= 2
    np.testing.assert_allclose(res["shear_rate"].values[0][ok], 100.0, rtol=1e-12)


def _corner_scene(declare):
    """Fluid in the quadrant x, y > 0 over walls along y = 0 and x = 0 (MPS rows), u = (g y, 0)."""
    l0, n = 0.01, 20
    g = np.arange(1, n) * l0
    fx, fy = np.meshgrid(g, g)
    fluid = np.column_stack([fx.ravel(), fy.ravel()])
    xs = np.arange(-2, n) * l0
    bottom = np.concatenate([np.column_stack([xs, np.full(len(xs), -k * l0)]) for k in range(3)])
    ys = np.arange(1, n) * l0
    left = np.concatenate([np.column_stack([np.full(len(ys), -k * l0), ys]) for k in range(3)])
    pos = np.concatenate([fluid, bottom, left])
    kb = np.repeat([WALL, DUMMY, DUMMY], len(xs))
    kl = np.repeat([WALL, DUMMY, DUMMY], len(ys))
    kind = np.concatenate([np.full(len(fluid), FLUID), kb, kl])
    vel = np.zeros_like(pos)
    vel[: len(fluid), 0] = 5.0 * fluid[:, 1]
    walls = [{"name": "bottom", "surface": {"plane": {"point": [0, 0], "normal": [0, 1]}}, "motion": None},
             {"name": "left", "surface": {"plane": {"point": [0, 0], "normal": [1, 0]}}, "motion": None}]
    if not declare:  # one connected wall without a surface: normals from PCA
        walls = [{"name": "box", "surface": None, "motion": None}]
    case = {"fluid": {"density": 1000.0, "viscosity": 1e-3}, "spacing": l0, "periodic": {}, "walls": walls}
    return snapshot_dataset(pos, vel, kind, 0.0, case=case), l0


def test_corner_where_two_walls_meet(monkeypatch):
    ds, l0 = _corner_scene(declare=True)
    res = mpsshear.wall_shear(ds)
    body = res["body"].values[0]
    pos = res["position"].values[0]
    rate = res["shear_rate"].values[0]
    inner = (body == "bottom") & (pos[:, 0] > 0.5 * l0) & (pos[:, 0] < 15 * l0)
    np.testing.assert_allclose(rate[inner], 5.0, rtol=1e-8)  # bottom: du/dy
    left = (body == "left") & (pos[:, 1] < 15 * l0)
    np.testing.assert_allclose(rate[left], 0.0, atol=1e-8 * 5)  # left wall: t.(G).n = -dv/dx = 0
    # estimated normals: the particles at the corner are flagged poor_normal, the rest are fine; the
    # corner's fits (a tilted normal, the other wall's flow) also leave residuals against the slope,
    # so the more serious noise_dominated shows there, poor_normal without it
    ds, l0 = _corner_scene(declare=False)
    res = mpsshear.wall_shear(ds)
    status = res["status"].values[0]
    pos = res["position"].values[0]
    near_corner = np.linalg.norm(pos, axis=1) < 1.5 * l0
    assert near_corner.any() and np.isin(status[near_corner], [st.POOR_NORMAL, st.NOISE_DOMINATED]).all()
    with monkeypatch.context() as m:
        m.setattr(noise, "THRESHOLD", np.inf)
        plain = mpsshear.wall_shear(ds)["status"].values[0]
    assert (plain[near_corner] == st.POOR_NORMAL).any()
    far = (res["body"].values[0] == "box") & (pos[:, 1] < 0.5 * l0) & (pos[:, 0] > 8 * l0) & (pos[:, 0] < 15 * l0)
    assert far.sum() >= 6
    assert (status[far] == st.OK).all()  # the default's balance: no body force given; quadratic, said once per wall
    np.testing.assert_allclose(res["shear_rate"].values[0][far], 5.0, rtol=1e-8)


def test_fluid_behind_the_wall_surface():
    ds = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2)
    pos = ds["position"].values.copy()
    kind = ds["kind"].values[0]
    l0 = case_of(ds)["spacing"]
    low = np.flatnonzero((kind == FLUID) & (pos[0, :, 1] < 1.3 * l0))[:3]
    pos[0, low, 1] = -0.3 * l0  # pushed through the wall
    ds = ds.copy()
    ds["position"].values[:] = pos
    ds["velocity"].values[0, low] = analytic.velocity(case_of(ds), pos[0, low], np.inf)
    err, status, _ = _bottom(mpsshear.wall_shear(ds), ds)
    assert (status == st.BEHIND_WALL).sum() >= 3
    assert np.abs(err).max() < 1e-8  # the field extends smoothly: they still fit


def test_nan_velocities_in_some_neighbours_are_dropped():
    ds = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2)
    clean = mpsshear.wall_shear(ds)
    rng = np.random.default_rng(0)
    kind = ds["kind"].values[0]
    fluid = np.flatnonzero(kind == FLUID)
    ds = ds.copy(deep=True)
    ds["velocity"].values[0, rng.choice(fluid, len(fluid) // 10, replace=False)] = np.nan
    wall_i = np.flatnonzero(kind == WALL)[0]
    ds["velocity"].values[0, wall_i] = np.nan
    res = mpsshear.wall_shear(ds)
    err, status, sel = _bottom(res, ds)
    bad = res["particle"].values[0] == wall_i
    assert (res["status"].values[0][bad] == st.BAD_INPUT).all() and np.isnan(res["shear_rate"].values[0][bad]).all()
    good = status < st.TOO_FEW
    assert good.sum() >= sel.sum() - 2 and np.abs(err[good]).max() < 1e-8
    assert (res["n_neighbors"].values <= clean["n_neighbors"].values).all()
    assert res["n_neighbors"].values.sum() < clean["n_neighbors"].values.sum()


@pytest.mark.parametrize("noise", [0.01, 0.05])
def test_velocity_noise_error_agrees_with_std_error(noise):
    ds = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2, strip_length=40.0 * 0.2)  # 800 per wall
    vel = ds["velocity"].values
    scale = np.abs(vel).max()
    rng = np.random.default_rng(11)
    fluid = ds["kind"].values[0] == FLUID
    vel[0, fluid] += noise * scale * rng.standard_normal((fluid.sum(), 2))
    res = mpsshear.wall_shear(ds)
    exact = analytic.wall_shear_rate(case_of(ds), "bottom", np.inf)
    sel = res["body"].values[0] == "bottom"
    err = res["shear_rate"].values[0][sel] - exact
    se = res["std_error"].values[0][sel]
    z = err / se
    rms_z = np.sqrt(np.mean(z**2))
    print(f"noise {noise}: rms error {np.sqrt(np.mean(err**2)) / exact:.3e} rel., mean std_error "
          f"{np.mean(se) / exact:.3e} rel., rms z {rms_z:.2f}")
    assert 0.8 < rms_z < 1.25
    assert abs(np.sqrt(np.mean(err**2)) / np.sqrt(np.mean(se**2)) - 1) < 0.25


def test_free_surface_near_the_wall():
    """Two fluid rows above the wall, nothing beyond: a half-empty neighbourhood."""
    ds = synthetic.stokes_first_plate(2.5, height=0.0125, t=1.0)  # spacing 5 mm
    res = mpsshear.wall_shear(ds)
    status = res["status"].values[0]
    assert (status == st.FALLBACK_CONSTRAINED).all()  # two distinct d: the free fit is singular everywhere
    err = res["shear_rate"].values[0] / analytic.wall_shear_rate(case_of(ds), "plate", 1.0) - 1
    assert np.abs(err).max() < 0.01
    # three rows: the free fit works again, unflagged
    ds = synthetic.stokes_first_plate(3.5, height=0.0175, t=1.0)
    res = mpsshear.wall_shear(ds)
    assert (res["status"].values[0] == st.OK).all()
    err = res["shear_rate"].values[0] / analytic.wall_shear_rate(case_of(ds), "plate", 1.0) - 1
    assert np.abs(err).max() < 0.03


def test_sph_walls_with_mirrored_ghost_velocities_and_no_box():
    """Judge-like data: three SPH wall rows carrying mirrored (non-rigid) velocities, no declared surface,
    motion, box or spacing, stresses near 1e-6 Pa, the no-slip point shifted by 0.15 spacings."""
    fluid = {"density": 1000.0, "viscosity": 1e-3}
    l0 = 0.2 / 30
    ds = synthetic.poiseuille_channel(30, accel=1e-8, wall_style="sph", layout="relaxed", declare_surfaces=False,
                                      fluid=fluid, slip_shift=0.15 * l0)
    case = case_of(ds)
    pos = ds["position"].values[0]
    wall = ds["kind"].values[0] == WALL
    y = pos[wall, 1]
    mirrored = np.column_stack([pos[wall, 0], np.where(y < 0.1, -y, 0.4 - y)])
    ds["velocity"].values[0, wall, 0] = -analytic.velocity(case, mirrored, np.inf)[:, 0]
    # the spacing is given: found from this relaxed fluid (median nearest neighbour, neighbors.fluid_spacing)
    # it is 0.937 l0, which moves the SPH surface (half a spacing beyond the rows) by 0.03 l0: 0.2 % here
    bare = dict(case, periodic={}, spacing=l0)
    res = mpsshear.wall_shear(ds, case=bare)
    for name in ("bottom", "top"):
        sel = res["body"].values[0] == name
        tau = analytic.wall_shear_stress(case, name, np.inf)
        assert abs(tau) < 2e-6
        np.testing.assert_allclose(res["wall_shear_stress"].values[0][sel], tau, rtol=1e-8)
        # strip ends: PCA; elsewhere quadratic's number (no periodic box: the balance is unknown, said once per
        # wall, the points ok)
        assert set(res["status"].values[0][sel].tolist()) <= {st.OK, st.POOR_NORMAL}
