"""``radius="auto"``: the radius chosen per wall from the data (mpsshear.estimators.auto_radius)."""

import json

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import case_of
from mpsshear.errors import EstimatorError
from mpsshear.estimators import method_module
from mpsshear.estimators.auto_radius import FACTORS


def _noisy(ds, level, seed):
    out = ds.copy(deep=True)
    v = out["velocity"].values
    fluid = out["kind"].values == 0
    rng = np.random.default_rng(seed)
    v[fluid] += level * np.abs(v[fluid]).max() * rng.standard_normal(v[fluid].shape)
    return out


@pytest.mark.parametrize("method", ["quadratic", "compatible"])
def test_auto_radius_is_near_the_best_fixed_radius_for_the_wall_mean(method):
    """Start-up channel (resolution 20, t = 1 s, 1 m strip), 1 % velocity noise, 8 noise draws: the
    rms over draws of the wall-mean error with radius="auto" is within 1.2x of the best of the fixed
    candidate radii (measured: quadratic 1.07 / 1.12, compatible 1.16 / 1.10 on bottom / top with
    3 draws)."""
    ds0 = synthetic.poiseuille_channel(20, t=1.0, strip_length=1.0)
    case = case_of(ds0)
    base = method_module(method).DEFAULT_RADIUS
    keys = ["auto"] + list(FACTORS)
    errs = {(w, k): [] for w in ("bottom", "top") for k in keys}
    for seed in range(8):
        ds = _noisy(ds0, 0.01, seed)
        for key in keys:
            kw = {"radius": "auto"} if key == "auto" else {"radius_spacings": base * key}
            res = mpsshear.wall_shear(ds, method=method, **kw)
            for wall in ("bottom", "top"):
                sel = res["body"].values[0] == wall
                exact = analytic.wall_shear_rate(case, wall, 1.0)
                errs[(wall, key)].append(np.nanmean(res["shear_rate"].values[0][sel]) / exact - 1)
    for wall in ("bottom", "top"):
        rms = {k: np.sqrt(np.mean(np.square(errs[(wall, k)]))) for k in keys}
        best = min(rms[k] for k in FACTORS)
        print(method, wall, {k: round(100 * v, 3) for k, v in rms.items()})
        assert rms["auto"] <= 1.2 * best


def test_auto_radius_is_reported_per_wall_and_within_bounds():
    ds = _noisy(synthetic.poiseuille_channel(20, t=1.0), 0.01, 0)
    l0 = case_of(ds)["spacing"]
    res = mpsshear.wall_shear(ds, method="compatible", radius="auto")
    assert res.attrs["radius_mode"] == "auto"
    report = json.loads(res.attrs["radius_auto"])[0]
    assert set(report) == {"bottom", "top"}
    for wall, rep in report.items():
        sel = res["body"].values[0] == wall
        used = np.unique(np.round(res["radius"].values[0][sel] / l0, 6))
        assert used.tolist() == [rep["chosen_spacings"]]  # one radius per wall, the one reported
        assert 3.6 <= rep["chosen_spacings"] <= 3.6 * 2.25 + 1e-9
        assert len(rep["mse"]) == len(FACTORS) and np.all(np.isfinite(rep["mse"]))


def test_auto_radius_on_exact_steady_flow_keeps_it_exact():
    """No noise and an exact profile: every candidate is exact, and so is the choice."""
    ds = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2, seed=1)
    for method in ("quadratic", "compatible", "paper", "weighted", "lsq2d", "linear"):
        res = mpsshear.wall_shear(ds, method=method, radius="auto")
        sel = res["body"].values[0] == "bottom"
        exact = analytic.wall_shear_rate(case_of(ds), "bottom", np.inf)
        err = np.abs(res["shear_rate"].values[0][sel] / exact - 1)
        if method in ("linear", "paper"):
            assert np.isfinite(err).any()  # the first-order baseline is not exact; paper is the paper's
        else:
            cond = res["condition"].values[0][sel]
            assert (err <= 8 * np.finfo(float).eps * (cond ** 2 + 64)).all()


def test_auto_radius_is_refused_where_it_has_no_meaning():
    ds = synthetic.poiseuille_channel(20)
    with pytest.raises(EstimatorError, match="radius='auto' is for the fit methods"):
        mpsshear.wall_shear(ds, method="wall_force", radius="auto")
    with pytest.raises(EstimatorError, match="give a length in m or 'auto'"):
        mpsshear.wall_shear(ds, radius="big")


def test_analyze_command_line_radius_auto(tmp_path, capsys):
    """``mpsshear analyze --radius auto``: exit 0, shear.nc says auto (dataset and ``radius`` attrs)."""
    import sys
    from pathlib import Path

    import xarray as xr

    from mpsshear.cli import main as cli_main

    sys.path.insert(0, str(Path(__file__).parent))
    from test_analyze import write_series

    run = write_series(tmp_path / "run", [_noisy(synthetic.poiseuille_channel(20, t=1.0), 0.01, 0)])
    out = tmp_path / "out"
    code = cli_main(["analyze", str(run), "--out", str(out), "--quiet", "--no-figures", "--method", "compatible",
                     "--radius", "auto"])
    assert code == 0, capsys.readouterr().err
    with xr.open_dataset(out / "shear.nc") as res:
        assert res.attrs["radius_mode"] == "auto" and res["radius"].attrs["radius_mode"] == "auto"
        report = json.loads(res.attrs["radius_auto"])[0]
        assert set(report) == {"bottom", "top"}
        l0 = 0.2 / 20
        for wall, rep in report.items():
            sel = res["wall_body"].values[0] == wall
            assert np.unique(np.round(res["radius"].values[0][sel] / l0, 6)).tolist() == [rep["chosen_spacings"]]
    with pytest.raises(SystemExit) as exit_:  # argparse's own exit for a bad flag value: status 2, one line
        cli_main(["analyze", str(run), "--out", str(out), "--radius", "big"])
    assert exit_.value.code == 2
    assert "--radius: 'big': give a positive length in m, e.g. 0.036, or auto" in capsys.readouterr().err
