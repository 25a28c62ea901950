"""Case metadata: validation with messages that name the offending key, normalised defaults,
and pick-up of a case.json beside the snapshots."""

import json

import pytest

from mpsshear.case import case_schema, load_case
from mpsshear.errors import CaseError
from mpsshear.io import open_snapshot
from mpsshear.io.testing import channel_particles
from reference_solver.writer import SeriesWriter

DESIGN_EXAMPLE = {
    "schema": "mpsshear-case/1",
    "dimension": 2,
    "fluid": {"density": 1260.0, "viscosity": 1.412},
    "spacing": 0.002,
    "periodic": {"x": [0.0, 0.5]},
    "kinds": {"field": "type", "fluid": [0], "wall": [1], "dummy": [2]},
    "walls": [
        {"name": "bottom", "surface": {"plane": {"point": [0.0, 0.0], "normal": [0.0, 1.0]}}},
        {"name": "inner", "surface": {"cylinder": {"center": [0.0, 0.0], "radius": 0.05}},
         "motion": {"angular_velocity": 50.0, "center": [0.0, 0.0]}},
    ],
    "reference": {"flow": "poiseuille", "accel": 0.5, "height": 0.2},
}


def test_design_example_is_valid_and_normalised():
    case = load_case(DESIGN_EXAMPLE)
    assert case["walls"][0]["motion"] is None
    assert case["walls"][1]["motion"] == {"angular_velocity": 50.0, "center": [0.0, 0.0], "velocity": [0.0, 0.0]}
    assert case["reference"] == {"flow": "poiseuille", "accel": 0.5, "height": 0.2, "start": 0.0, "y0": 0.0}
    assert DESIGN_EXAMPLE["reference"] == {"flow": "poiseuille", "accel": 0.5, "height": 0.2}  # input untouched


def test_minimal_case_gets_every_key():
    case = load_case({"dimension": 3})
    assert case == {"dimension": 3, "schema": "mpsshear-case/1", "fluid": {"density": None, "viscosity": None},
                    "spacing": None, "periodic": {}, "kinds": None, "walls": [], "reference": None, "body_force": None,
                    "coefficients": None}


def test_normals_become_unit_vectors_and_defaults_per_flow():
    case = load_case({"dimension": 2, "walls": [{"name": "top", "surface": {"plane": {"point": [0, 0.2], "normal": [0, -4]}}}],
                      "reference": {"flow": "taylor_couette", "omega": 2, "inner_radius": 0.05, "outer_radius": 0.1}})
    assert case["walls"][0]["surface"]["plane"]["normal"] == [0.0, -1.0]
    assert case["reference"]["center"] == [0.0, 0.0] and case["reference"]["omega"] == 2.0
    three = load_case({"dimension": 3, "walls": [{"name": "c", "surface": {"cylinder": {"center": [0, 0, 0], "radius": 1, "axis": [0, 0, 2]}}}]})
    assert three["walls"][0]["surface"]["cylinder"]["axis"] == [0.0, 0.0, 1.0]


