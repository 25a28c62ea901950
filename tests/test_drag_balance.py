"""The channel's momentum balance checked on the series (issue 22 item 1): at steady state the walls' total
drag along the drive equals density x body force x fluid volume; a case whose body force the particles
contradict is a warning naming the terms and both values, and a series still starting up claims nothing."""

import json
import warnings

import numpy as np
import pytest

from mpsshear import analyze, synthetic
from mpsshear.analysis import drag_balance

from test_analyze import write_series

#: late enough that the slowest mode, h^2 / (pi^2 nu) = 3.6 s for the glycerin channel, has decayed (e^-8)
STEADY_TIMES = (30.0, 40.0, 50.0)


def _analyse(folder, edit=None):
    if edit is not None:
        case = json.loads((folder / "case.json").read_text())
        edit(case)
        (folder / "case.json").write_text(json.dumps(case))
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        result = analyze(folder, write=False)
    return result, [str(w.message) for w in said]


@pytest.fixture(scope="module")
def steady_series(tmp_path_factory):
    snaps = [synthetic.poiseuille_channel(20, accel=0.5, t=t) for t in STEADY_TIMES]
    return snaps


def test_the_steady_channel_balances(steady_series, tmp_path):
    result, said = _analyse(write_series(tmp_path / "run", steady_series))
    verdict = json.loads(result.attrs["drag_balance"])
    # the exact steady drag is rho g h L: the default's drag is within its accuracy (< 0.5 %) of it
    assert verdict["status"] == "ok" and verdict["axis"] == "x"
    assert abs(verdict["ratio"] - 1.0) < 5e-3, verdict
    assert not [m for m in said if "momentum balance of the channel" in m]


def test_a_doubled_body_force_is_named_with_both_values(steady_series, tmp_path):
    def double(case):
        case["reference"]["accel"] *= 2  # the drive the default builds in (the case has no body_force of its own)

    result, said = _analyse(write_series(tmp_path / "run", steady_series), edit=double)
    verdict = json.loads(result.attrs["drag_balance"])
    assert verdict["status"] == "contradicted"
    # the wall drag stays the particles' (the per-snapshot check falls back to the plain fit): half the declared
    assert abs(verdict["ratio"] - 0.5) < 5e-3, verdict
    lines = [m for m in said if "momentum balance of the channel is contradicted" in m]
    assert len(lines) == 1 and "body force 1 (reference poiseuille accel)" in lines[0] and "0.5 times" in lines[0], said
    assert json.loads(result.attrs["warnings"]).count(lines[0]) == 1


def test_a_starting_flow_is_not_judged(tmp_path):
    # t = 0.5, 1, 1.5 s against a slowest time of 3.6 s: far from steady, so no claim either way
    snaps = [synthetic.poiseuille_channel(20, accel=0.5, t=t) for t in (0.5, 1.0, 1.5)]
    result, said = _analyse(write_series(tmp_path / "run", snaps))
    verdict = json.loads(result.attrs["drag_balance"])
    assert verdict["status"] == "not_steady" and verdict["ratio"] is None
    assert not [m for m in said if "momentum balance of the channel" in m]


def test_it_does_not_apply_without_a_body_force(steady_series, tmp_path):
    def unknown(case):
        case["body_force"] = None
        case["reference"] = None

    result, _ = _analyse(write_series(tmp_path / "run", steady_series), edit=unknown)
    assert json.loads(result.attrs["drag_balance"]) is None
    assert drag_balance.check(result, None) is None


def test_an_oscillating_drag_is_not_judged(steady_series, tmp_path):
    """A drag that swings between snapshots (an SPH run's global oscillation) but pauses over the last interval:
    not steady, no claim, though the last two snapshots agree."""
    import xarray as xr

    result, _ = _analyse(write_series(tmp_path / "run", steady_series))
    scale = xr.DataArray([1.3, 1.0, 1.0], dims="time")  # the first of the three swung 30 % high
    swung = result.assign(drag_force=result["drag_force"] * scale)
    verdict = drag_balance.check(swung, json.loads(result.attrs["case"]))
    assert verdict["status"] == "not_steady"

