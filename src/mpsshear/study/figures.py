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


def write_cylinder_figures(out: Path, table: pd.DataFrame, profiles: pd.DataFrame | None, methods,
                           default: str) -> list[tuple[str, str]]:
    """Write the cylinder-array figures into ``out`` from its rows ``table``
    (:func:`mpsshear.study.cylinder_array.cylinder_table`) and wall ``profiles``
    (:data:`~mpsshear.study.cylinder_array.PROFILE_COLUMNS`; None: no theta figures): force error
    against resolution, time against error (every method of ``methods`` in the table), and per
    regime tau_w and C_p against theta for ``default`` and ``linear`` with the FEM's line. Returns
    the (file name, caption) of each figure written, for ``study.md``."""
    from mpsshear.report import cylinder_figures as cf
    from mpsshear.report.atomic import save_figure

    made = []
    if table is None or not len(table):
        return made
    out = Path(out)
    shown = [m for m in methods if m in set(table["method"])]
    fig, _ = cf.force_resolution_figure(table, shown)
    save_figure(out / "cylinder_array_force_error.png", fig)
    made.append(("cylinder_array_force_error.png",
                 "Cylinder array: F_v, F_p (against the FEM) and F_tot (against the balance) error against a/l0"))
    fig, _ = cf.speed_error_figure(table, shown)
    save_figure(out / "cylinder_array_speed_error.png", fig)
    made.append(("cylinder_array_speed_error.png", "Cylinder array: estimator time per snapshot against error"))
    if profiles is not None and len(profiles):
        pair = [m for m in dict.fromkeys((default, "linear")) if m in set(profiles["method"])]
        regimes = sorted({cf.regime(c, r) for c, r in zip(profiles["case"], profiles["reynolds"])}, key=float)
        for key in regimes:
            fig, _ = cf.theta_figure(profiles, key, pair)
            name = f"cylinder_array_theta_re{key}.png"
            save_figure(out / name, fig)
            made.append((name, f"Cylinder array, {cf.regime_title(key)}: tau_w and C_p against theta "
                               f"({', '.join(pair)}; black: FEM)"))
    return made
