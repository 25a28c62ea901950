"""The reference solver's scene cylinder_array: layout, forcing from the Reynolds number, case.json,
one-line errors on bad parameters, and a short run read back by ``mpsshear analyze``."""

import json
import math

import numpy as np
import pytest

import reference_solver as rs
from reference_solver import cylinder_array as ca
from reference_solver.run import split_params
from reference_solver.scenes import BUILDERS, SCENES, default_times


def built(resolution=5, **params):
    scene_p, scheme = split_params("cylinder_array", params)
    return BUILDERS["cylinder_array"](resolution, scene_p, scheme["re_factor"]), scene_p


def test_layout_wall_ring_on_the_circle_dummies_inside_fluid_outside():
    s, p = built(10)
    a, l0 = p["radius"], s.l0
    assert l0 == pytest.approx(a / 10, rel=1e-15)
    centre = np.array(s.case["walls"][0]["surface"]["cylinder"]["center"])
    r = np.linalg.norm(s.pos - centre, axis=1)
    assert np.max(np.abs(r[s.kind == 1] - a)) < 1e-15 * a * 10
    dummy = r[s.kind == 2]
    assert set(np.round((a - dummy) / l0, 9)) == {1.0, 2.0}
    fluid = s.pos[s.kind == 0]
    assert r[s.kind == 0].min() == pytest.approx(a + l0, rel=1e-12)  # the first fluid ring
    L = s.case["periodic"]["x"][1]
    assert s.case["periodic"]["y"] == [0.0, L]
    assert np.all((fluid >= 0) & (fluid < L))
    # the lattice fills the box: no two particles closer than half a spacing (minimum image)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(np.mod(s.pos, L), boxsize=L).query(np.mod(s.pos, L), k=2)
    assert d[:, 1].min() > 0.45 * l0
    assert s.case["walls"][0]["surface"] == {"cylinder": {"center": [L / 2, L / 2], "radius": a}}
    assert L / l0 == pytest.approx(round(a * math.sqrt(math.pi / 0.2) / l0), abs=1e-9)


def test_body_force_from_the_reynolds_number_through_sangani_acrivos():
    for c, k in ca.SANGANI_ACRIVOS.items():
        assert ca.sangani_acrivos_drag(c) == pytest.approx(k, rel=1e-12)
    # their small-c series against their table at 0.05: 15.55 against 15.56
    assert ca.sangani_acrivos_drag(0.0499999) == pytest.approx(15.56, rel=1e-3)
    s, p = built(5, reynolds=2.0, solid_fraction=0.3)
    info = ca.describe(5, p)
    nu = p["viscosity"] / p["density"]
    U = 2.0 * nu / (2 * p["radius"])
    assert s.accel[0] == pytest.approx(ca.sangani_acrivos_drag(info["solid_fraction"]) * nu * U / info["length"] ** 2, rel=1e-12)
    assert info["reynolds_expected"] == pytest.approx(2.0, rel=1e-12)
    assert s.case["body_force"] == [s.accel[0], 0.0]
    # an explicit accel wins
    s2, _ = built(5, accel=0.5)
    assert s2.accel[0] == 0.5


def test_channel_variant_is_pysph_geometry():
    s, p = built(10, channel=True, accel=2.5e-4, density=1000.0, viscosity=0.1)
    assert s.case["periodic"] == {"x": [0.0, pytest.approx(0.12)]}
    names = [w["name"] for w in s.case["walls"]]
    assert names == ["cylinder", "bottom", "top"]
    assert s.case["walls"][2]["surface"]["plane"]["point"][1] == pytest.approx(0.08, rel=1e-12)
    wall_y = s.pos[(s.kind == 1) & (s.wall_of > 0), 1]
    assert set(np.round(wall_y / s.l0, 9)) == {0.0, 40.0}


def test_default_end_time_from_the_time_constant():
    s, p = built(5)
    t_end, dt_out = default_times("cylinder_array", 5, p)
    assert SCENES["cylinder_array"]["t_end"] is None
    assert t_end == pytest.approx(ca.T_END_MARGIN * ca.steady_time(p, ca._geometry(5, p)), rel=5e-3)  # 3 significant digits
    assert dt_out == pytest.approx(t_end / 10)


BAD = [
    ({"solid_fraction": 0.8}, 5, "solid_fraction 0.8 makes neighbouring cylinders touch or overlap"),
    ({"solid_fraction": 0.4}, 3, "the gap between neighbouring cylinders (L - 2a) is 2.00 spacings at resolution 3.0, fewer than 3"),
    ({}, 2, "resolution 2.0 gives fewer than 3 spacings per radius"),
    ({"channel": True}, 5, "channel=true has no tabulated drag to choose the body force from reynolds: give --param accel="),
    ({"channel": "maybe"}, 5, "parameter channel='maybe' is not a boolean"),
]


@pytest.mark.parametrize("params, resolution, message", BAD)
def test_bad_parameters_are_one_line_errors_with_exit_2(tmp_path, capsys, params, resolution, message):
    from mpsshear.cli import main

    argv = ["run", "cylinder_array", "--resolution", str(resolution), "--out", str(tmp_path / "o")]
    for k, v in params.items():
        argv += ["--param", f"{k}={v}"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mpsshear run: error: cylinder_array: ")
    assert message in err
    assert not (tmp_path / "o").exists()


def test_short_run_is_analysed_with_nothing_but_its_case(tmp_path):
    from mpsshear import analyze

    out = rs.run_scene("cylinder_array", resolution=5, t_end=0.02, dt_out=0.01, out_dir=tmp_path / "c", progress=False)
    case = json.loads((out / "case.json").read_text())
    assert "reference" not in case and case["body_force"][0] > 0
    result = analyze(out, out=tmp_path / "a")
    assert result.sizes["time"] == 3
    summary = (tmp_path / "a" / "summary.csv").read_text().splitlines()
    assert summary[0].split(",")[:2] == ["time", "body"]
    last = dict(zip(summary[0].split(","), summary[-1].split(",")))
    assert last["body"] == "cylinder"
    # the flow starts along +x: the viscous drag on the cylinder is along +x
    assert float(last["drag_force_x"]) > 0
