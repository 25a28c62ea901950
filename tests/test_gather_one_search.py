"""Issue 18, speed outside the fits: one neighbour search per scene, its subsets for every fit, per-sample
frames formed column by column, and the coincident-particle search restricted to the particles a wall
result reads. Each against an independent slow path kept here:

- the default method with one search per scene against the same method with a fresh search per fit (the
  code path before): the same per-point numbers to round-off of the sums' order, on a sphere (declared and
  undeclared, osculating spheres) and a 2D cylinder (declared and undeclared, osculating circles);
- the samples of a declared 2D cylinder and a declared sphere, served as subsets of a wider search, against
  a plain cKDTree ball query and the exact distance and foot frame of each sample written out per pair;
- a coincident pair far from every wall is not read, one near a wall is refused as before.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mpsshear import particle_checks, synthetic_bodies
from mpsshear.datamodel import FLUID, WALL, case_of
from mpsshear.errors import EstimatorError
from mpsshear.estimators import compatible, profile, scene_flags, wall_pressure, wall_shear
from mpsshear.estimators import gather as gather_mod
from mpsshear.estimators.scene import build_scene
from mpsshear.neighbors import make_box

EPS = np.finfo(float).eps
A = synthetic_bodies.RADIUS  # [m] the bodies' radius


def _fresh_gather(scene, radius, walls=None, *, centre="surface", tangential=True):
    """The path before: every request searched afresh at its own radius (no shared search)."""
    walls = np.arange(scene.n_walls) if walls is None else np.asarray(walls)
    ok = ~scene.bad[walls]
    r = np.asarray(radius, dtype=float)
    r = r[ok] if r.ndim else r
    if r.ndim and len(r) and bool(np.all(r == r[0])):
        r = r[0]
    return gather_mod._gather(scene, r, walls[ok], centre, tangential)


def _quiet(ds, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return wall_shear(ds, **kw)


def _scene(name):
    """Small bodies with fluid a few stencils deep: a/l0 = 8 (2D), 5 (3D)."""
    declared = name.endswith(" declared")
    if name.startswith("cylinder"):
        return synthetic_bodies.cylinder_in_strain(8, margin=10 * A / 8, declare_surface=declared)
    return synthetic_bodies.sphere_in_stream(5, margin=8 * A / 5, declare_surface=declared)


@pytest.mark.parametrize("name", ["cylinder declared", "cylinder undeclared", "sphere declared", "sphere undeclared"])
def test_one_search_gives_the_numbers_of_a_search_per_fit(name, monkeypatch):
    ds = _scene(name)
    shared = _quiet(ds)
    for module in (profile, compatible, wall_pressure, scene_flags):
        if hasattr(module, "gather"):  # (compatible's pressure fit is wall_pressure's since h/fits)
            monkeypatch.setattr(module, "gather", _fresh_gather)
    fresh = _quiet(ds)
    np.testing.assert_array_equal(shared["status"].values, fresh["status"].values)
    np.testing.assert_array_equal(shared["pressure_status"].values, fresh["pressure_status"].values)
    np.testing.assert_array_equal(shared["n_neighbors"].values, fresh["n_neighbors"].values)
    # the same samples summed in another order: a relative perturbation of n eps in each normal matrix
    # (n the samples of the fit), which the fit's conditioning amplifies at most cond^2 times (normal
    # equations); against the largest value on the wall
    n = shared["n_neighbors"].values[0].astype(float)
    cond = shared["condition"].values[0]
    for var in ("wall_shear_stress", "wall_pressure"):
        a, b = shared[var].values[0], fresh[var].values[0]
        assert np.array_equal(np.isfinite(a), np.isfinite(b)), var
        scale = np.nanmax(np.abs(a))
        diff = np.abs(a - b) if a.ndim == 1 else np.linalg.norm(a - b, axis=-1)
        bound = 4 * n * EPS * np.maximum(cond, 1.0) ** 2 * scale
        good = np.isfinite(diff)
        assert np.all(diff[good] <= bound[good]), (var, float(np.max(diff[good] / bound[good])))
        # (h/fits: on 2D bodies the shear also carries the round-off of the pressure fit, whose gradient the balance
        # imposes and whose condition, ~100 for the 2D cubic, is not in `condition`: 1.0e-11 measured on the
        # declared cylinder, within cond_p^2 eps)
        assert np.nanmax(diff) <= 1e-10 * scale, var


def _declared_scene(ds, search):
    case = case_of(ds)
    pos, vel, kind = (ds[v].values[0] for v in ("position", "velocity", "kind"))
    scene = build_scene(pos, vel, kind, case, spacing=case["spacing"], box=make_box(None, ds.sizes["axis"]),
                        search_radius=search, wall_offset=0.0)
    return scene, case


@pytest.mark.parametrize("dim", [2, 3])
def test_subsets_of_one_search_are_the_exact_samples(dim):
    """Declared cylinder (2D) and sphere (3D): each sample's true distance to the surface and its velocity
    along the frame at its own foot, written out pair by pair, for requests served from one wider search."""
    ds = synthetic_bodies.cylinder_in_strain(8, margin=7 * A / 8) if dim == 2 else \
        synthetic_bodies.sphere_in_stream(5, margin=7 * A / 5)
    l0 = case_of(ds)["spacing"]
    scene, case = _declared_scene(ds, 6 * l0)
    surface = case["walls"][0]["surface"]
    centre = np.asarray((surface.get("cylinder") or surface.get("sphere"))["center"], float)[:dim]
    a = float((surface.get("cylinder") or surface.get("sphere"))["radius"])
    scene.gather_reach = 5.4 * l0
    tree = cKDTree(scene.fluid_position)
    walls = np.flatnonzero(~scene.bad)
    for radius in (5.4 * l0, 3.6 * l0, 2.5 * l0):
        got = gather_mod.gather(scene, radius, walls, tangential=True)
        want = tree.query_ball_point(scene.point[walls], radius)
        w_ref = np.repeat(walls, [len(x) for x in want])
        f_ref = np.concatenate([np.asarray(x, dtype=np.intp) for x in want])
        # the same pairs, each once
        order, ref = np.lexsort((got.fluid, got.wall)), np.lexsort((f_ref, w_ref))
        np.testing.assert_array_equal(got.wall[order], w_ref[ref])
        np.testing.assert_array_equal(got.fluid[order], f_ref[ref])
        w, f = got.wall[order], got.fluid[order]
        x = scene.fluid_position[f]
        rel = x - centre
        r = np.linalg.norm(rel, axis=1)
        n = rel / r[:, None]  # the fluid is outside: the foot normal points out
        np.testing.assert_allclose(got.d[order], r - a, rtol=0, atol=16 * EPS * a)
        v = scene.fluid_velocity[f]  # (the body is at rest)
        if dim == 2:
            t = np.stack([n[:, 1], -n[:, 0]], axis=1)[:, None, :]
            np.testing.assert_allclose(got.rho[order], r, rtol=0, atol=16 * EPS * a)
        else:  # the wall point's first tangent made tangent at the foot, then n x t1
            t1 = scene.tangents[w, 0] - np.sum(scene.tangents[w, 0] * n, axis=1)[:, None] * n
            t1 /= np.linalg.norm(t1, axis=1)[:, None]
            t = np.stack([t1, np.cross(n, t1)], axis=1)
        u_ref = np.einsum("pkd,pd->pk", t, v)
        np.testing.assert_allclose(got.u[order], u_ref, rtol=0, atol=16 * EPS * np.abs(v).max())
        s_ref = np.einsum("pkd,pd->pk", scene.tangents[w], x - scene.point[w])
        np.testing.assert_allclose(got.s[order], s_ref, rtol=0, atol=16 * EPS * radius)
    # no wall asked for: no samples, the shapes of the kept search's (served without a pass over its pairs)
    none = gather_mod.gather(scene, np.zeros(0), walls[:0], tangential=False)
    assert none.s is None and none.u.shape == (0, dim - 1) and none.displacement.shape == (0, dim)
    assert len(none.wall) == len(none.fluid) == len(none.d) == len(none.distance) == len(none.rho) == 0
    assert none.wall.dtype == got.wall.dtype and none.fluid.dtype == got.fluid.dtype
    assert scene.samples_cache["surface"][1] == 5.4 * l0  # one search, at the reach
    # a caller that replaces the fluid velocities gets samples of the new ones, not the kept search's
    kept = scene.samples_cache["surface"][2]
    scene.fluid_velocity = 2.0 * scene.fluid_velocity
    again = gather_mod.gather(scene, 3.6 * l0, walls, tangential=True)
    assert scene.samples_cache["surface"][2] is not kept
    order = np.lexsort((again.fluid, again.wall))
    fresh = gather_mod._gather(scene, 3.6 * l0, walls, "surface", True)
    np.testing.assert_array_equal(again.u[order], fresh.u[np.lexsort((fresh.fluid, fresh.wall))])


def _channel_arrays():
    from mpsshear import synthetic

    ds = synthetic.poiseuille_channel(20)
    return ds, ds["position"].values[0].copy(), ds["velocity"].values[0].copy(), ds["kind"].values[0].copy()


def test_coincident_search_reads_the_particles_near_walls():
    ds, pos, vel, kind = _channel_arrays()
    case = case_of(ds)
    l0 = case["spacing"]
    box = make_box(case["periodic"], 2)
    fluid = np.flatnonzero(kind == FLUID)
    y = pos[fluid, 1]
    middle = fluid[np.argmin(np.abs(y - 0.5 * (y.min() + y.max())))]  # 10 spacings from both walls
    near = fluid[np.argmin(y)]  # the first fluid row
    for i, refused_within in ((middle, False), (near, True)):
        bad_pos = np.concatenate([pos, pos[[i]]])
        bad_vel = np.concatenate([vel, vel[[i]] + [0.01, 0.0]])
        bad_kind = np.concatenate([kind, kind[[i]]])
        with pytest.raises(EstimatorError, match=r"1 pairs of particles lie at one position"):
            particle_checks.screen(bad_pos, bad_vel, bad_kind, case, spacing=l0, box=box)  # every particle
        if refused_within:
            with pytest.raises(EstimatorError, match=r"1 pairs of particles lie at one position"):
                particle_checks.screen(bad_pos, bad_vel, bad_kind, case, spacing=l0, box=box, reach=3 * l0)
        else:
            out, coarse = particle_checks.screen(bad_pos, bad_vel, bad_kind, case, spacing=l0, box=box, reach=3 * l0)
            assert out is bad_kind and not coarse
    # exact copies of every wall particle: merged and said alike with and without the restriction
    wall = kind == WALL
    twice = [np.concatenate([a, a[wall]]) for a in (pos, vel, kind)]
    said_all, said_near = set(), set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        k_all, _ = particle_checks.screen(*twice, case, spacing=l0, box=box, said=said_all)
        k_near, _ = particle_checks.screen(*twice, case, spacing=l0, box=box, said=said_near, reach=3 * l0)
    np.testing.assert_array_equal(k_all, k_near)
    assert said_all == said_near and len(said_all) == 1
    assert f"{int(wall.sum())} particles ({int(wall.sum())} wall) are exact copies" in next(iter(said_all))


def test_coincident_cells_in_one_key_sort_as_the_axes_do(monkeypatch):
    """The cells sorted by one int64 key find the pairs, the copies and the first differing pair that the
    lexicographic sort of the axes does (three copies in one cell included)."""
    ds, pos, vel, kind = _channel_arrays()
    l0 = case_of(ds)["spacing"]
    some = np.flatnonzero(kind == FLUID)[[5, 77, 300]]
    copies = [np.concatenate([a, a[some], a[some[:1]]]) for a in (pos, vel, kind)]
    one_key = particle_checks.coincident(*copies, l0)
    monkeypatch.setattr(particle_checks, "_flat_cells", lambda keys: None)
    axes = particle_checks.coincident(*copies, l0)
    np.testing.assert_array_equal(one_key[0], axes[0])
    assert one_key[1] == axes[1] and "4 particles (4 fluid) are exact copies" in one_key[1]
    differ = [c.copy() for c in copies]
    differ[1][-2:] += [0.01, 0.0]
    messages = []
    for flat in (True, False):
        if flat:
            monkeypatch.undo()
        else:
            monkeypatch.setattr(particle_checks, "_flat_cells", lambda keys: None)
        with pytest.raises(EstimatorError) as err:
            particle_checks.coincident(*differ, l0)
        messages.append(str(err.value))
    assert messages[0] == messages[1] and messages[0].startswith("snapshot: 2 pairs of particles")


def test_coincident_search_reads_the_fluid_near_a_wall_given_as_geometry():
    """The top wall without particles (given as geometry by its declared plane): a differing pair in the
    fluid row under it is still refused with the restriction; one in the middle, far from both, is not read."""
    ds, pos, vel, kind = _channel_arrays()
    case = case_of(ds)
    l0 = case["spacing"]
    box = make_box(case["periodic"], 2)
    mid = 0.5 * (pos[kind == FLUID, 1].min() + pos[kind == FLUID, 1].max())
    keep = (kind == FLUID) | (pos[:, 1] < mid)  # the top wall's rows removed
    pos, vel, kind = pos[keep], vel[keep], kind[keep]
    fluid = np.flatnonzero(kind == FLUID)
    y = pos[fluid, 1]
    for i, refused in ((fluid[np.argmax(y)], True), (fluid[np.argmin(np.abs(y - mid))], False)):
        args = [np.concatenate([a, a[[i]]]) for a in (pos, vel, kind)]
        args[1][-1] += [0.01, 0.0]
        if refused:
            with pytest.raises(EstimatorError, match=r"1 pairs of particles lie at one position"):
                particle_checks.screen(*args, case, spacing=l0, box=box, reach=3 * l0)
        else:
            particle_checks.screen(*args, case, spacing=l0, box=box, reach=3 * l0)
