"""End-to-end tests of the reference solver: output read back by mpsshear, accuracy against the
start-up analytic solutions, closed-domain pressure, resume, blow-up handling, bad input."""

import json
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import reference_solver as rs
from reference_solver.scenes import BUILDERS, SCENES, SCHEME_DEFAULTS
from reference_solver.solver import Simulation

mpsshear = pytest.importorskip("mpsshear")
from mpsshear import analytic  # noqa: E402


def relative_l2(ds, k):
    """Relative L2 error of the fluid velocity vectors of snapshot k against the case's reference."""
    case = json.loads(ds.attrs["case"])
    fluid = ds.kind.values[k] == 0
    x, v = ds.position.values[k][fluid], ds.velocity.values[k][fluid]
    exact = analytic.velocity(case, x, float(ds.time.values[k]))
    return float(np.linalg.norm(v - exact) / np.linalg.norm(exact))


def test_poiseuille_end_to_end_read_back_by_mpsshear(tmp_path):
    out = rs.run_scene("poiseuille", resolution=8, t_end=0.2, dt_out=0.1, out_dir=tmp_path / "p", progress=False)
    ds = mpsshear.open_series(out)
    np.testing.assert_allclose(ds.time.values, [0.0, 0.1, 0.2], atol=1e-12)
    kind = ds.kind.values[0]
    ncol = int(np.ceil(3 * 2.1))
    assert [(kind == k).sum() for k in (0, 1, 2)] == [7 * ncol, 2 * ncol, 4 * ncol]
    case = mpsshear.case.load_case(out / "case.json")
    assert case["reference"]["flow"] == "poiseuille" and case["reference"]["accel"] == 0.5
    assert case["kinds"] == {"field": "kind", "fluid": [0], "wall": [1], "dummy": [2]}
    assert case["periodic"]["x"] == pytest.approx([0.0, ncol * 0.2 / 8])
    # wall rows lie on the declared surfaces y = 0 and y = H; fluid strictly between
    y = ds.position.values[-1][:, 1]
    np.testing.assert_allclose(np.sort(np.unique(np.round(y[kind == 1], 12))), [0.0, 0.2], atol=1e-12)
    assert y[kind == 0].min() > 0.0 and y[kind == 0].max() < 0.2
    assert relative_l2(ds, 2) < 0.03  # resolution 8 only
    names = [d.get("file") for d in ET.parse(out / "poiseuille.pvd").getroot().iter("DataSet")]
    assert names == ["poiseuille_0000.vtu", "poiseuille_0001.vtu", "poiseuille_0002.vtu"]


def test_taylor_couette_inner_wall_rotates_rigidly_outer_stays(tmp_path):
    omega, t_end = 5.0, 0.1
    out = rs.run_scene("taylor_couette", resolution=6, t_end=t_end, dt_out=0.05, out_dir=tmp_path / "tc", progress=False)
    ds = mpsshear.open_series(out)
    case = mpsshear.case.load_case(out / "case.json")
    assert [w["name"] for w in case["walls"]] == ["inner", "outer"]
    assert case["walls"][0]["motion"]["angular_velocity"] == omega
    x0, x1 = ds.position.values[0], ds.position.values[-1]
    kind = ds.kind.values[0]
    r0 = np.linalg.norm(x0, axis=1)
    inner = (kind == 1) & (r0 < 0.09)
    outer = (kind == 1) & (r0 > 0.09)
    np.testing.assert_allclose(r0[inner], 0.05, rtol=1e-12)
    np.testing.assert_allclose(r0[outer], 0.125, rtol=1e-12)
    turned = np.angle((x1[inner, 0] + 1j * x1[inner, 1]) / (x0[inner, 0] + 1j * x0[inner, 1]))
    np.testing.assert_allclose(turned, omega * t_end, atol=1e-12)
    np.testing.assert_allclose(x1[outer], x0[outer], atol=1e-15)
    v_inner = ds.velocity.values[-1][inner]
    np.testing.assert_allclose(np.linalg.norm(v_inner, axis=1), omega * 0.05, rtol=1e-12)


