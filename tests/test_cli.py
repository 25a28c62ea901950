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
