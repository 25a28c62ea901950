"""Figures of the study's cylinder-array rows (issue 20): force error against resolution, time per
snapshot against error, and tau_w and C_p against the angle with the finite-element line.

Each is a pure function of the rows (:data:`mpsshear.study.cylinder_array.COLUMNS`: errors as
fractions, ``seconds`` per snapshot) or of the profiles (:data:`mpsshear.study.cylinder_array.PROFILE_COLUMNS`: one row per wall
point of one method's time mean, ``method`` "fem" a quadrature point of the reference;
``theta_deg`` [deg] in [0, 360), ``tau_w`` [Pa] along e_theta, ``p_w`` [Pa] at any level, ``q`` =
rho U_fem^2 / 2 [Pa] of the case, C_p = (p_w - its mean) / q), and returns
``(Figure, drawn)``: ``drawn`` the arrays each line or marker set was drawn from, keyed by what it
shows, so a test can hold the picture against the table.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from mpsshear.report.study_figures import _plain_log, _style

FORCES = (("viscous_error", "F_v / F_v,FEM - 1"), ("pressure_error", "F_p / F_p,FEM - 1"),
          ("balance_error", "F_tot / balance - 1"))
SPEED_ERRORS = (("balance_error", "|F_tot / balance - 1|"), ("tau_error", "tau_w L2 / max"))


def regime(case: str, reynolds: float) -> str:
    """The asked Reynolds number of a row, from its case id (``cylinder_array_r10_re10`` -> ``"10"``),
    else the reached one to 2 digits: rows of one regime at different resolutions reach slightly
    different Re (9.35 and 9.37) and belong on one line."""
    m = re.search(r"_re([0-9.eE+-]+)$", str(case))
    return m.group(1) if m else f"{reynolds:.2g}"


def regime_title(key: str) -> str:
    return "Stokes (Re 0.1)" if float(key) <= 0.1 else f"Re {key}"


def _rows(table: pd.DataFrame) -> pd.DataFrame:
    """The measured rows (not refused), with their regime."""
    ok = ~table["refused"].fillna("").astype(str).str.len().astype(bool)
    rows = table[ok].copy()
    rows["regime"] = [regime(c, r) for c, r in zip(rows["case"], rows["reynolds"])]
    return rows


def _regimes(rows: pd.DataFrame) -> list[str]:
    return sorted(set(rows["regime"]), key=float)


def _panels(table: pd.DataFrame, columns, width: float, height: float):
    """A figure of one panel per regime (row) and ``columns`` entry (column), each ``width`` x ``height``
    inches; returns ``(fig, axes, panels)``, ``panels`` a list of ``(ax, regime key, column, label, rows
    of that regime)``."""
    rows = _rows(table)
    regimes = _regimes(rows)
    fig = Figure(figsize=(width * len(columns), height * max(1, len(regimes))))
    axes = fig.subplots(max(1, len(regimes)), len(columns), squeeze=False)
    panels = [(axes[i, j], key, col, label, rows[rows["regime"] == key])
              for i, key in enumerate(regimes) for j, (col, label) in enumerate(columns)]
    return fig, axes, panels


def _log_log(ax, xlabel: str, ylabel: str, title: str) -> None:
    """Log-log axes with plain tick labels, their labels, a title and a grid."""
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_log(ax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")


def _slope_guides(ax, x: np.ndarray, y0: float) -> None:
    """Dashed grey lines of slopes -1 and -2 through (x.min(), y0), over the range of x."""
    xs = np.array([x.min(), x.max()], float)
    if not (np.isfinite(y0) and y0 > 0 and xs[1] > xs[0]):
        return
    for order, style in ((1, "--"), (2, ":")):
        ax.plot(xs, y0 * (xs / xs[0]) ** -order, style, color="0.5", lw=1.0, label=f"slope -{order}")


def force_resolution_figure(table: pd.DataFrame, methods) -> tuple[Figure, dict]:
    """|relative error| [%] of F_v, F_p (against the FEM's) and F_tot (against the balance) against
    a/l0, log-log: one panel per regime (row) and force (column), one line per method (filled
    markers: error above zero, open: below), slope -1 and -2 guides. ``drawn[(regime, column,
    method)] = (a/l0 (n,), |error| [%] (n,))``."""
    fig, axes, panels = _panels(table, FORCES, 4.3, 3.6)
    drawn = {}
    for ax, key, col, label, sub in panels:
        for method in methods:
            g = sub[sub["method"] == method].sort_values("resolution")
            err = g[col].to_numpy(float)
            keep = np.isfinite(err) & (err != 0)
            if not keep.any():
                continue
            res, err = g["resolution"].to_numpy(float)[keep], err[keep]
            colour, marker = _style(method)
            ax.plot(res, 100 * np.abs(err), "-", color=colour, lw=0.9)
            ax.plot([], [], "-", marker=marker, color=colour, lw=0.9, ms=6, label=method)
            for face, sel in ((colour, err > 0), ("none", err < 0)):
                ax.plot(res[sel], 100 * np.abs(err[sel]), marker, color=colour, mfc=face, ms=6, ls="none")
            drawn[(key, col, method)] = (res, 100 * np.abs(err))
        resolutions = np.array(sorted(set(sub["resolution"])), float)
        first = sub[sub["resolution"] == resolutions.min()][col].abs() if len(resolutions) else pd.Series([], dtype=float)
        _slope_guides(ax, resolutions, 100 * float(first.median()) if len(first) else np.nan)
        _log_log(ax, "a / l0 (spacings per radius)", f"|{label}| [%]", f"{regime_title(key)}: {label}")
    _legend_below(fig, axes)
    fig.suptitle("Cylinder array: force error against resolution (filled: above, open: below the reference)",
                 fontsize=11)
    return fig, drawn


def _legend_below(fig, axes) -> None:
    """One legend for every panel, below them (the lines of the methods cross every panel)."""
    handles = {}
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.tight_layout(rect=(0, 0.06 if handles else 0, 1, 0.97))
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=min(len(handles), 9), fontsize=8,
                   frameon=False)


def speed_error_figure(table: pd.DataFrame, methods) -> tuple[Figure, dict]:
    """Estimator time [s per snapshot] against |F_tot / balance - 1| and tau_w L2/max [%], log-log:
    one panel per regime (row) and error (column), one point per a/l0 (labelled) and method (colour).
    ``drawn[(regime, column, method)] = (error [%] (n,), seconds (n,), a/l0 (n,))``."""
    fig, axes, panels = _panels(table, SPEED_ERRORS, 5.4, 3.9)
    drawn = {}
    for ax, key, col, label, sub in panels:
        for method in methods:
            g = sub[sub["method"] == method].sort_values("resolution")
            err, sec = 100 * np.abs(g[col].to_numpy(float)), g["seconds"].to_numpy(float)
            keep = np.isfinite(err) & (err > 0) & np.isfinite(sec) & (sec > 0)
            if not keep.any():
                continue
            colour, marker = _style(method)
            res = g["resolution"].to_numpy(float)[keep]
            ax.plot(err[keep], sec[keep], marker=marker, color=colour, ls="-", lw=0.8, ms=6, label=method)
            for x, y, r in zip(err[keep], sec[keep], res):
                ax.annotate(f"{r:g}", (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points", color=colour)
            drawn[(key, col, method)] = (err[keep], sec[keep], res)
        _log_log(ax, f"{label} [%]", "estimator time [s per snapshot]",
                 f"{regime_title(key)}: time against {label} (labels: a/l0)")
        ax.margins(x=0.12, y=0.15)
    _legend_below(fig, axes)
    return fig, drawn


def theta_figure(profiles: pd.DataFrame, key: str, methods) -> tuple[Figure, dict]:
    """tau_w [Pa] and C_p = (p_w - mean) / (rho U^2 / 2) against theta [deg] for the regime ``key``
    (:func:`regime`): one row of panels per a/l0, the FEM's line (black) and each of ``methods``'
    time-mean wall points (markers). ``drawn[(a/l0, "tau_w" | "C_p", method or "fem")] = (theta [deg]
    (n,), value (n,))``, sorted by theta."""
    prof = profiles.copy()
    prof["regime"] = [regime(c, r) for c, r in zip(prof["case"], prof["reynolds"])]
    prof = prof[prof["regime"] == key]
    resolutions = sorted(set(prof["resolution"]))
    fig = Figure(figsize=(10.0, 3.3 * max(1, len(resolutions))))
    axes = fig.subplots(max(1, len(resolutions)), 2, squeeze=False)
    drawn = {}
    for i, res in enumerate(resolutions):
        sub = prof[prof["resolution"] == res]
        ax_t, ax_p = axes[i]
        for method in ["fem"] + [m for m in methods if m != "fem"]:
            g = sub[sub["method"] == method].sort_values("theta_deg")
            if not len(g):
                continue
            th, tau, p = g["theta_deg"].to_numpy(float), g["tau_w"].to_numpy(float), g["p_w"].to_numpy(float)
            ok = np.isfinite(p)
            cp = (p - p[ok].mean()) / g["q"].to_numpy(float) if ok.any() else np.full(len(p), np.nan)
            okt = np.isfinite(tau)
            if method == "fem":
                ax_t.plot(th[okt], tau[okt], "k-", lw=1.2, label="FEM reference")
                ax_p.plot(th[ok], cp[ok], "k-", lw=1.2, label="FEM reference")
            else:
                colour, marker = _style(method)
                ax_t.plot(th[okt], tau[okt], marker, color=colour, mfc="none", ms=5, ls="none", label=method)
                ax_p.plot(th[ok], cp[ok], marker, color=colour, mfc="none", ms=5, ls="none", label=method)
            drawn[(res, "tau_w", method)] = (th[okt], tau[okt])
            drawn[(res, "C_p", method)] = (th[ok], cp[ok])
        reached = sub["reynolds"].iloc[0] if len(sub) else float("nan")
        ax_t.set(xlabel="theta [deg] (0: rear, 180: front)", ylabel="tau_w along e_theta [Pa]",
                 title=f"a/l0 = {res:g}, Re = {reached:.3g}: wall shear stress")
        ax_p.set(xlabel="theta [deg] (0: rear, 180: front)", ylabel="C_p - its mean",
                 title=f"a/l0 = {res:g}: pressure coefficient")
        for ax in (ax_t, ax_p):
            ax.set_xlim(0, 360)
            ax.set_xticks(range(0, 361, 45))
            ax.grid(alpha=0.3)
            ax.title.set_fontsize(10)
        ax_t.legend(fontsize=7)
    fig.tight_layout()
    return fig, drawn
