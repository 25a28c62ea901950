"""Figures (matplotlib, off-screen) and the crash-safe pyvista probe and render."""

import numpy as np
import pandas as pd
import pytest
from matplotlib import image

from mpsshear import synthetic
from mpsshear.datamodel import case_of
from mpsshear.report import atomic, figures, markdown, render


def _png_ok(path):
    pixels = image.imread(path)
    return pixels.shape[0] > 150 and pixels.shape[1] > 150 and pixels[..., :3].std() > 0.05


def test_profile_figures_for_plane_and_annular_flows(tmp_path):
    pois = [synthetic.poiseuille_channel(20, accel=0.5, t=t, layout="jittered", jitter=0.1) for t in (0.5, 2.0)]
    tc = [synthetic.taylor_couette_annulus(15, omega=5.0, t=t) for t in (0.1, 0.5)]
    atomic.save_figure(tmp_path / "p.png", figures.velocity_profile_figure(pois, case_of(pois[0])))
    atomic.save_figure(tmp_path / "tc.png", figures.velocity_profile_figure(tc, case_of(tc[0])))
    atomic.save_figure(tmp_path / "map.png", figures.particle_map_figure(tc[1], None))
    assert all(_png_ok(tmp_path / n) for n in ("p.png", "tc.png", "map.png"))


def test_profile_coordinates_are_polar_for_taylor_couette():
    ds = synthetic.taylor_couette_annulus(15, omega=5.0, t=0.5)
    snap = ds.isel(time=0)
    fluid = snap["kind"].values == 0
    r, u, labels = figures.profile_coordinates(snap["position"].values[fluid], snap["velocity"].values[fluid], case_of(ds))
    assert labels == ("r [m]", "u_theta [m/s]")
    np.testing.assert_allclose(r, np.linalg.norm(snap["position"].values[fluid], axis=1))
    speed = np.linalg.norm(snap["velocity"].values[fluid], axis=1)
    np.testing.assert_allclose(np.abs(u), speed, rtol=1e-9, atol=1e-12)  # purely azimuthal flow


def test_wall_coordinate_is_an_angle_on_cylinders_and_a_distance_on_planes():
    case = {"walls": [{"name": "inner", "surface": {"cylinder": {"center": [1.0, 0.0], "radius": 0.5}}}]}
    pos = np.array([[1.5, 0.0], [1.0, 0.5], [0.5, 0.0]])
    angle, label = figures.wall_coordinate(pos, case, "inner")
    np.testing.assert_allclose(angle, [0.0, 90.0, 180.0])
    along, label = figures.wall_coordinate(np.array([[0.0, 0.2], [0.3, 0.2], [0.1, 0.2]]), None, "bottom")
    np.testing.assert_allclose(along - along.min(), [0.0, 0.3, 0.1])


def test_key_errors_skip_the_start_up_where_the_analytic_value_is_tiny():
    errors = pd.DataFrame({"time": [0.0, 0.1, 1.0, 2.0], "body": "w", "quantity": "wall_shear_stress",
                           "analytic": [0.0, 0.05, 1.0, 2.0], "estimate": [0.0, 0.5, 1.1, 2.0],
                           "relative_error": [np.nan, 9.0, 0.1, 0.0], "units": "Pa"})
    row = markdown.key_errors(errors).iloc[0]
    assert row["relative error (last)"] == 0.0
    assert (row["analytic [Pa]"], row["estimate [Pa]"]) == (2.0, 2.0)
    assert row["max rel. error"] == pytest.approx(0.1)  # the 900 % at t = 0.1 s (|analytic| < 10 % of max) is left out
    assert row["median rel. error"] == pytest.approx(0.05)


def test_a_crashing_probe_costs_a_figure_not_the_job(tmp_path, monkeypatch):
    monkeypatch.setattr(render, "_probe_result", None)
    monkeypatch.setattr(render, "_PROBE_CODE", "import os; os.abort()")
    monkeypatch.delenv("MPSSHEAR_PYVISTA", raising=False)
    ok, reason = render.probe()
    assert ok is False and "signal" in reason
    path, why = render.render_particles_safe(tmp_path / "r.png", np.zeros((3, 2)), np.zeros(3), np.zeros((1, 2)),
                                             np.zeros(1))
    assert path is None and why == reason
    assert not list(tmp_path.iterdir())


def test_renders_can_be_turned_off(monkeypatch):
    monkeypatch.setattr(render, "_probe_result", None)
    monkeypatch.setenv("MPSSHEAR_PYVISTA", "0")
    assert render.probe() == (False, "pyvista renders turned off by MPSSHEAR_PYVISTA=0")


