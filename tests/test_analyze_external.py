"""The README's worked example: another solver's files (MPS-Basic VTU, no case.json) and case flags."""

import numpy as np
import pandas as pd
import pytest

from mpsshear import analytic, synthetic
from mpsshear.cli import main as cli_main
from mpsshear.datamodel import case_of
from mpsshear.io.testing import write_mps_basic

TIMES = (2.0, 8.0)
#: MPS-Basic's Particle Type codes for fluid, wall, dummy (0 is its ghost)
MPS_BASIC_TYPE = np.array([1, 2, 3, 0])


@pytest.fixture(scope="module")
def mps_basic_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mpsbasic") / "result" / "vtu"
    folder.mkdir(parents=True)
    for i, t in enumerate(TIMES):
        snap = synthetic.poiseuille_channel(20, accel=0.5, t=t).isel(time=0)
        kind = snap["kind"].values
        zeros = np.zeros((len(kind), 1))
        write_mps_basic(folder, i, {"type": MPS_BASIC_TYPE[kind], "position": np.hstack([snap["position"].values, zeros]),
                                    "velocity": np.hstack([snap["velocity"].values, zeros]),
                                    "pressure": zeros[:, 0], "number_density": zeros[:, 0]}, time=t)
    return folder


def test_flags_stand_in_for_the_case_file(mps_basic_run, tmp_path, capsys):
    out = tmp_path / "out"
    code = cli_main(["analyze", str(mps_basic_run), "--out", str(out), "--no-figures",
                     "--viscosity", "1.412", "--density", "1260", "--periodic", "x=0:0.16",
                     "--wall-plane", "bottom:point=0,0:normal=0,1", "--wall-plane", "top:point=0,0.2:normal=0,-1",
                     "--reference", "poiseuille:accel=0.5,height=0.2"])
    assert code == 0, capsys.readouterr().err
    errors = pd.read_csv(out / "errors.csv")
    tau = errors[errors["quantity"] == "wall_shear_stress"].sort_values(["time", "body"])
    case = case_of(synthetic.poiseuille_channel(20))
    np.testing.assert_allclose(tau["time"], np.repeat(TIMES, 2))  # the times MPS-Basic stored
    np.testing.assert_allclose(tau["analytic"], [analytic.wall_shear_stress(case, b, t)
                                                 for t in TIMES for b in ("bottom", "top")], rtol=1e-9)
    assert (tau["relative_error"] < 0.05).all()


def test_viscosity_alone_is_enough_without_a_reference(mps_basic_run, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli_main(["analyze", str(mps_basic_run), "--out", str(out), "--no-figures", "--quiet",
                     "--viscosity", "1.412"]) == 0
    assert not (out / "errors.csv").exists()
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 2 * len(TIMES)  # two walls found from the particles
    last = summary[summary["time"] == TIMES[-1]]
    steady_ish = analytic.wall_shear_stress(case_of(synthetic.poiseuille_channel(20)), "bottom", TIMES[-1])
    np.testing.assert_allclose(np.sort(np.abs(last["wall_shear_stress_mean"])), abs(steady_ish), rtol=0.05)


def test_without_flags_the_error_names_what_is_missing(mps_basic_run, tmp_path, capsys):
    assert cli_main(["analyze", str(mps_basic_run), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "no case.json was found and no case flags were given, so fluid.viscosity is missing" in err
    assert not (tmp_path / "out").exists()
