"""The study package's house rules: nothing below it imports it, each module imports only those
before it in the documented order (no circle), none over 500 lines; and the code fingerprints
skip the study's own code except its exact field (as they skipped study.py, not study_exact.py)."""

import ast
import shutil
from pathlib import Path

import mpsshear
from mpsshear import study

SRC = Path(mpsshear.__file__).resolve().parent
#: the package from the ground up (mpsshear/study/__init__.py's docstring)
ORDER = ("cases", "store", "cost", "exact", "bodies", "cylinder_array", "record", "tables", "markdown", "figures", "runs", "cli")


def _imported(path: Path) -> set[str]:
    """The modules ``path`` imports (absolute names; ``from mpsshear.study import x`` counts as x's module)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    return names


def test_nothing_outside_the_study_imports_it():
    importers = [str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
                 if "study" != p.relative_to(SRC).parts[0]
                 and any(n == "mpsshear.study" or n.startswith("mpsshear.study.") for n in _imported(p))]
    assert importers == []


def test_each_study_module_imports_only_those_before_it_and_none_is_over_500_lines():
    files = sorted(p.stem for p in (SRC / "study").glob("*.py") if p.stem != "__init__")
    assert sorted(ORDER) == files
    for k, name in enumerate(ORDER):
        path = SRC / "study" / f"{name}.py"
        inside = {n.split(".")[2] for n in _imported(path) if n.startswith("mpsshear.study.")} & set(ORDER)
        assert inside <= set(ORDER[:k]), (name, inside - set(ORDER[:k]))
        assert len(path.read_text().splitlines()) <= 500, name


def test_the_analysis_fingerprint_skips_the_study_but_its_exact_field(tmp_path, monkeypatch):
    copy = tmp_path / "mpsshear"
    shutil.copytree(SRC, copy, ignore=shutil.ignore_patterns("__pycache__", "data_schemas"))
    monkeypatch.setattr(mpsshear, "__file__", str(copy / "__init__.py"))
    before = study.code_fingerprints()
    with open(copy / "study" / "tables.py", "a") as f:  # the tables: made again from the records
        f.write("\n# changed\n")
    assert study.code_fingerprints() == before
    with open(copy / "study" / "exact.py", "a") as f:  # the exact field: the records' numbers change
        f.write("\n# changed\n")
    changed = study.code_fingerprints()
    assert changed["analysis"] != before["analysis"] and changed["solver"] == before["solver"]
    with open(copy / "analytic.py", "a") as f:
        f.write("\n# changed\n")
    assert study.code_fingerprints()["analysis"] not in (before["analysis"], changed["analysis"])


def test_tables_only_on_an_empty_work_folder_is_one_line_exit_2(tmp_path):
    """`study --tables-only` with nothing finished in --work: one line naming the folder and the fix, exit 2
    (was an internal KeyError from an empty table)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "mpsshear.cli", "study", "paper", "--quick", "--tables-only",
                           "--work", str(tmp_path / "w"), "--out", str(tmp_path / "o"), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert "no finished case in --work" in last and "without --tables-only" in last, proc.stderr
    assert "internal error" not in proc.stderr
