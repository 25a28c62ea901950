"""A declared surface a whole spacing off the facing wall row is refused (it gave +13 % on the README's run,
every point only fallback_radius); stray particles off the surface stay off_surface (tests/test_trust_checks.py)."""
import json
import re

import numpy as np
import pandas as pd
import pytest

import mpsshear
from mpsshear import synthetic
from mpsshear.cli import main as cli_main
from mpsshear.datamodel import case_of
from mpsshear.errors import EstimatorError

FLAGS = ["--viscosity", "1.412", "--density", "1260", "--spacing", "0.01", "--dimension", "2",
         "--periodic", "x=0:0.07", "--wall-plane", "top:point=0,0.2:normal=0,-1"]


@pytest.fixture(scope="module")
def run_p(tmp_path_factory):
    """The README's reference-solver run (about 3 s)."""
    out = tmp_path_factory.mktemp("run") / "run_p"
    assert cli_main(["run", "poiseuille", "--resolution", "20", "--param", "accel=0.5", "--t-end", "2",
                     "--out", str(out), "--quiet"]) == 0
    return out


def _analyze(run_p, out, *extra):
    return cli_main(["analyze", str(run_p), "--out", str(out), "--no-figures", "--quiet", *extra])


def test_readme_run_with_the_right_plane_is_within_0_3_percent_ok(run_p, tmp_path, capsys):
    """The default (compatible) at t = 2 s against the exact start-up 33.587 Pa: measured 33.639 Pa
    (+0.15 %; -0.13 % with the solver's scheme before remeshing; quadratic's is about -4.4 %)."""
    assert _analyze(run_p, tmp_path / "a", *FLAGS, "--wall-plane", "bottom:point=0,0:normal=0,1") == 0, \
        capsys.readouterr().err
    summary = pd.read_csv(tmp_path / "a" / "summary.csv")
    last = summary[summary["time"] == summary["time"].max()].set_index("body")
    assert last.loc["bottom", "wall_shear_stress_mean"] == pytest.approx(33.587, rel=0.003)
    assert (last["n_ok"] == last["n_wall"]).all() and (last["n_flagged"] == 0).all()


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    return err


def test_readme_run_with_the_plane_one_spacing_below_the_wall_row_is_refused(run_p, tmp_path, capsys):
    assert _analyze(run_p, tmp_path / "b", *FLAGS, "--wall-plane", "bottom:point=0,-0.01:normal=0,1") == 2
    assert _one_line_error(capsys) == (
        f"mpsshear analyze: error: {run_p / 'poiseuille_0000.vtu'}: case walls[bottom].surface: its facing wall row "
        "lies 0.01 m (1 spacings) in front of it, expected on it (the solver's wall offset is 0): move the plane's "
        "point to [0.0, 0.0], or check the kinds (--kinds, the case's 'kinds': dummy rows taken as the wall?)")
    assert not (tmp_path / "b").exists()


def test_readme_run_with_the_dummy_rows_as_the_wall_is_refused(run_p, tmp_path, capsys):
    assert _analyze(run_p, tmp_path / "c", "--kinds", "kind:fluid=0,wall=2") == 2
    assert _one_line_error(capsys) == (
        f"mpsshear analyze: error: {run_p / 'poiseuille_0000.vtu'}: case walls[bottom].surface: its facing wall row "
        "lies 0.01 m (1 spacings) behind it, expected on it (the solver's wall offset is 0): move the plane's "
        "point to [0.0, -0.01], or check the kinds (--kinds, the case's 'kinds': dummy rows taken as the wall?)")


@pytest.mark.parametrize("shift", [-1.0, 1.0])
def test_sph_layout_plane_one_spacing_off_is_refused_with_the_solver_offset(shift):
    """SPH rows half a spacing inside: the expected offset is the solver's (0.5 spacings), not 0."""
    ds = synthetic.poiseuille_channel(10, wall_style="sph")
    spacing = float(case_of(ds)["spacing"])
    case = case_of(ds)
    plane = case["walls"][0]["surface"]["plane"]
    right = list(plane["point"])
    plane["point"] = [right[0], right[1] + shift * spacing]
    out = ds.copy()
    out.attrs = dict(ds.attrs, case=json.dumps(case))
    side = "in front of" if shift < 0 else "behind"
    measured = -0.5 - shift  # [spacings] the facing row's signed distance to the shifted plane
    with pytest.raises(EstimatorError, match=re.escape(
            f"case walls[bottom].surface: its facing wall row lies {abs(measured) * spacing:.3g} m ({abs(measured):.3g} "
            f"spacings) {side} it, expected {0.5 * spacing:.3g} m behind it (the solver's wall offset, 0.5 spacings): "
            f"move the plane's point to {np.round(right, 6).tolist()}")):
        mpsshear.wall_shear(out)

