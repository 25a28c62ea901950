"""Solver feasibility (issue 13, item 4) and the stored wall velocity (issue 12): a run whose
estimated cost is beyond the limits is refused in one line before anything is built; progress
lines on a stderr that is not a terminal; a singular pressure equation is one line naming the
likely cause; the rotating wall's stored velocity matches its stored position."""

import json
import subprocess
import sys

import numpy as np
import pytest

import reference_solver as rs
from reference_solver import feasibility, run
from reference_solver.run import split_params


def refused(scene, steps, particles, dt, by, t_end, cpu, limits, fixes):
    return (f"{scene}: this run would take about {steps} time steps of {particles} particles (dt = {dt} s, set by {by}, "
            f"to t = {t_end} s), about {cpu} of CPU at 3.5 us per particle-step, beyond {limits}: {fixes}, or give --force "
            "to run it anyway.")


# the three inputs of the review (issue 13) that ran for hours without a word, and Taylor-Couette omega = 1e6
CASES = [
    (["poiseuille", "--param", "accel=1e9"],
     refused("poiseuille", "500,000,000,000", "175", "2e-12", "the Courant limit at the speed scale 1e+09 m/s", "1",
             "8.51e+04 h", "the limits of 1,000,000 steps and 2e+09 particle-steps", "lower --param accel or shorten --t-end")),
    (["couette", "--param", "speed=1e4"],
     refused("couette", "5,000,000", "175", "2e-07", "the Courant limit at the speed scale 1e+04 m/s", "1", "51 min",
             "the limit of 1,000,000 steps", "lower --param speed or shorten --t-end")),
    (["poiseuille", "--resolution", "1e5"],
     refused("poiseuille", "1,400,793,651", "700,035", "7.14e-10", "the diffusion limit", "1", "9.53e+05 h",
             "the limits of 1,000,000 steps and 2e+09 particle-steps", "coarsen --resolution or shorten --t-end")),
    (["taylor_couette", "--param", "omega=1e6"],
     refused("taylor_couette", "25,000,000", "2,200", "2e-08", "the Courant limit at the speed scale 5e+04 m/s", "0.5",
             "53.5 h", "the limits of 1,000,000 steps and 2e+09 particle-steps", "lower --param omega or shorten --t-end")),
]


@pytest.mark.parametrize("argv, message", CASES)
def test_an_infeasible_run_is_refused_in_one_line_with_exit_2(tmp_path, capsys, argv, message):
    from mpsshear.cli import main

    out = tmp_path / "run"
    assert main(["run", *argv, "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"mpsshear run: error: {message}\n"
    assert not out.exists()


def test_the_stand_alone_command_refuses_too():
    proc = subprocess.run([sys.executable, "-m", "reference_solver", *CASES[1][0], "--out", "unused"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr == f"reference_solver: error: {CASES[1][1]}\n"


def test_the_estimate_follows_the_solvers_time_step_rule():
    scene_p, scheme = split_params("poiseuille", {"accel": 10.0})
    est = feasibility.estimate("poiseuille", 40, scene_p, scheme, 4.0, 0.1)
    # the speed scale is min(a t_end, steady a H^2 / (8 nu)) = min(40, 44.6) m/s; dt = 0.2 l0 / U
    assert est.speed == pytest.approx(40.0)
    assert est.dt == pytest.approx(0.2 * 0.005 / 40.0)
    assert (est.particles, est.steps) == (7 * 45, 160_000)
    scene_p, scheme = split_params("taylor_couette", {"omega": 50.0})
    est = feasibility.estimate("taylor_couette", 40, scene_p, scheme, 1.0, 0.05)
    built = rs.scenes.BUILDERS["taylor_couette"](40, scene_p, 2.1)
    assert est.particles == len(built.kind) == 13194
    assert est.steps == 6667  # dt = 0.2 dr / (omega R1) = 1.5e-4 s


def test_force_runs_what_the_limit_refuses(tmp_path, monkeypatch):
    monkeypatch.setitem(feasibility.LIMITS, "steps", 10)
    with pytest.raises(rs.SolverError, match=r"^couette: this run would take about 20 time steps of 91 particles"):
        rs.run_scene("couette", resolution=8, t_end=0.2, dt_out=0.1, out_dir=tmp_path / "a", progress=False)
    out = rs.run_scene("couette", resolution=8, t_end=0.2, dt_out=0.1, out_dir=tmp_path / "b", progress=False, force=True)
    assert (out / "couette_0002.vtu").is_file()


def test_progress_lines_on_a_stderr_that_is_not_a_terminal(tmp_path, monkeypatch, capsys):
    ticks = iter(range(0, 10**6, 3))  # a clock that advances 3 s per reading: a line every other step
    monkeypatch.setattr(run, "_clock", lambda: float(next(ticks)))
    rs.run_scene("couette", resolution=8, t_end=0.2, dt_out=0.1, out_dir=tmp_path / "c", progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) >= 5
    assert lines[0].startswith("couette: t = ") and ", 2 steps, 6 s elapsed, about " in lines[0] and lines[0].endswith(" s left")
    rs.run_scene("couette", resolution=8, t_end=0.2, dt_out=0.1, out_dir=tmp_path / "q", progress=False)
    assert capsys.readouterr().err == ""


def test_a_singular_pressure_equation_is_one_line_naming_the_likely_cause(tmp_path):
    # omega = 1e6 with the Courant limit lifted: the first step throws the fluid out of reach
    with pytest.raises(rs.SolverError) as info:
        rs.run_scene("taylor_couette", resolution=6, params={"omega": 1e6, "courant": 1e4}, t_end=0.05, dt_out=0.05,
                     out_dir=tmp_path / "s", progress=False, force=True)
    assert str(info.value) == (
        "taylor_couette: the pressure equation became singular at t = 0 s (dt = 0.0025 s; SuperLU: Factor is exactly "
        f"singular): the snapshots up to t = 0 s are kept in {tmp_path / 's'}; likely cause: particles isolated from their "
        "neighbours by a step too long for the speed (lower --param courant, now 10000) or a speed the resolution cannot "
        "carry (lower it or raise --resolution).")


def test_the_rotating_walls_stored_velocity_matches_its_stored_position(tmp_path):
    omega = 5.0
    out = rs.run_scene("taylor_couette", resolution=6, params={"omega": omega}, t_end=0.02, dt_out=0.01,
                       out_dir=tmp_path / "tc", progress=False)
    import mpsshear

    ds = mpsshear.open_series(out)
    kind = ds.kind.values[0]
    for k in range(ds.sizes["time"]):
        x, v = ds.position.values[k][:, :2], ds.velocity.values[k][:, :2]
        inner = (kind == 1) & (np.linalg.norm(x, axis=1) < 0.09)
        expected = omega * np.stack([-x[inner, 1], x[inner, 0]], axis=1)  # omega x (x - c), c = 0
        np.testing.assert_allclose(v[inner], expected, rtol=0, atol=4 * np.finfo(float).eps * omega * 0.05)


def test_case_json_carries_the_body_force(tmp_path):
    out = rs.run_scene("poiseuille", resolution=8, params={"accel": 2.0}, t_end=0.05, dt_out=0.05,
                       out_dir=tmp_path / "p", progress=False)
    assert json.loads((out / "case.json").read_text())["body_force"] == [2.0, 0.0]
    out = rs.run_scene("couette", resolution=8, t_end=0.05, dt_out=0.05, out_dir=tmp_path / "c", progress=False)
    assert json.loads((out / "case.json").read_text())["body_force"] == [0.0, 0.0]