@pytest.mark.parametrize("change,message", [
    ({"dimension": 4}, r"case: key 'dimension' is 4; use one of \[2, 3\]"),
    ({"reference": {"flow": "poiseuille", "height": 0.2}}, r"case: key 'reference.accel' is missing; add it"),
    ({"reference": {"flow": "jet", "speed": 1}}, r"case: key 'reference.flow' is 'jet'; use one of \['poiseuille', 'couette', 'taylor_couette', 'stokes_first'\]"),
    ({"reference": {"flow": "couette", "speed": 1, "height": 1, "hieght": 2}}, r"case: key 'reference.hieght' is not allowed here"),
    ({"fluid": {"viscosity": -1.0}}, r"case: key 'fluid.viscosity' is invalid \(-1.0 is less than or equal to the minimum of 0\)"),
    ({"walls": [{"name": "a", "surface": {"plane": {"point": [0, 0], "normal": [0, 1, 0]}}}]},
     r"case: key 'walls\[0\].surface.plane.normal' has 3 components for dimension 2; give 2 numbers"),
    ({"walls": [{"name": "a", "surface": {"plane": {"point": [0, 0], "normal": [0, 0]}}}]},
     r"key 'walls\[0\].surface.plane.normal' is the zero vector"),
    ({"walls": [{"name": "a"}, {"name": "a"}]}, r"key 'walls\[1\].name' repeats the wall name 'a'"),
    ({"walls": [{"name": "a", "motion": {"angular_velocity": [0, 0, 1]}}]}, r"key 'walls\[0\].motion.angular_velocity' must be one number \[rad/s\] in 2D"),
    ({"kinds": {"field": "type", "fluid": [0], "wall": [0, 1]}}, r"key 'kinds.wall' repeats value 0 already in 'kinds.fluid'"),
    ({"kinds": {"field": "type", "fluid": [0]}}, r"key 'kinds.wall' is missing or empty"),
    ({"periodic": {"x": [1.0, 0.0]}}, r"key 'periodic.x' must be \[low, high\] with low < high"),
    ({"periodic": {"q": [0.0, 1.0]}}, r"case: key 'periodic' is 'q'; use one of \['x', 'y', 'z'\]"),
    ({"reference": {"flow": "taylor_couette", "omega": 1, "inner_radius": 0.2, "outer_radius": 0.1}},
     r"key 'reference.inner_radius' must be smaller than 'reference.outer_radius'"),
    ({"schema": "mpsshear-case/9"}, r"key 'schema' is 'mpsshear-case/9'; use one of \['mpsshear-case/1'\]"),
])
def test_errors_name_the_offending_key(change, message):
    with pytest.raises(CaseError, match=message):
        load_case({**DESIGN_EXAMPLE, **change})


def test_missing_dimension_and_file_errors(tmp_path):
    with pytest.raises(CaseError, match=r"case: key 'dimension' is missing; add it"):
        load_case({"fluid": {"viscosity": 1.0}})
    with pytest.raises(CaseError, match=r"nope\.json: case file not found"):
        load_case(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"dimension": 2,}')
    with pytest.raises(CaseError, match=r"bad\.json: not valid JSON \(line 1, column 17: .*\); fix the syntax"):
        load_case(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(CaseError, match=r"the top level must be a JSON object"):
        load_case(bad)


def test_unknown_top_level_key_is_kept_with_a_warning():
    with pytest.warns(UserWarning, match=r"unknown top-level key\(s\) \['spaceing'\]"):
        case = load_case({"dimension": 2, "spaceing": 0.01})
    assert case["spacing"] is None and case["spaceing"] == 0.01


def test_schema_file_is_valid_json_schema():
    import jsonschema

    jsonschema.Draft202012Validator.check_schema(case_schema())
    jsonschema.validate(DESIGN_EXAMPLE, case_schema())


def test_case_json_beside_snapshots_is_picked_up_and_kinds_apply(tmp_path):
    writer = SeriesWriter(tmp_path, name="s", case={"dimension": 2, "kinds": {"field": "kind", "fluid": [1], "wall": [0]}})
    p = channel_particles(seed=0)
    path = writer.write(0.0, p["position"], {"velocity": p["velocity"], "kind": p["kind"]})
    ds = open_snapshot(path)
    assert json.loads(ds.attrs["case"])["kinds"]["fluid"] == [1]
    assert int((ds["kind"] == 0).sum()) == int((p["kind"] == 1).sum())  # the case's kinds override the table's
    bad = dict(json.loads((tmp_path / "case.json").read_text()), dimension=5)
    (tmp_path / "case.json").write_text(json.dumps(bad))
    with pytest.raises(CaseError, match=r"case\.json: key 'dimension' is 5"):
        open_snapshot(path)


def test_load_case_is_idempotent():
    once = load_case(DESIGN_EXAMPLE)
    assert load_case(once) == once
    three = load_case({"dimension": 3, "walls": [{"name": "c", "surface": {"cylinder": {"center": [0, 0, 0], "radius": 1,
                                                                                       "axis": [0, 0, 3]}},
                                                  "motion": {"angular_velocity": [0, 0, 1]}}]})
    assert load_case(three) == three and three["walls"][0]["surface"]["cylinder"]["axis"] == [0.0, 0.0, 1.0]


def test_3d_cylinder_without_axis_is_refused():
    with pytest.raises(CaseError, match=r"key 'walls\[0\]\.surface\.cylinder\.axis' is missing; a 3D cylinder needs"):
        load_case({"dimension": 3, "walls": [{"name": "c", "surface": {"cylinder": {"center": [0, 0, 0], "radius": 1}}}]})