def test_render_of_2d_and_3d_particles_where_the_machine_can(tmp_path, monkeypatch):
    monkeypatch.setattr(render, "_probe_result", None)
    monkeypatch.delenv("MPSSHEAR_PYVISTA", raising=False)
    ok, reason = render.probe()
    if not ok:
        pytest.skip(f"no off-screen rendering here: {reason}")
    ds = synthetic.poiseuille_channel(10, accel=0.5, t=1.0, dimension=3, depth_layers=3)
    snap = ds.isel(time=0)
    kind = snap["kind"].values
    pos, vel = snap["position"].values, snap["velocity"].values
    path, why = render.render_particles_safe(tmp_path / "r3.png", pos[kind == 0], np.linalg.norm(vel[kind == 0], axis=1),
                                             pos[kind == 1], pos[kind == 1][:, 0], title="3D")
    assert why == "ok" and _png_ok(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r3.png"]


def test_report_shows_n_a_for_the_drag_of_a_wall_whose_estimates_all_failed():
    import mpsshear
    from mpsshear import synthetic
    from mpsshear.analysis.combine import merge_totals
    from mpsshear.analysis.tables import summary_table
    from mpsshear.estimators import status as st
    from mpsshear.report.markdown import analysis_report

    res = mpsshear.wall_shear(synthetic.poiseuille_channel(10))
    res["status"].values[res["body"].values == "top"] = st.RANK_DEFICIENT
    merged = merge_totals(res, mpsshear.drag(res))
    summary = summary_table(merged)
    text = analysis_report(facts={"path": "x"}, result=merged, summary=summary, errors=None, figures=[], notes=[],
                           case=None)
    top_row = next(line for line in text.splitlines() if line.startswith("| top |"))
    assert top_row.split(" | ")[-3:] == ["n/a", "n/a", "n/a |"]  # drag_force_x, drag_force_y, torque


def _channel_with_outliers(strip_length=None):
    """A steady lattice channel and its wall shear, two wall particles per wall given 20 times the
    wall stress (as the slab-end fits of SPlisHSPlasH: about +-7e4 Pa against 4905 Pa)."""
    import mpsshear

    ds = synthetic.poiseuille_channel(20, accel=0.5, strip_length=strip_length)
    res = mpsshear.wall_shear(ds)
    tau = res["wall_shear_stress"].values[0]
    wall_value = float(np.abs(tau).max())
    for body in ("bottom", "top"):
        where = np.flatnonzero(res["body"].values == body)[:2]
        tau[where] *= 20.0
    return ds, res, wall_value


def test_stress_colour_range_ignores_a_few_outliers_and_says_so():
    from mpsshear.report.colour_range import stress_range

    rng = np.random.default_rng(0)
    wall = np.concatenate([rng.normal(4905, 500, 150), -rng.normal(4905, 500, 150)])
    plain = stress_range(wall)
    assert plain.clipped == 0 and plain.limit == pytest.approx(np.abs(wall).max())
    assert plain.label() == "wall shear stress [Pa]"
    spiked = stress_range(np.concatenate([wall, [7.3e4, -7.3e4, 4.8e4, -4.8e4]]))
    assert 4905 < spiked.limit < 2 * 4905 and spiked.clipped == 4 and spiked.largest == 7.3e4
    assert spiked.label() == f"wall shear stress [Pa]; 4 outlier(s) up to 7.3e+04 clipped to ±{spiked.limit:.3g}"
    # a uniform wall (IQR 0) is not clipped by round-off; hard-flagged (untrusted) values do not set the range
    uniform = stress_range(np.r_[np.full(20, 33.6), 33.6 * (1 + 1e-12)])
    assert uniform.clipped == 0
    status = np.r_[np.zeros(20, int), 11]
    assert stress_range(np.r_[np.full(20, 33.6), 1e6], status).limit < 50.0
    assert stress_range(np.full(3, np.nan)).limit == 1.0


def test_particle_map_colour_range_is_robust_and_its_bars_clear_the_labels():
    ds, res, wall_value = _channel_with_outliers(strip_length=2.0)  # a long channel: 10 x its height
    fig = figures.particle_map_figure(ds, res)
    ax = fig.axes[0]
    walls = ax.collections[-1]
    vmin, vmax = walls.get_clim()
    assert vmax == -vmin and wall_value <= vmax < 1.5 * wall_value  # not the outliers' 20 x
    bars = fig.axes[1:]
    labels = [b.get_xlabel() or b.get_ylabel() for b in bars]
    assert labels == ["speed [m/s]", f"wall shear stress [Pa]; 4 outlier(s) up to {20 * wall_value:.3g} "
                                     f"clipped to ±{vmax:.3g}"]
    assert walls.colorbar.extend == "both"  # the clipped ends drawn as arrows
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    texts = [ax.xaxis.label, ax.title, *ax.get_xticklabels()]
    for bar in bars:
        box = bar.get_tightbbox(renderer)
        for text in texts:
            assert not box.overlaps(text.get_window_extent(renderer)), (bar.get_xlabel(), text.get_text())


_VIEW_CODE = """
import json, sys
import numpy as np
from mpsshear.report import render
data = dict(np.load(sys.argv[1]))
plotter = render.build_plotter(data)
points = np.vstack([render._as3d(data["position"]), render._as3d(data["wall_position"])])
print(json.dumps(render.projected_box(plotter, points).tolist()))
plotter.close()
"""


@pytest.mark.parametrize("shape", ["tall 2D", "long 2D", "3D"])
def test_render_camera_centres_the_particles_left_of_the_colour_bars(tmp_path, monkeypatch, shape):
    """The particles' box, as the camera shows it, is centred in the free part of the window (left of the
    colour bars, below the title) and inside it; before, the camera centred it in the whole window
    (the Poiseuille demo's 0.07 m wide strip sat at 700 px of 1400, 120 px from the speed bar)."""
    import json
    import subprocess
    import sys

    monkeypatch.setattr(render, "_probe_result", None)
    monkeypatch.delenv("MPSSHEAR_PYVISTA", raising=False)
    ok, reason = render.probe()
    if not ok:
        pytest.skip(f"no off-screen rendering here: {reason}")
    if shape == "3D":
        ds = synthetic.poiseuille_channel(10, accel=0.5, t=1.0, dimension=3, depth_layers=3)
    else:
        ds = synthetic.poiseuille_channel(20, accel=0.5, t=1.0, strip_length=None if shape == "tall 2D" else 3.0)
    snap = ds.isel(time=0)
    kind, pos = snap["kind"].values, snap["position"].values
    npz = tmp_path / "p.npz"
    np.savez(npz, position=pos[kind == 0], speed=np.linalg.norm(snap["velocity"].values[kind == 0], axis=1),
             wall_position=pos[kind == 1], wall_stress=pos[kind == 1][:, 0], title=np.array("t"),
             stress_limit=np.array(np.nan))
    proc = subprocess.run([sys.executable, "-c", _VIEW_CODE, str(npz)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-500:]
    x0, y0, x1, y1 = json.loads(proc.stdout.strip().splitlines()[-1])
    w, h = render.WINDOW
    rx0, ry0, rx1, ry1 = np.asarray(render.FREE_REGION) * [w, h, w, h]
    assert (x0 + x1) / 2 == pytest.approx((rx0 + rx1) / 2, abs=1.0)
    assert (y0 + y1) / 2 == pytest.approx((ry0 + ry1) / 2, abs=1.0)
    assert rx0 <= x0 and x1 <= rx1 and ry0 <= y0 and y1 <= ry1
    # the tighter direction is filled to FILL of the region
    assert max((x1 - x0) / (rx1 - rx0), (y1 - y0) / (ry1 - ry0)) == pytest.approx(render.FILL, abs=0.01)


def test_render_stress_range_is_clipped_to_the_robust_limit():
    stress = np.r_[np.full(10, 4905.0), -np.full(10, 4905.0), 7.3e4]
    assert render._stress_range(stress) == (-7.3e4, 7.3e4)
    assert render._stress_range(stress, 9.9e3) == (-9.9e3, 9.9e3)
    assert render._stress_range(np.r_[np.full(10, 30.0), 600.0], 45.0) == (30.0, 45.0)  # one sign: data range


def test_shear_along_wall_axis_ignores_a_few_outliers_and_says_so():
    """Two fits per wall at 20 times the wall's stress: the stress axis spans the wall's values (not
    the outliers'), the title counts what is off the axis; a wall without outliers keeps matplotlib's
    own range."""
    ds, res, wall_value = _channel_with_outliers()
    fig = figures.shear_along_wall_figure(res, case_of(ds))
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        assert max(abs(lo), abs(hi)) < 1.5 * wall_value, ax.get_title()
        assert ax.get_title().endswith(f"(2 outlier(s) up to {20 * wall_value:.3g} Pa off the axis)")
    import mpsshear

    plain = figures.shear_along_wall_figure(mpsshear.wall_shear(ds), case_of(ds))
    assert not any("outlier" in ax.get_title() for ax in plain.axes)


def test_shear_along_wall_legend_says_what_is_drawn():
    """A wall with no ok estimate has no "estimate (ok)" entry: its legend's title says all are
    flagged; a flag without a value says where its markers are drawn."""
    import mpsshear
    from mpsshear.estimators import status as st

    ds = synthetic.poiseuille_channel(20, accel=0.5, t=1.0)
    res = mpsshear.wall_shear(ds)
    body = res["body"].values.reshape(-1)
    status = res["status"].values[0]
    status[body == "top"] = st.BALANCE_UNKNOWN
    bottom = np.flatnonzero(body == "bottom")
    status[bottom[0]] = st.RANK_DEFICIENT
    res["wall_shear_stress"].values[0, bottom[0]] = np.nan
    fig = figures.shear_along_wall_figure(res, case_of(ds))
    legends = {ax.get_title().split(",")[0]: ax.get_legend() for ax in fig.axes}
    texts = {name: [t.get_text() for t in leg.get_texts()] for name, leg in legends.items()}
    n_bottom, n_top = len(bottom), int((body == "top").sum())
    mean_ok = float(np.mean(res["wall_shear_stress"].values[0, bottom[1:]]))
    assert texts["bottom"][:2] == [f"estimate (ok: {n_bottom - 1})",
                                   f"flagged: rank_deficient (1; no value, drawn at {mean_ok:.3g} Pa)"]
    assert legends["bottom"].get_title().get_text() == ""
    assert texts["top"][0] == f"flagged: balance_unknown ({n_top})"
    assert not any(t.startswith("estimate") for t in texts["top"])
    assert legends["top"].get_title().get_text() == f"no estimate ok: all {n_top} flagged"