def test_poiseuille_accuracy_resolution_20(tmp_path):
    """Issue 4, item 5: resolution 20, a = 0.5: relative L2 velocity error <= 2 % at t = 1 s."""
    out = rs.run_scene("poiseuille", resolution=20, params={"accel": 0.5}, t_end=1.0, dt_out=0.25, out_dir=tmp_path / "p20", progress=False)
    ds = mpsshear.open_series(out)
    assert float(ds.time.values[-1]) == pytest.approx(1.0)
    errors = [relative_l2(ds, k) for k in range(1, ds.sizes["time"])]
    assert errors[-1] <= 0.02
    assert max(errors) <= 0.02  # and at every snapshot on the way


def test_taylor_couette_accuracy_resolution_15(tmp_path):
    """Issue 4, item 5: resolution 15, omega = 5: relative L2 velocity error <= 2 % at t = 0.5 s."""
    out = rs.run_scene("taylor_couette", resolution=15, params={"omega": 5.0}, t_end=0.5, dt_out=0.25, out_dir=tmp_path / "tc15", progress=False)
    ds = mpsshear.open_series(out)
    assert float(ds.time.values[-1]) == pytest.approx(0.5)
    assert relative_l2(ds, ds.sizes["time"] - 1) <= 0.02


@pytest.mark.parametrize("closure", ["project", "compressibility"])
def test_closed_domain_pressure_stays_bounded_over_a_long_run(closure):
    """Couette is closed across the channel (no free surface): the pure-Neumann PPE must not drift.

    1500+ steps; the exact pressure is uniform, so after the start-up transient the pressure
    spread must stay well below the dynamic pressure rho U^2 and must not grow."""
    options = dict(SCHEME_DEFAULTS, closure=closure)
    scene = BUILDERS["couette"](8, dict(SCENES["couette"]["params"]), 2.1)
    sim = Simulation(scene, options)
    record = []
    while sim.t < 16.0:
        sim.step(sim.time_step())
        assert sim.check() is None
        p = sim.pressure[sim.fluid]
        record.append((np.abs(p).max(), p.max() - p.min()))
    record = np.array(record)
    n = len(record)
    assert n > 1500
    first, second = record[n // 4 : n // 2], record[n // 2 :]
    rho_u2 = scene.density * 0.5**2
    assert second[:, 1].max() <= 1.5 * first[:, 1].max()  # no growth of the spread
    assert second[:, 1].max() < 0.1 * rho_u2
    if closure == "project":  # zero-mean level: the magnitude itself is bounded by the spread
        assert second[:, 0].max() < 0.1 * rho_u2
    else:  # the compressibility level follows the mean density error, bounded but not small
        assert second[:, 0].max() <= 1.5 * first[:, 0].max()


def test_resume_continues_the_same_run(tmp_path):
    whole = rs.run_scene("couette", resolution=8, t_end=0.4, dt_out=0.1, out_dir=tmp_path / "whole", progress=False)
    part = tmp_path / "part"
    rs.run_scene("couette", resolution=8, t_end=0.2, dt_out=0.1, out_dir=part, progress=False)
    rs.run_scene("couette", resolution=8, t_end=0.4, dt_out=0.1, out_dir=part, resume=True, progress=False)
    a, b = mpsshear.open_series(whole), mpsshear.open_series(part)
    np.testing.assert_allclose(b.time.values, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-12)
    np.testing.assert_allclose(b.velocity.values, a.velocity.values, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.position.values, a.position.values, rtol=0, atol=1e-12)
    with pytest.raises(rs.SolverError, match=r"^cannot resume: .*solver.json records other settings"):
        rs.run_scene("couette", resolution=8, params={"speed": 1.0}, t_end=0.5, dt_out=0.1, out_dir=part, resume=True, progress=False)


def test_resume_of_a_run_recorded_before_an_option_existed(tmp_path):
    """A solver.json written before a scheme option was added (here: without the projection
    options) resumes: the missing options are taken at their defaults, how that code behaved;
    an option recorded with another value is still refused."""
    import json

    part = tmp_path / "old"
    rs.run_scene("couette", resolution=8, t_end=0.2, dt_out=0.1, out_dir=part, progress=False)
    path = part / "solver.json"
    settings = json.loads(path.read_text())
    for key in [k for k in settings["scheme"] if k.startswith("exact_") or k == "projection"]:
        del settings["scheme"][key]
    path.write_text(json.dumps(settings))
    rs.run_scene("couette", resolution=8, t_end=0.3, dt_out=0.1, out_dir=part, resume=True, progress=False)
    assert mpsshear.open_series(part).sizes["time"] == 4
    settings["scheme"]["gamma"] = 0.01
    path.write_text(json.dumps(settings))
    with pytest.raises(rs.SolverError, match=r"^cannot resume: .*solver.json records other settings"):
        rs.run_scene("couette", resolution=8, t_end=0.4, dt_out=0.1, out_dir=part, resume=True, progress=False)


def test_a_solver_json_from_before_remeshing_resumes_only_without_remeshing(tmp_path):
    """A record without the remesh options was made by code that never remeshed: a paper-scheme run
    (remeshing off) resumes; a run resumed with the remeshing default is refused, not mixed."""
    import json

    for params, resumes in (({"scheme": "paper"}, True), ({}, False)):
        part = tmp_path / ("paper" if params else "default")
        rs.run_scene("couette", resolution=8, params=params, t_end=0.2, dt_out=0.1, out_dir=part, progress=False)
        path = part / "solver.json"
        settings = json.loads(path.read_text())
        for key in ("remesh", "remesh_disorder", "remesh_transfer"):
            del settings["scheme"][key]
        path.write_text(json.dumps(settings))
        if resumes:
            rs.run_scene("couette", resolution=8, params=params, t_end=0.3, dt_out=0.1, out_dir=part, resume=True,
                         progress=False)
            assert mpsshear.open_series(part).sizes["time"] == 4
        else:
            with pytest.raises(rs.SolverError, match=r"^cannot resume: .*solver.json records other settings"):
                rs.run_scene("couette", resolution=8, params=params, t_end=0.3, dt_out=0.1, out_dir=part,
                             resume=True, progress=False)


PRE_REMESH = {"gradient_at_start": False, "residual_min": False, "repulsion": 1.0, "corrective_divergence": False,
              "remesh_disorder": 0.0}


def test_blow_up_stops_with_time_and_cause_and_keeps_snapshots(tmp_path):
    out = tmp_path / "blow"
    # an explicit-viscosity step 9x past its stability limit: the run must stop, not print numbers
    with pytest.raises(rs.SolverError) as info:
        # (the scheme before remeshing: the default now meets a singular pressure equation first, a separate error)
        rs.run_scene("couette", resolution=8, params={"diffusion": 3.0, "courant": 100.0, **PRE_REMESH}, t_end=20.0,
                     dt_out=1.0, out_dir=out, progress=False)
    message = str(info.value)
    assert message.startswith("couette: the run blew up at t = 2 s: ")
    assert "crossed a wall" in message or "NaN" in message or "speed" in message or "number density" in message
    assert f"the snapshots up to t = 1 s are kept in {out}" in message
    assert "\n" not in message
    ds = mpsshear.open_series(out)
    np.testing.assert_allclose(ds.time.values, [0.0, 1.0])
    assert np.isfinite(ds.velocity.values).all()


def test_velocity_limit_names_the_speed_and_the_limit(tmp_path):
    with pytest.raises(rs.SolverError, match=r"the fluid speed reached [0-9.e-]+ m/s, above the limit 0.005 m/s \(0.01 x the characteristic 0.5 m/s\)"):
        rs.run_scene("couette", resolution=8, params={"velocity_limit": 0.01}, t_end=1.0, dt_out=0.05, out_dir=tmp_path / "v", progress=False)


def test_time_step_is_the_smallest_of_the_stated_limits():
    scene = BUILDERS["poiseuille"](20, dict(SCENES["poiseuille"]["params"]), 2.1)
    sim = Simulation(scene, dict(SCHEME_DEFAULTS))
    l0, nu = 0.01, 1.412 / 1260.0
    assert sim.time_step() == pytest.approx(min(0.2 * l0**2 / nu, 0.25 * np.sqrt(l0 / 0.5)))
    sim.vel[sim.fluid, 0] = 3.0
    assert sim.time_step() == pytest.approx(0.2 * l0 / 3.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(scene="pipe"), "scene 'pipe' is unknown: use one of poiseuille, couette, taylor_couette, stokes_first, cylinder_array."),
        (dict(params={"acel": 1}), "poiseuille: parameter 'acel' is unknown: use one of "),
        (dict(params={"accel": "fast"}), "poiseuille: parameter accel='fast' is not a finite number: give --param accel=<number>."),
        (dict(params={"source": "magic"}), "poiseuille: parameter source='magic' is unknown: use one of standard, mixed, divergence."),
        (dict(params={"courant": -1}), "poiseuille: parameter courant=-1 is out of range: give a positive --param courant."),
        (dict(resolution=20.5), "poiseuille: resolution 20.5 must be a whole number >= 4 (rows across the channel): give --resolution 20, for example."),
        (dict(t_end=-1.0), "poiseuille: --t-end -1.0 must be a positive time in seconds."),
        (dict(params={"height": 0}), "poiseuille: parameter height=0.0 must be positive: give --param height=<positive number>."),
    ],
)
def test_bad_input_is_one_clear_sentence_and_writes_nothing(tmp_path, kwargs, message):
    scene = kwargs.pop("scene", "poiseuille")
    with pytest.raises(rs.SolverError) as info:
        rs.run_scene(scene, out_dir=tmp_path / "x", progress=False, **kwargs)
    assert str(info.value).startswith(message)
    assert not (tmp_path / "x").exists()


