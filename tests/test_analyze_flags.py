"""Case metadata from command-line flags (mpsshear.case_flags)."""

import argparse

import pytest

from mpsshear import case_flags
from mpsshear.errors import CaseError


def parse(argv):
    parser = argparse.ArgumentParser()
    case_flags.add_arguments(parser)
    return case_flags.case_from_flags(parser.parse_args(argv))


def test_all_flags_make_the_case_dict():
    case = parse([
        "--viscosity", "1.412", "--density", "1260", "--spacing", "0.01", "--periodic", "x=0:0.4",
        "--wall-plane", "bottom:point=0,0:normal=0,1", "--wall-plane", "top:point=0,0.2,normal=0,-1,velocity=0.5,0",
        "--wall-cylinder", "inner:center=0,0:radius=0.05:omega=5",
        "--kinds", "type:fluid=0,wall=1,3,dummy=2",
        "--reference", "taylor_couette:omega=5,inner_radius=0.05,outer_radius=0.125,center=0,0",
    ])
    assert case["fluid"] == {"density": 1260.0, "viscosity": 1.412}
    assert case["spacing"] == 0.01
    assert case["periodic"] == {"x": [0.0, 0.4]}
    bottom, top, inner = case["walls"]
    assert bottom == {"name": "bottom", "surface": {"plane": {"point": [0.0, 0.0], "normal": [0.0, 1.0]}}}
    assert top["surface"]["plane"]["point"] == [0.0, 0.2]
    assert top["motion"] == {"velocity": [0.5, 0.0]}
    assert inner["surface"] == {"cylinder": {"center": [0.0, 0.0], "radius": 0.05}}
    assert inner["motion"] == {"angular_velocity": 5.0, "center": [0.0, 0.0]}
    assert case["kinds"] == {"field": "type", "fluid": [0], "wall": [1, 3], "dummy": [2]}
    assert case["reference"] == {"flow": "taylor_couette", "omega": 5.0, "inner_radius": 0.05,
                                 "outer_radius": 0.125, "center": [0.0, 0.0]}


def test_no_flags_give_an_empty_case():
    assert parse([]) == {}


@pytest.mark.parametrize("argv, message", [
    (["--periodic", "x=0"], "command line --periodic 'x=0': expected AXIS=LO:HI"),
    (["--periodic", "x=0.4:0"], "HI must be larger than LO"),
    (["--wall-plane", "bottom:point=0,0"], "normal is missing"),
    (["--wall-plane", "bottom:point=0,0:normal=0,1:radius=3"], "unknown key 'radius'"),
    (["--wall-cylinder", "inner:center=0,0:radius=big"], "'big' is not a number"),
    (["--kinds", "type:fluid=0"], "give the codes of both fluid and wall"),
    (["--kinds", "type:fluid=a,wall=1"], "kind code 'a' is not an integer"),
    (["--reference", "poiseuille"], "expected FLOW:key=value"),
    (["--wall-plane", "w:point=0,0:normal=0,1", "--wall-plane", "w:point=0,1:normal=0,-1"], "wall name 'w' is given twice"),
])
def test_bad_flags_raise_one_clear_case_error(argv, message):
    with pytest.raises(CaseError) as info:
        parse(argv)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_flags_are_laid_over_a_case_file():
    base = {"schema": "mpsshear-case/1", "dimension": 2, "fluid": {"density": 1000.0, "viscosity": 1e-3},
            "periodic": {"x": [0.0, 1.0]}, "walls": [{"name": "a"}], "reference": None}
    merged = case_flags.merge_case(base, {"fluid": {"viscosity": 2e-3}, "periodic": {"z": [0.0, 0.1]}})
    assert merged["fluid"] == {"density": 1000.0, "viscosity": 2e-3}
    assert merged["periodic"] == {"x": [0.0, 1.0], "z": [0.0, 0.1]}
    assert merged["walls"] == [{"name": "a"}]
    assert base["fluid"]["viscosity"] == 1e-3  # the input is not changed
    assert case_flags.merge_case(None, {}) is None
