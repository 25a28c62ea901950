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
    candidate radii (measured with 32 draws: quadratic 1.00 / 1.00, compatible 1.01 / 1.07 on bottom /
    top; at 3 % noise quadratic 1.00 / 1.00, compatible 1.16 / 1.31, not asserted)."""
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


def _wall_mean_errors(ds0, case, t, walls, method, level, seeds):
    """rms over noise draws of the wall-mean relative error, per wall and per radius key ('auto', factors)."""
    base = method_module(method).DEFAULT_RADIUS
    keys = ["auto"] + list(FACTORS)
    errs = {(w, k): [] for w in walls for k in keys}
    for seed in seeds:
        ds = _noisy(ds0, level, seed)
        for key in keys:
            kw = {"radius": "auto"} if key == "auto" else {"radius_spacings": base * key}
            res = mpsshear.wall_shear(ds, method=method, **kw)
            for wall in walls:
                sel = res["body"].values[0] == wall
                errs[(wall, key)].append(np.nanmean(res["shear_rate"].values[0][sel])
                                         / analytic.wall_shear_rate(case, wall, t) - 1)
    return {w: {k: float(np.sqrt(np.mean(np.square(errs[(w, k)])))) for k in keys} for w in walls}


@pytest.mark.slow
@pytest.mark.parametrize("method", ["compatible", "quadratic"])
@pytest.mark.parametrize("level", [0.01, 0.03])
def test_auto_radius_on_taylor_couette_is_near_the_best_fixed_radius(method, level):
    """Start-up Taylor-Couette (resolution 15, t = 0.5 s, rings), 1 % and 3 % velocity noise (of the
    largest speed), 32 noise draws: on both walls the rms over draws of the wall-mean error with
    radius="auto" is within 1.2x of the best fixed candidate (the issue's bound). Measured (inner / outer):
    compatible 1.09 / 1.08 at 1 %, 1.18 / 1.00 at 3 %; quadratic 1.00 / 1.00 and 1.19 / 1.00. With 24
    draws compatible's inner wall at 3 % is 1.24: the ratio's own sampling error is about 0.05; with 8
    the best of six noisy rms values is biased low (the previous session's 1.26 / 1.9). Not everywhere
    within 1.2x: at 3 % noise the jittered annulus (1.30, quadratic inner), resolution 20 at t = 1.5 s
    (1.28) and the lattice channel (1.31, compatible top) exceed it (auto_radius docstring)."""
    ds0 = synthetic.taylor_couette_annulus(15, t=0.5)
    rms = _wall_mean_errors(ds0, case_of(ds0), 0.5, ("inner", "outer"), method, level, range(32))
    for wall, r in rms.items():
        best = min(r[k] for k in FACTORS)
        assert r["auto"] <= 1.2 * best, (wall, {k: round(100 * v, 3) for k, v in r.items()})


def test_mean_slope_weights_are_the_fit_itself():
    """The wall-mean slope is linear in the fluid velocities (profile.mean_weights): a velocity
    perturbation along each fluid particle's tangent moves the wall-mean slope of compatible's cylinder
    fit by exactly sum_j W_j delta_j (no known term on a cylinder at constant rotation), to round-off."""
    from mpsshear.estimators import compatible
    from mpsshear.estimators.profile import mean_weights
    from mpsshear.estimators.scene import build_scene
    from mpsshear.neighbors import make_box

    ds = synthetic.taylor_couette_annulus(15, t=0.5)
    case = case_of(ds)
    h = case["spacing"]
    snap = ds.isel(time=0)
    scene = build_scene(snap["position"].values, snap["velocity"].values, snap["kind"].values, case, spacing=h,
                        box=make_box(case.get("periodic"), 2), search_radius=5 * h, wall_offset=0.0, source="test")
    inner = np.flatnonzero(scene.body == [b.name for b in scene.bodies].index("inner"))
    spec = compatible.spec_for(known=np.zeros((scene.n_walls, 1)))
    radius = np.full(len(inner), 3.6 * h)
    weights, sigma2 = mean_weights(scene, spec, inner, radius)
    assert np.isfinite(sigma2).all() and weights.shape == (len(scene.fluid_velocity),)
    from mpsshear.estimators.profile import fit_once

    before = fit_once(scene, spec, inner, radius)["shear_rate"][:, 0].mean()
    rng = np.random.default_rng(3)
    delta = 1e-3 * rng.standard_normal(len(scene.fluid_velocity))  # [m/s] along the tangent t = (n_y, -n_x)
    rel = scene.fluid_position - np.asarray(case["reference"]["center"])
    normal = rel / np.linalg.norm(rel, axis=1)[:, None]  # the inner wall's normal (into the fluid) there
    scene.fluid_velocity = scene.fluid_velocity + delta[:, None] * np.column_stack([normal[:, 1], -normal[:, 0]])
    after = fit_once(scene, spec, inner, radius)["shear_rate"][:, 0].mean()
    change = float(weights @ delta)
    assert abs(change) > 1e3 * np.finfo(float).eps * abs(before)
    assert after - before == pytest.approx(change, rel=1e-9)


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
