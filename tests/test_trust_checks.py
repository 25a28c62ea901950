"""Declared geometry, periodic box, radius and input checked against the particles: every input the
estimator cannot trust is refused with one line naming the field, or flagged per wall particle."""

import copy
import json
import re
import warnings

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, forces, synthetic
from mpsshear.datamodel import DUMMY, FLUID, WALL, case_of, snapshot_dataset
from mpsshear.errors import EstimatorError
from mpsshear.estimators import status as st
from mpsshear.neighbors import fluid_spacing


def _with_case(ds, case):
    out = ds.copy()
    out.attrs = dict(ds.attrs, case=json.dumps(case))
    return out


def _rebuilt(ds, keep=None, extra=None, case=None):
    """The first snapshot with rows ``keep`` (bool) and extra (position, velocity, kind) rows."""
    pos, vel, kind = (ds[v].values[0] for v in ("position", "velocity", "kind"))
    if keep is not None:
        pos, vel, kind = pos[keep], vel[keep], kind[keep]
    if extra is not None:
        pos, vel, kind = (np.concatenate([a, b]) for a, b in zip((pos, vel, kind), extra))
    return snapshot_dataset(pos, vel, kind, float(ds["time"].values[0]), attrs=dict(ds.attrs),
                            case=case or case_of(ds))


def _by_body(res, name):
    return res["body"].values[0] == name


def test_spacing_is_taken_from_the_fluid_not_the_walls():
    ds = synthetic.poiseuille_channel(10)
    case = dict(case_of(ds), spacing=None)
    pos, kind = ds["position"].values[0], ds["kind"].values[0]
    # wall rows packed 1.75x closer than the fluid (as SPlisHSPlasH's boundary particles)
    walls = pos[kind == WALL]
    dense = np.concatenate([walls, walls + [0.02 / 1.75, 0.0]])
    ds2 = _rebuilt(ds, keep=kind != WALL, extra=(dense, np.zeros_like(dense), np.full(len(dense), WALL)), case=case)
    assert fluid_spacing(ds2) == pytest.approx(0.02, rel=1e-12)
    assert fluid_spacing(pos[kind == FLUID], ds2 and None) == pytest.approx(0.02, rel=1e-12)
    res = mpsshear.wall_shear(ds2)
    assert res["radius"].values[0][0] == pytest.approx(3.6 * 0.02, rel=1e-12)
    with pytest.raises(EstimatorError, match="the particle spacing cannot be found from the fluid particles"):
        fluid_spacing(pos[kind == FLUID][:1])


def test_wall_far_from_every_particle_is_an_error_naming_it():
    ds = synthetic.poiseuille_channel(10)
    case = case_of(ds)
    case["walls"].append({"name": "far", "surface": {"plane": {"point": [0.0, 5.2], "normal": [0.0, -1.0]}},
                          "motion": None})
    # the reach: the default's balance check fits out to 2 radii (2 * 3.6 * 0.02 m), plus a spacing
    with pytest.raises(EstimatorError, match=r"case walls\[far\]\.surface: no wall particle and no fluid within "
                                             r"0\.164 m of it \(the nearest particle is 5 m away\): correct its position or remove the wall"):
        mpsshear.wall_shear(_with_case(ds, case))


def test_declared_wall_without_particles_but_with_fluid_is_reported_for_sample_points():
    ds = synthetic.poiseuille_channel(10)
    kind = ds["kind"].values[0]
    pos = ds["position"].values[0]
    keep = ~((kind != FLUID) & (pos[:, 1] > 0.1))  # the top wall's particles removed
    ds2 = _rebuilt(ds, keep=keep)
    from mpsshear.estimators.scene import build_scene
    from mpsshear.neighbors import make_box
    case = case_of(ds2)
    with pytest.warns(UserWarning, match=r"case walls\[top\]\.surface: no wall particles on it, \d+ fluid particles "
                                         r"near it: not estimated from wall particles \(surface sample points\)"):
        scene = build_scene(ds2["position"].values[0], ds2["velocity"].values[0], ds2["kind"].values[0], case,
                            spacing=0.02, box=make_box(case["periodic"], 2), search_radius=0.1, wall_offset=0.0)
    assert scene.geometry_walls == [1]
    assert set(scene.body.tolist()) == {0}


def test_normal_pointing_away_from_the_fluid_is_flipped_with_a_warning():
    ds = synthetic.poiseuille_channel(10)
    good = mpsshear.wall_shear(ds)
    case = case_of(ds)
    case["walls"][1]["surface"]["plane"]["normal"] = [0.0, 1.0]  # top wall, pointing out of the fluid
    with pytest.warns(UserWarning, match=r"case walls\[top\]\.surface\.plane\.normal \[0\.0, 1\.0\] points away from "
                                         r"the fluid \(the fluid within .* m of it lies behind it\): flipped"):
        res = mpsshear.wall_shear(_with_case(ds, case))
    np.testing.assert_array_equal(res["wall_shear_stress"].values, good["wall_shear_stress"].values)
    assert (res["status"].values == st.OK).all()


