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

    from importlib import import_module

    seen = []
    module = import_module(cli.SUBCOMMANDS["info"][0])
    monkeypatch.setattr(module, "main", lambda args: seen.append(
        warnings.formatwarning("files ignored", UserWarning, "x.py", 3)) or 0)
    assert cli.main(["info", str(tmp_path / "missing")]) == 0
    assert seen == ["mpsshear: warning: files ignored\n"]  # while the command runs


@pytest.mark.parametrize("argv", [["--version"], [], ["info", "/no/such/folder"]])
def test_warning_format_is_restored_after_main(argv, capsys):
    """cli.main sets its one-line warning format only while it runs (also on SystemExit from argparse),
    so in-process CLI tests do not change the format for the rest of a pytest run."""
    import warnings

    from mpsshear import cli

    before = warnings.formatwarning
    try:
        cli.main(argv)
    except SystemExit:
        pass
    assert warnings.formatwarning is before
    assert warnings.formatwarning is not cli._one_line_warning


CHOICES = "paper, quadratic, linear, weighted, lsq2d, wall_force, compatible"


@pytest.mark.parametrize("argv, line", [
    (["analyze", "{data}", "--case", "{case}", "--method", "nonsense"],
     "mpsshear analyze: error: command line --method 'nonsense': unknown estimator name; choose from " + CHOICES),
    (["study", "paper", "--plan", "--methods", "paper,nonsense,foo"],
     "mpsshear study: error: command line --methods 'nonsense,foo': unknown estimator names; choose from " + CHOICES),
])
def test_an_unknown_method_names_the_option_and_the_choices(argv, line, tmp_path):
    """Worded for the command line (the option, not wall_shear's keyword), one line, exit 2, and
    refused before any file is read or plan printed."""
    from pathlib import Path

    data = Path(__file__).parent / "data" / "external"
    argv = [a.format(data=data / "jax-sph", case=data / "cases" / "jax-sph.json") for a in argv]
    run = subprocess.run([sys.executable, "-m", "mpsshear.cli", *argv, "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert run.returncode == 2
    assert run.stderr.splitlines() == [line] and run.stdout == ""
    assert not (tmp_path / "o").exists()
