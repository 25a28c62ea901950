"""Issue 22 item 5: every error of the reference solver one line and exit 2, as for `analyze`; SIGINT quiet;
an error's advice followed leads to a working run or the next real error (items 5-6 through `analyze`)."""

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mpsshear import cli, synthetic
from mpsshear.datamodel import FLUID, WALL, case_of
from reference_solver import cli as solver_cli
from reference_solver import writer as solver_writer

QUICK = ["couette", "--resolution", "6", "--t-end", "0.02", "--dt-out", "0.01", "--quiet"]


def _one_line_exit_2(run, argv, capsys) -> str:
    code = run(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


@pytest.mark.parametrize("run", [solver_cli.run, lambda argv: cli.main(["run", *argv])], ids=["module", "mpsshear"])
def test_viscosity_zero_is_one_line(run, capsys, tmp_path):
    line = _one_line_exit_2(run, [*QUICK, "--param", "viscosity=0", "--out", str(tmp_path / "o")], capsys)
    assert "parameter viscosity=0.0 must be positive: give --param viscosity=<positive number>." in line  # ZeroDivisionError before
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("key", ["density", "height"])
def test_other_zero_divisors_are_one_line(key, capsys, tmp_path):
    line = _one_line_exit_2(solver_cli.run, [*QUICK, "--param", f"{key}=0", "--out", str(tmp_path / "o")], capsys)
    assert f"parameter {key}=0.0 must be positive" in line


def test_out_naming_a_file_is_one_line(capsys, tmp_path):
    target = tmp_path / "a_file"
    target.write_text("x")
    line = _one_line_exit_2(solver_cli.run, [*QUICK, "--out", str(target)], capsys)  # FileExistsError before
    assert f"--out {target} is a file, not a folder" in line
    assert target.read_text() == "x"


def test_out_under_a_file_is_one_line(capsys, tmp_path):
    target = tmp_path / "a_file"
    target.write_text("x")
    line = _one_line_exit_2(solver_cli.run, [*QUICK, "--out", str(target / "sub" / "o")], capsys)  # NotADirectoryError
    assert f"lies under {target}, which is a file" in line


def test_a_full_disk_is_one_line_and_resume_then_works(monkeypatch, capsys, tmp_path):
    out = tmp_path / "o"
    real = solver_writer.SeriesWriter._write_vtu
    calls = {"n": 0}

    def full_after_one(path, mesh, t):
        calls["n"] += 1
        if calls["n"] > 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        real(path, mesh, t)

    monkeypatch.setattr(solver_writer.SeriesWriter, "_write_vtu", staticmethod(full_after_one))
    line = _one_line_exit_2(solver_cli.run, [*QUICK, "--out", str(out)], capsys)
    assert "cannot write into" in line and "No space left on device" in line
    assert "snapshots up to t = 0 s are kept" in line and "run again with --resume" in line
    assert sorted(p.name for p in out.glob("*.vtu")) == ["couette_0000.vtu"]
    assert not [p for p in out.iterdir() if ".tmp-" in p.name or ".raw-" in p.name]
    monkeypatch.setattr(solver_writer.SeriesWriter, "_write_vtu", staticmethod(real))
    assert solver_cli.run([*QUICK, "--out", str(out), "--resume"]) == 0  # the advice, followed
    assert sorted(p.name for p in out.glob("*.vtu")) == [f"couette_000{i}.vtu" for i in range(3)]


#: runs a module as `python -m` would, with SIGINT sent to itself when numpy is first imported: the signal
#: lands during start-up, deterministically (no timing)
_SIGINT_AT_NUMPY = """
import os, runpy, signal, sys
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, Interrupt())
module, sys.argv = sys.argv[1], sys.argv[1:]
runpy.run_module(module, run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize("entry", [["reference_solver"], ["mpsshear.cli", "run"]], ids=["module", "mpsshear"])
def test_sigint_during_start_up_is_quiet(entry, tmp_path):
    """SIGINT while the modules are still imported (numpy): exit 130, one line, no traceback (before: a
    KeyboardInterrupt traceback from the imports)."""
    done = subprocess.run([sys.executable, "-c", _SIGINT_AT_NUMPY, *entry, *QUICK, "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr
    assert [line for line in done.stderr.splitlines() if line.strip()] in (
        ["reference_solver: interrupted"], ["mpsshear: interrupted"])
    assert not (tmp_path / "o").exists()


def _write_series(folder: Path, ds) -> Path:
    writer = solver_writer.SeriesWriter(folder, name="ch", case=case_of(ds))
    writer.write(1.0, ds["position"].values[0], {"velocity": ds["velocity"].values[0], "kind": ds["kind"].values[0]})
    return folder


def test_swapped_kinds_are_named_and_removing_the_motion_is_no_internal_error(capsys, tmp_path):
    """Swapped kind codes were blamed on the wall motion; following "remove it" then gave a ValueError in
    analysis/tables.py. Now the kinds are named, with or without the motion."""
    ds = synthetic.couette_channel(20)
    kind = ds["kind"].values
    ds["kind"].values[:] = np.where(kind == FLUID, WALL, np.where(kind == WALL, FLUID, kind))
    data = _write_series(tmp_path / "data", ds)
    case = case_of(ds)
    case["walls"][1]["motion"] = {"velocity": [0.1, 0.0]}
    with_motion, without = tmp_path / "with.json", tmp_path / "without.json"
    with_motion.write_text(json.dumps(case))
    for wall in case["walls"]:
        wall.pop("motion", None)
    without.write_text(json.dumps(case))
    for given in (with_motion, without):
        line = _one_line_exit_2(cli.main, ["analyze", str(data), "--case", str(given), "--out", str(tmp_path / "o"),
                                           "--no-figures"], capsys)
        assert "the kind codes look swapped" in line


def test_misplaced_walls_are_blamed_on_the_walls_not_the_reference(capsys, tmp_path):
    """Walls declared 0.1 m off their particles were blamed first on the reference's y0, then its height."""
    ds = synthetic.poiseuille_channel(20)
    data = _write_series(tmp_path / "data", ds)
    case = case_of(ds)
    case["walls"][0]["surface"]["plane"]["point"] = [0.0, 0.1]
    case["walls"][1]["surface"]["plane"]["point"] = [0.0, 0.3]
    given = tmp_path / "case.json"
    given.write_text(json.dumps(case))
    line = _one_line_exit_2(cli.main, ["analyze", str(data), "--case", str(given), "--out", str(tmp_path / "o"),
                                       "--no-figures"], capsys)
    # the walls' own check names the first cause (the top plane: no particle near it), not y0 or the height
    assert "case walls[top].surface: no wall particle and no fluid within" in line
    assert "y0" not in line and "height" not in line


def test_analyze_on_a_full_disk_is_one_line(monkeypatch, capsys, tmp_path):
    """The VTPs: VTK wrote them itself and printed about 20 error lines on a full disk (with mpsshear.analysis
    imported it could abort the process); now Python writes VTK's text, and a full disk is the one line."""
    from mpsshear.report import atomic

    data = _write_series(tmp_path / "data", synthetic.poiseuille_channel(10))
    real = atomic.write_text

    def full_for_vtp(path, text):
        if str(path).endswith(".vtp") or ".vtp." in str(path):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, text)

    monkeypatch.setattr(atomic, "write_text", full_for_vtp)
    line = _one_line_exit_2(cli.main, ["analyze", str(data), "--out", str(tmp_path / "o"), "--no-figures"], capsys)
    assert "cannot write (No space left on device" in line and "shear_0000.vtp" in line