def test_plane_with_fluid_on_both_sides_is_refused():
    ds = synthetic.poiseuille_channel(10)
    case = case_of(ds)
    case["walls"][1]["surface"]["plane"]["point"] = [0.0, 0.1]  # mid-channel
    with pytest.raises(EstimatorError, match=r"case walls\[top\]\.surface\.plane\.normal \[0\.0, -1\.0\]: the fluid "
                                             r"within .* m of the plane lies on both sides \(\d+ in front, \d+ behind\)"):
        mpsshear.wall_shear(_with_case(ds, case))


def test_tilted_normal_that_disagrees_with_the_wall_particles_is_refused():
    ds = synthetic.poiseuille_channel(10)
    case = case_of(ds)
    case["walls"][0]["surface"]["plane"]["normal"] = [0.3, 1.0]
    with pytest.raises(EstimatorError, match=r"case walls\[bottom\]\.surface\.plane\.normal \[0\.2873, 0\.9578\] "
                                             r"disagrees with its wall particles, which lie along a plane of normal "
                                             r"\[0\.0, 1\.0\] \(16\.7 degrees apart\)"):
        mpsshear.wall_shear(_with_case(ds, case))


def test_extra_wall_block_far_from_every_surface_is_named_not_projected():
    ds = synthetic.poiseuille_channel(10)
    good = forces.drag(mpsshear.wall_shear(ds))["drag_force"].sel(body="top").values[0, 0]
    pos, kind = ds["position"].values[0], ds["kind"].values[0]
    block = pos[(kind == WALL) & (pos[:, 1] > 0.1)][:6] + [0.0, 0.8]  # six wall particles 0.8 m above the top
    extra = (block, np.zeros_like(block), np.full(len(block), WALL))
    with pytest.warns(UserWarning, match=r"6 wall particles lie 0\.8 to 0\.8 m from the declared surface of wall "
                                         r"'top', beyond 0\.03 m \(between \[0\.01, 1\.0\] and \[0\.11, 1\.0\]\): "
                                         r"flagged off_surface, not projected"):
        res = mpsshear.wall_shear(_rebuilt(ds, extra=extra))
    status = res["status"].values[0]
    assert (status[res["particle"].values[0] >= len(pos)] == st.OFF_SURFACE).all()
    assert (status == st.OFF_SURFACE).sum() == 6
    assert np.isnan(res["wall_shear_stress"].values[0][status == st.OFF_SURFACE]).all()
    drag = forces.drag(res)["drag_force"].sel(body="top").values[0, 0]
    assert drag == pytest.approx(good, rel=1e-12)


def test_thin_plate_back_face_is_flagged_and_the_drag_is_one_faces():
    """Particles on both faces of a plate, the back face 4 spacings behind the declared plane and no fluid
    on its side: flagged off_surface (once they were given the front partner's value: drag doubled)."""
    ds = synthetic.poiseuille_channel(10)
    pos, kind = ds["position"].values[0], ds["kind"].values[0]
    bottom_dummy = (kind == DUMMY) & (pos[:, 1] < 0.1)
    front = pos[(kind == WALL) & (pos[:, 1] < 0.1)]
    back = front - [0.0, 4 * 0.02]
    one_face = _rebuilt(ds, keep=~bottom_dummy)
    plate = _rebuilt(ds, keep=~bottom_dummy, extra=(back, np.zeros_like(back), np.full(len(back), WALL)))
    ref = forces.drag(mpsshear.wall_shear(one_face))["drag_force"].sel(body="bottom").values[0, 0]
    with pytest.warns(UserWarning, match=r"16 wall particles lie 0\.08 to 0\.08 m from the declared surface of wall "
                                         r"'bottom'"):
        res = mpsshear.wall_shear(plate)
    status = res["status"].values[0][_by_body(res, "bottom")]
    assert (status == st.OFF_SURFACE).sum() == 16 and (status == st.OK).sum() == 16
    drag = forces.drag(res)["drag_force"].sel(body="bottom").values[0, 0]
    assert abs(drag / ref - 1) < 0.01
    tau = analytic.wall_shear_stress(case_of(ds), "bottom", np.inf)
    assert drag == pytest.approx(tau * 0.32, rel=1e-9)  # the front face alone, exactly


