"""Issue 22 items 3, 4, 6: particles the data cannot hold, planes that cut the fluid, reasons that are right.

Every input is built from an exact field (mpsshear.synthetic: the steady Poiseuille channel, 63 Pa at both
walls), then damaged the way the issue's hostile inputs were; each must give the exact value within 1 %, or
an error of one line naming the cause and the fix, or a warning naming the cause with no point ``ok``.
"""

import copy
import json
import warnings

import numpy as np
import pytest

from mpsshear import particle_checks, synthetic
from mpsshear.datamodel import FLUID, WALL, case_of, snapshot_dataset
from mpsshear.errors import EstimatorError
from mpsshear.estimators import status as st
from mpsshear.estimators import wall_shear
from mpsshear.forces import drag

TAU = 63.0  # [Pa] exact wall stress of poiseuille_channel(20): rho * accel * H / 2 at both walls


def _exact_channel():
    return synthetic.poiseuille_channel(20)


def _rebuilt(ds, position, velocity, kind, case=None):
    return snapshot_dataset(position, velocity, kind, np.inf, attrs=dict(ds.attrs), case=case or case_of(ds))


def _arrays(ds):
    return ds["position"].values[0].copy(), ds["velocity"].values[0].copy(), ds["kind"].values[0].copy()


def _estimate(ds, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = wall_shear(ds, **kw)
    return res, [str(w.message) for w in caught]


def _wall_means(res) -> dict:
    body = res["body"].values[0]
    tau = res["wall_shear_stress"].values[0]
    tau = np.linalg.norm(tau, axis=-1) if tau.ndim == 2 else np.abs(tau)  # 3D: the stress vectors' magnitudes
    return {name: float(np.nanmean(tau[body == name])) for name in ("bottom", "top")}


def _drag_x(res) -> dict:
    forces = drag(res)
    return {str(b): float(forces["drag_force"].sel(body=b).values[0, 0]) for b in forces["body"].values}


def test_the_exact_channel_gives_63_pa_and_its_drag():
    res, said = _estimate(_exact_channel())
    assert said == []
    length = case_of(_exact_channel())["periodic"]["x"][1]
    for name, value in _wall_means(res).items():
        assert value == pytest.approx(TAU, rel=1e-9)
        assert abs(_drag_x(res)[name]) == pytest.approx(TAU * length, rel=1e-9)


def test_every_wall_particle_written_twice_is_merged_and_said():
    ds = _exact_channel()
    pos, vel, kind = _arrays(ds)
    wall = kind == WALL
    twice = _rebuilt(ds, np.concatenate([pos, pos[wall]]), np.concatenate([vel, vel[wall]]),
                     np.concatenate([kind, kind[wall]]))
    res, said = _estimate(twice)
    length = case_of(ds)["periodic"]["x"][1]
    for name, value in _drag_x(res).items():  # +100 % before: every element counted twice
        assert abs(value) == pytest.approx(TAU * length, rel=0.01)
    assert [m for m in said if f"{int(wall.sum())} particles ({int(wall.sum())} wall) are exact copies" in m
            and "merged" in m], said


def test_coincident_particles_that_differ_are_refused():
    ds = _exact_channel()
    pos, vel, kind = _arrays(ds)
    fluid = np.flatnonzero(kind == FLUID)[:3]
    copies = vel[fluid] + [0.01, 0.0]  # the same particles at the same places with other velocities
    bad = _rebuilt(ds, np.concatenate([pos, pos[fluid]]), np.concatenate([vel, copies]),
                   np.concatenate([kind, kind[fluid]]))
    with pytest.raises(EstimatorError, match=r"3 pairs of particles lie at one position .* different kinds or "
                                             r"velocities.*remove the duplicates") as info:
        wall_shear(bad)
    assert "\n" not in str(info.value)


def _shifted_float32(ds, offset: float):
    case = copy.deepcopy(case_of(ds))
    case["periodic"]["x"] = [v + offset for v in case["periodic"]["x"]]
    for wall in case["walls"]:
        wall["surface"]["plane"]["point"] = [v + offset for v in wall["surface"]["plane"]["point"]]
    pos = (ds["position"].values[0] + offset).astype(np.float32).astype(float)
    return _rebuilt(ds, pos, ds["velocity"].values[0], ds["kind"].values[0], case)


def test_float32_positions_1e4_m_from_the_origin_are_warned_and_no_point_is_ok():
    ds = _shifted_float32(_exact_channel(), 1e4)
    spacing = case_of(ds)["spacing"]
    resolution = float(np.spacing(np.float32(1e4 + 0.2))) / spacing  # float32's step there, in spacings
    assert resolution == pytest.approx(0.0977, rel=1e-3)
    res, said = _estimate(ds)
    assert [m for m in said if f"resolves {resolution:.3g} spacings" in m and "float32" in m], said
    assert np.all(res["status"].values == st.BAD_INPUT)  # +5.5 / -10.4 % before, every point ok
    assert np.all(np.isnan(res["wall_shear_stress"].values))


def test_float32_positions_finer_than_the_threshold_are_warned_and_within_1_percent():
    ds = _shifted_float32(_exact_channel(), 64.0)  # float32 step 7.6e-6 m: 0.00076 spacings
    res, said = _estimate(ds)
    assert [m for m in said if "resolves 0.000763 spacings" in m and "0.1 to 1 %" in m], said
    assert np.all(res["status"].values == st.OK)
    for value in _wall_means(res).values():
        assert value == pytest.approx(TAU, rel=0.01)


def test_float64_positions_have_float64_resolution():
    pos = _exact_channel()["position"].values[0] + 1e4
    assert particle_checks.position_resolution(pos, 0.01) == pytest.approx(np.spacing(1e4 + 0.2) / 0.01)
    assert particle_checks.position_resolution(pos.astype(np.float32), 0.01) == pytest.approx(
        float(np.spacing(np.float32(1e4))) / 0.01)


@pytest.mark.parametrize("y0, wall", [(0.25, "top"), (-0.1, "bottom")])
def test_a_stray_block_of_wall_particles_is_named_not_projected(y0, wall):
    ds = _exact_channel()
    pos, vel, kind = _arrays(ds)
    spacing = case_of(ds)["spacing"]
    block = np.stack(np.meshgrid(0.05 + spacing * np.arange(4), y0 + spacing * np.arange(4)), -1).reshape(-1, 2)
    res, said = _estimate(_rebuilt(ds, np.concatenate([pos, block]), np.concatenate([vel, 0 * block]),
                                   np.concatenate([kind, np.full(len(block), WALL, kind.dtype)])))
    length = case_of(ds)["periodic"]["x"][1]
    for value in _drag_x(res).values():  # -12.5 % on the nearest wall before: its row's elements were shared
        assert abs(value) == pytest.approx(TAU * length, rel=1e-9)
    status = res["status"].values[0]
    from_block = res["particle"].values[0] >= len(pos)
    assert np.all(status[from_block] == st.OFF_SURFACE) and from_block.sum() == 4  # the row facing the fluid
    assert np.all(status[~from_block] == st.OK)
    assert [m for m in said if f"4 wall particles lie" in m and f"surface of wall '{wall}'" in m
            and "not projected" in m], said


def _channel_3d_along_z():
    """The exact 3D channel with its walls normal to z (periodic x and y), as solvers writing 2D runs in
    the x-z plane lay it out."""
    ds = synthetic.poiseuille_channel(20, dimension=3)
    case = copy.deepcopy(case_of(ds))
    swap = [0, 2, 1]
    case["periodic"] = {"x": case["periodic"]["x"], "y": case["periodic"]["z"]}
    for wall, z in zip(case["walls"], (0.0, 0.2)):
        normal = wall["surface"]["plane"]["normal"]
        wall["surface"]["plane"] = {"point": [0.0, 0.0, z], "normal": [0.0, 0.0, normal[1]]}
    return _rebuilt(ds, ds["position"].values[0][:, swap], ds["velocity"].values[0][:, swap], ds["kind"].values[0],
                    case)


def test_the_3d_channel_along_z_gives_63_pa():
    res, said = _estimate(_channel_3d_along_z())
    assert said == []
    for value in _wall_means(res).values():
        assert value == pytest.approx(TAU, rel=1e-9)


def test_3d_planes_in_2d_form_are_refused_with_the_planes_of_the_particles():
    ds = _channel_3d_along_z()
    case = copy.deepcopy(case_of(ds))
    period = case["periodic"]["y"][1]
    case["walls"][0]["surface"]["plane"] = {"point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 0.0]}  # on the seam
    case["walls"][1]["surface"]["plane"] = {"point": [0.0, period, 0.0], "normal": [0.0, -1.0, 0.0]}
    bad = _rebuilt(ds, ds["position"].values[0], ds["velocity"].values[0], ds["kind"].values[0], case)
    with pytest.raises(EstimatorError) as info:  # 1e-13 Pa, 9,600 wall particles dropped before
        wall_shear(bad)
    text = str(info.value)
    assert "\n" not in text
    assert "walls[bottom].surface.plane" in text and "lies along the periodic axis y" in text
    assert "z = 0 and z = 0.2 m" in text and "normals [0, 0, 1] and [0, 0, -1]" in text


def test_a_spacing_ten_times_too_large_is_named_on_a_small_snapshot():
    ds = synthetic.poiseuille_channel(6, strip_length=0.2)  # 30 fluid particles
    assert int((ds["kind"].values == FLUID).sum()) < 100
    case = case_of(ds)
    case["spacing"] *= 10
    with pytest.raises(EstimatorError, match=r"spacing 0\.333333 m but the fluid particles' median "
                                             r"nearest-neighbour distance is 0\.0333 m"):
        wall_shear(_rebuilt(ds, *_arrays(ds), case))


def test_swapped_kind_codes_are_named_before_the_wall_motion():
    ds = synthetic.couette_channel(20)
    pos, vel, kind = _arrays(ds)
    swapped = np.where(kind == FLUID, WALL, np.where(kind == WALL, FLUID, kind)).astype(kind.dtype)
    case = case_of(ds)
    case["walls"][1]["motion"] = {"velocity": [0.1, 0.0]}
    for given in (case, {**case, "walls": [{k: v for k, v in w.items() if k != "motion"} for w in case["walls"]]}):
        with pytest.raises(EstimatorError, match=r"the kind codes look swapped: .* check the kind codes"):
            wall_shear(_rebuilt(ds, pos, vel, swapped, json.loads(json.dumps(given))))
