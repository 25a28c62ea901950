"""The command line's dispatch: exit codes and one-line errors, never a traceback."""

import subprocess
import sys

import pytest

from mpsshear import cli


def test_no_command_prints_help_and_exits_2(capsys):
    assert cli.main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_every_subcommand_has_help():
    for name in cli.SUBCOMMANDS:
        parser = cli.build_parser(name)
        with pytest.raises(SystemExit) as stop:
            parser.parse_args([name, "--help"])
        assert stop.value.code == 0


def test_user_error_is_one_line_with_exit_2(tmp_path):
    missing = tmp_path / "no_such_folder"
    run = subprocess.run([sys.executable, "-m", "mpsshear.cli", "info", str(missing)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr
    assert str(missing) in lines[0]


def test_warnings_are_one_line(tmp_path, capsys, monkeypatch):
    import warnings

    monkeypatch.setattr(warnings, "formatwarning", warnings.formatwarning)  # restored afterwards
    assert cli.main(["info", str(tmp_path / "missing")]) == 2
    text = warnings.formatwarning("files ignored", UserWarning, "x.py", 3)
    assert text == "mpsshear: warning: files ignored\n"