@pytest.mark.parametrize("periodic, message", [
    ({"x": [0.0, 0.16]}, r"case periodic\.x = \[0, 0\.16\] but the particles span x = 0\.01 to 0\.31: set periodic\.x "
                         r"\(--periodic x=LO:HI\) to the period of the data, about \[0, 0\.32\]"),
    ({"x": [0.0, 0.64]}, r"case periodic\.x = \[0, 0\.64\] is longer than the particles' extent along x "
                         r"\(0\.3 m\) by 17 spacings: set periodic\.x \(--periodic x=LO:HI\) to the period of the data, "
                         r"about \[0, 0\.32\]"),
])
def test_periodic_length_is_checked_against_the_particles(periodic, message):
    ds = synthetic.poiseuille_channel(10)
    case = dict(case_of(ds), periodic=periodic)
    with pytest.raises(EstimatorError, match=message):
        mpsshear.wall_shear(_with_case(ds, case))


@pytest.mark.parametrize("radius, spacings", [(1e6, "5e+07"), (0.01, "0.5")])
def test_fit_radius_out_of_bounds_is_an_error(radius, spacings):
    ds = synthetic.poiseuille_channel(10)
    with pytest.raises(EstimatorError, match=re.escape(f"fit radius {radius:g} m is {spacings} spacings (spacing 0.02 m): "
                                                       "use 1 to 30 spacings (--radius / radius_spacings)")):
        mpsshear.wall_shear(ds, radius=radius)


def test_wall_without_reachable_fluid_is_no_fluid():
    ds = synthetic.poiseuille_channel(10)
    pos, kind = ds["position"].values[0], ds["kind"].values[0]
    keep = ~((kind == FLUID) & (pos[:, 1] > 0.05))  # fluid only near the bottom
    res = mpsshear.wall_shear(_rebuilt(ds, keep=keep))
    top = res["status"].values[0][_by_body(res, "top")]
    assert (top == st.NO_FLUID).all()
    assert np.isnan(res["wall_shear_stress"].values[0][_by_body(res, "top")]).all()


def test_all_nan_velocities_are_bad_input_with_a_warning():
    ds = synthetic.poiseuille_channel(10)
    ds2 = ds.copy(deep=True)
    fluid = ds2["kind"].values[0] == FLUID
    ds2["velocity"].values[0][fluid] = np.nan
    with pytest.warns(UserWarning, match=r"every fluid velocity near the walls is NaN or infinite \(144 particles\): all wall "
                                         r"estimates flagged bad_input"):
        res = mpsshear.wall_shear(ds2)
    assert (res["status"].values == st.BAD_INPUT).all()
    assert np.isnan(res["wall_shear_stress"].values).all()


def test_no_warning_on_a_clean_scene():
    for ds in (synthetic.poiseuille_channel(10), synthetic.taylor_couette_annulus(10),
               synthetic.couette_channel(10, wall_style="sph", layout="relaxed")):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            res = mpsshear.wall_shear(ds)
        assert (res["status"].values < st.FAILED).all()


def test_linear_is_flagged_where_the_no_slip_point_is_shifted():
    """SPH output whose effective no-slip point is 0.57 spacing beyond the declared surface: linear forced
    the velocity to zero there (+120-136 % with every particle ok); now assumption_violated, NaN."""
    l0 = 0.01
    ds = synthetic.poiseuille_channel(20, wall_style="sph", layout="relaxed", slip_shift=0.57 * l0)
    with pytest.warns(UserWarning, match=r"32 of 32 wall particles: the velocity at the declared wall surface is "
                                         r"not the wall's .*flagged assumption_violated"):
        res = mpsshear.wall_shear(ds, method="linear")
    assert (res["status"].values[0] == st.ASSUMPTION_VIOLATED).all()
    assert np.isnan(res["wall_shear_stress"].values[0]).all()
    # the default method's free intercept is right there, unflagged
    ok = mpsshear.wall_shear(ds)
    assert (ok["status"].values[0] == st.OK).all()


@pytest.mark.parametrize("make", [
    lambda: synthetic.poiseuille_channel(20),
    lambda: synthetic.poiseuille_channel(20, wall_style="sph", layout="relaxed"),
    lambda: synthetic.couette_channel(20, layout="jittered", jitter=0.2),
    lambda: synthetic.stokes_first_plate(40, t=0.05),
    lambda: synthetic.taylor_couette_annulus(15),
    lambda: synthetic.pipe_flow(10),
])
@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_linear_has_no_false_alarm_where_no_slip_holds(make, noise):
    ds = make().copy(deep=True)
    if noise:
        fluid = ds["kind"].values[0] == FLUID
        vel = ds["velocity"].values[0]
        vel[fluid] += noise * np.abs(vel[fluid]).max() * np.random.default_rng(1).standard_normal(vel[fluid].shape)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = mpsshear.wall_shear(ds, method="linear")
    assert not (res["status"].values[0] == st.ASSUMPTION_VIOLATED).any()
