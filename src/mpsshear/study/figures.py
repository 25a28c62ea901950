"""The study's figure data: what of the error table and the records each figure is drawn from
(the paper's matrix for the convergence and speed figures, the Fig. 6 runs to late times), handed
to the drawing in :mod:`mpsshear.report.study_figures`."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mpsshear.study.cases import FIG6_T_END
from mpsshear.study.tables import main_matrix


def write_figures(out: Path, table: pd.DataFrame, orders: pd.DataFrame, records: list[dict], methods,
                  default: str) -> list[tuple[str, str]]:
    """Write the study's figures into ``out``: from ``table`` (:func:`mpsshear.study.tables.study_table`)
    and its paper's-matrix rows, ``orders`` (observed orders), the per-case ``records`` (the time
    series of Figs. 6 and 10) for ``methods``, ``default`` the estimators' default method. Returns
    the (file name, caption) of each figure written, for ``study.md``."""
    from mpsshear.report import study_figures

    return study_figures.write_all(out, table, orders, records, methods, main=main_matrix(table), default=default,
                                   late_t_end=FIG6_T_END)
