"""The study's per-case files in ``--work``: ``<case>/record.json`` (what the analyses found) and
``<case>/solver.json`` (the solver run's state), and the code fingerprints stored in both, so a
resumed study redoes what a code change affects and nothing else."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from mpsshear.study.cases import StudyCase


def record_path(work: Path, case: StudyCase) -> Path:
    return Path(work) / case.case_id / "record.json"


#: the sources whose changes change the numbers: the solver's, and those of the analysis
_SOLVER_SOURCES = ("reference_solver",)
#: sources that cannot change a run's numbers: the command line and the cost check run before it
_SOLVER_EXCLUDED = {"cli.py", "__main__.py", "feasibility.py"}
_ANALYSIS_EXCLUDED = {"study", "demo.py", "progress.py", "case_flags.py", "cli.py", "report"}
#: sources inside an excluded folder that do change the numbers: the study's exact field
_ANALYSIS_KEPT = {"study/exact.py"}
#: the version of what :func:`mpsshear.study.record.method_record` keeps: records of another version are redone
RECORD_VERSION = 5


def code_fingerprints() -> dict[str, str]:
    """Short hashes of the solver's and the analysis's Python sources, stored in every record, so
    that a study resumed after the code changed redoes what the change affects (the solver runs
    when the solver changed, the analyses when the estimators, readers or analytic solutions did)."""
    import hashlib

    import mpsshear
    import reference_solver

    def digest(root: Path, skip=(), keep=()) -> str:
        h = hashlib.sha256()
        for path in sorted(root.rglob("*.py")):
            rel = path.relative_to(root)
            if (rel.parts[0] in skip and rel.as_posix() not in keep) or "__pycache__" in rel.parts:
                continue
            h.update(str(rel).encode())
            h.update(path.read_bytes())
        return h.hexdigest()[:16]

    return {"solver": digest(Path(reference_solver.__file__).parent, _SOLVER_EXCLUDED),
            "analysis": digest(Path(mpsshear.__file__).parent, _ANALYSIS_EXCLUDED, _ANALYSIS_KEPT),
            "record": str(RECORD_VERSION)}


def read_record(work: Path, case: StudyCase, *, any_code: bool = False, methods=()) -> dict | None:
    """The finished record of ``case`` under ``work``, or None; a record made by other solver or
    analysis code, or without one of ``methods``, counts as unfinished unless ``any_code``."""
    try:
        record = json.loads(record_path(work, case).read_text())
    except (FileNotFoundError, ValueError):
        return None
    if not (record.get("complete") and record.get("case") == asdict(case)):
        return None
    if not any_code and not set(methods) <= set(record.get("methods", {})):
        return None
    if not any_code and record.get("code") != code_fingerprints():
        return None
    return record


def solver_state(work: Path, case: StudyCase) -> dict | None:
    """``<work>/<case>/solver.json`` (case, solver code, seconds, complete) when it is this case's, else None."""
    try:
        state = json.loads((Path(work) / case.case_id / "solver.json").read_text())
    except (FileNotFoundError, ValueError):
        return None
    return state if state.get("case") == asdict(case) else None