def test_command_lines_print_one_line_and_exit_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "reference_solver", "couette", "--param", "speed=oops", "--out", str(tmp_path / "c")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr == "reference_solver: error: couette: parameter speed='oops' is not a finite number: give --param speed=<number>.\n"
    from mpsshear.cli import main

    assert main(["run", "couette", "--resolution", "8", "--t-end", "0.1", "--dt-out", "0.1", "--quiet", "--out", str(tmp_path / "ok")]) == 0
    assert (tmp_path / "ok" / "couette_0001.vtu").exists()
    assert main(["run", "couette", "--param", "nope=1", "--out", str(tmp_path / "bad")]) == 2


def test_paper_scheme_is_available_and_recorded(tmp_path):
    out = rs.run_scene("poiseuille", resolution=8, params={"scheme": "paper"}, t_end=0.1, dt_out=0.1, out_dir=tmp_path / "paper", progress=False)
    settings = json.loads((out / "solver.json").read_text())
    for key, value in rs.PAPER_SCHEME.items():
        assert settings["scheme"][key] == value
    assert relative_l2(mpsshear.open_series(out), 1) < 0.05


def test_stokes_first_plate_slides_and_the_layer_matches_erfc(tmp_path):
    speed, t_end = 0.5, 0.5
    out = rs.run_scene("stokes_first", t_end=t_end, dt_out=0.25, out_dir=tmp_path / "s", progress=False)
    ds = mpsshear.open_series(out)
    case = mpsshear.case.load_case(out / "case.json")
    assert [w["name"] for w in case["walls"]] == ["plate", "top"]
    assert case["walls"][0]["motion"]["velocity"] == [speed, 0.0]
    kind = ds.kind.values[0]
    plate = (kind == 1) & (ds.position.values[0][:, 1] < 0.1)
    length = case["periodic"]["x"][1]
    shift = np.mod(ds.position.values[-1][plate, 0] - ds.position.values[0][plate, 0], length)
    np.testing.assert_allclose(shift, np.mod(speed * t_end, length), atol=1e-12)
    np.testing.assert_allclose(ds.velocity.values[-1][plate], [[speed, 0.0]] * plate.sum(), atol=1e-14)
    assert relative_l2(ds, ds.sizes["time"] - 1) < 0.02


def test_couette_linear_profile_develops(tmp_path):
    out = rs.run_scene("couette", resolution=10, t_end=4.0, dt_out=2.0, out_dir=tmp_path / "c", progress=False)
    assert relative_l2(mpsshear.open_series(out), 2) < 0.02


def test_particle_shifting_lowers_the_disorder_and_keeps_the_accuracy(tmp_path):
    spread, error = {}, {}
    for a in (0.0, 2.0):
        out = rs.run_scene("poiseuille", params={"shifting": a}, t_end=1.0, dt_out=1.0, out_dir=tmp_path / f"s{a}", progress=False)
        ds = mpsshear.open_series(out)
        fluid = ds.kind.values[-1] == 0
        spread[a] = np.std(ds.number_density.values[-1][fluid] / ds.number_density.values[0][fluid])
        error[a] = relative_l2(ds, 1)
    assert spread[2.0] < 0.7 * spread[0.0]
    assert error[2.0] < 0.02
