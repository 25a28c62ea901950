"""``mpsshear study paper``: the source paper's validation matrix, end to end (PHYSICS.md section 4).

For every case of the matrix (Poiseuille: resolution H/l0 x body force a; Taylor-Couette:
resolution (R2-R1)/l0 x inner angular velocity omega) the reference solver runs from rest to
``t_end``; every snapshot is analysed with the paper's estimator and ours (and, cheaply, the
others); the error of each wall's mean shear stress at the last snapshot against the analytic
start-up solution at that time goes into the error table, next to the paper's reported error
where known and the wall-clock costs. Every method also runs on the exact field at the solver's
particles (:mod:`mpsshear.study.exact`): its error there is the estimator's own, the rest of the
total the solver's share, beside the solver's own near-wall velocity error (issue 10).

Outputs in ``--out`` (default ``./mpsshear-out/study``): ``study_table.csv`` and
``study_table.md`` (the error table), ``convergence.csv`` (observed orders), ``convergence.png``,
``speed_vs_error.png``, ``fig07_poiseuille_error.png``, ``fig10_taylor_couette_shear.png``, ``bodies_table.csv`` (every
method on exact Stokes flows around bodies, error and time per snapshot: :mod:`mpsshear.study.bodies`,
the quick or full list of its cases; none for custom cases), ``cylinder_array_table.csv`` (the
reference solver's cylinder array, every method against the finite-element reference:
:mod:`mpsshear.study.cylinder_array`; quick a/l0 = 5 Stokes, full 5/10/20 at Re 0.1 and 10), ``cylinder_array_profiles.csv``
(its time-mean tau_w and wall pressure per wall point and the FEM's), the figures drawn from those
two tables alone (``cylinder_array_force_error.png``, ``cylinder_array_speed_error.png``,
``cylinder_array_theta_re<Re>.png``) and ``study.md``. The solver runs and per-case records live in ``--work`` (default
``./mpsshear-out/study-runs``); a case whose record ``<work>/<case>/record.json`` is complete is
skipped on a re-run, so an interrupted study resumes where it stopped. The plan (cases and
predicted cost, from a cost model fitted to the records already made) is printed first.

The package, from the ground up (each module imports only those above it in this list):
:mod:`~mpsshear.study.cases` (the matrix as data), :mod:`~mpsshear.study.store` (records and
solver state on disk, code fingerprints), :mod:`~mpsshear.study.cost` (the plan and its cost
model), :mod:`~mpsshear.study.exact` (the exact field at the solver's particles),
:mod:`~mpsshear.study.bodies` (the synthetic body-flow rows, independent of the solver),
:mod:`~mpsshear.study.cylinder_array` (the cylinder-array rows: solver + estimators against the FEM),
:mod:`~mpsshear.study.record` (what a record keeps of one analysis), :mod:`~mpsshear.study.tables`
(error table, orders, checks), :mod:`~mpsshear.study.markdown` (``study.md``),
:mod:`~mpsshear.study.figures` (the figures' data), :mod:`~mpsshear.study.runs` (one case, the
whole study, ``--jobs``) and :mod:`~mpsshear.study.cli` (the subcommand). Nothing outside the
study imports it (the command line's table names it by module).
"""

from __future__ import annotations

from mpsshear.study.cases import (DT_OUT, FIG6_ACCELS, FIG6_DT_OUT, FIG6_FULL, FIG6_T_END, LATE_FRACTION, MAIN_METHODS,
                                  METHODS, PAPER_ACCELS, PAPER_OMEGAS, PAPER_POISEUILLE_RESOLUTIONS,
                                  PAPER_TC_RESOLUTIONS, SCHEMES, T_END, StudyCase, default_method, matrix,
                                  paper_reported_error)
from mpsshear.study.cli import add_arguments, main, parse_t_end
from mpsshear.study.cost import (ANALYSIS_CALL_COST, ANALYSIS_PARTICLE_COST, ANALYSIS_SNAPSHOT_COST, DASK_START_COST,
                                 DEFAULT_COST_PER_PARTICLE_STEP, DEFAULT_STEP_COST, STUDY_FIXED_COST, analysis_cost,
                                 case_size, cost_model, plan, wall_time)
from mpsshear.study.markdown import (SHARES_HOW, WHY, exact_field_summary, late_markdown, schemes_markdown,
                                     shares_markdown, study_markdown, table_markdown, taylor_couette_markdown)
from mpsshear.study.record import REFERENCE_FLOOR, lab_frame_slope, method_record
from mpsshear.study.runs import (DEFAULT_OUT, DEFAULT_WORK, available_methods, exact_field_analyses, run_case, run_study,
                                 velocity_layer_spacings)
from mpsshear.study.store import RECORD_VERSION, code_fingerprints, read_record
from mpsshear.study.tables import (ONE_PERCENT, finest_resolution_check, main_matrix, observed_orders, ok_check,
                                   over_half_rows, reproduction_table, study_table)

__all__ = [
    "ANALYSIS_CALL_COST", "ANALYSIS_PARTICLE_COST", "ANALYSIS_SNAPSHOT_COST", "DASK_START_COST",
    "DEFAULT_COST_PER_PARTICLE_STEP", "DEFAULT_OUT", "DEFAULT_STEP_COST", "DEFAULT_WORK", "DT_OUT",
    "FIG6_ACCELS", "FIG6_DT_OUT", "FIG6_FULL", "FIG6_T_END", "LATE_FRACTION", "MAIN_METHODS", "METHODS",
    "ONE_PERCENT", "PAPER_ACCELS", "PAPER_OMEGAS", "PAPER_POISEUILLE_RESOLUTIONS", "PAPER_TC_RESOLUTIONS",
    "RECORD_VERSION", "REFERENCE_FLOOR", "SCHEMES", "SHARES_HOW", "STUDY_FIXED_COST", "StudyCase", "T_END",
    "WHY", "add_arguments", "analysis_cost", "available_methods", "case_size", "code_fingerprints",
    "cost_model", "default_method", "exact_field_analyses", "exact_field_summary", "finest_resolution_check",
    "lab_frame_slope", "late_markdown", "main", "main_matrix", "matrix", "method_record", "observed_orders",
    "ok_check", "over_half_rows", "paper_reported_error", "parse_t_end", "plan", "read_record",
    "reproduction_table", "run_case", "run_study", "schemes_markdown", "shares_markdown", "study_markdown",
    "study_table", "table_markdown", "taylor_couette_markdown", "velocity_layer_spacings", "wall_time",
]
