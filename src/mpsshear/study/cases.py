"""The paper's validation matrix as data (PHYSICS.md section 4): the flows, resolutions and
parameters it runs, the methods compared, the simulated times, and :class:`StudyCase`, one solver
run of it; :func:`matrix` lists the cases of the quick or the full study."""

from __future__ import annotations

from dataclasses import dataclass

from mpsshear.errors import MpsshearError


#: the paper's matrix (PHYSICS.md section 4)
PAPER_POISEUILLE_RESOLUTIONS = (20, 40, 100)
PAPER_ACCELS = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)  # m s-2
PAPER_TC_RESOLUTIONS = (15, 37.5, 40)
PAPER_OMEGAS = (5.0, 10.0, 20.0, 50.0)  # rad s-1

#: the estimators compared: the paper's, ours (the default) and the cheap others
METHODS = ("paper", "quadratic", "compatible", "linear", "weighted", "lsq2d", "wall_force")
MAIN_METHODS = ("paper", "quadratic", "compatible")


def default_method() -> str:
    """The estimators' default method (``mpsshear analyze`` without ``--method``): "our default"."""
    from mpsshear import estimators

    return estimators.DEFAULT_METHOD

#: simulated time [s] and output interval [s] per flow; Taylor-Couette to the paper's Fig. 9 (its
#: velocity profiles; the time axis is lost with the figure): 1.2 s is 2.3 of the slowest decay
#: time (R2 - R1)^2 / (pi^2 nu) = 0.51 s, as Fig. 6's 8 s is of the channel's
T_END = {"poiseuille": 1.0, "taylor_couette": 1.2}
DT_OUT = {"poiseuille": 0.1, "taylor_couette": 0.05}

#: the paper's Fig. 6: wall shear rate against time, Poiseuille a = 0.5 and 5 m s-2, run on to late
#: times (its time axis is lost with the figure; 8 s is 2.2 of the slowest decay time H^2/(pi^2 nu)
#: = 3.6 s, the wall shear within 11 % of steady); the late average is over t >= LATE_FRACTION t_end
FIG6_ACCELS = (0.5, 5.0)
#: (resolution, a) of the Fig. 6 cases in the full study: the paper's two accelerations at all three
#: resolutions (resolution 100 at a = 5 to 8 s is the costliest run of the study, about 4.5e5 steps)
FIG6_FULL = ((20, 0.5), (40, 0.5), (100, 0.5), (20, 5.0), (40, 5.0), (100, 5.0))
FIG6_T_END = 8.0
FIG6_DT_OUT = 0.2
LATE_FRACTION = 0.5

#: the reference solver's schemes the study runs (``scheme=paper``: the paper's boundary treatment)
SCHEMES = ("default", "paper")


@dataclass(frozen=True)
class StudyCase:
    """One solver run of the matrix. ``param`` is ``accel`` [m s-2] or ``omega`` [rad s-1]."""

    flow: str
    resolution: float
    param: str
    value: float
    t_end: float
    dt_out: float
    scheme: str = "default"  # the reference solver's --param scheme=

    @property
    def case_id(self) -> str:
        res = f"{self.resolution:g}".replace(".", "p")
        val = f"{self.value:g}".replace(".", "p")
        out = f"{self.flow}_r{res}_{self.param}{val}"
        if self.t_end != T_END.get(self.flow):
            out += f"_t{self.t_end:g}".replace(".", "p")
        return out + ("" if self.scheme == "default" else f"_{self.scheme}")

    def params(self) -> dict:
        return {self.param: float(self.value), **({} if self.scheme == "default" else {"scheme": self.scheme})}


def paper_reported_error(case: StudyCase) -> tuple[float | None, str]:
    """The paper's reported error for this case: (number or bound, text), (None, "") where unknown."""
    if case.flow == "poiseuille" and case.resolution == 100:
        return (0.128, "12.8 %") if case.value == 10.0 else (0.05, "< 5 %")
    return None, ""


def matrix(kind: str = "full", *, t_end: dict | None = None) -> list[StudyCase]:
    """The study's cases: ``"full"`` is the paper's matrix (Poiseuille with both solver schemes),
    plus the paper's Fig. 6 cases to t = 8 s (:data:`FIG6_FULL`); ``"quick"`` a
    CI-sized subset at resolutions 20 (Poiseuille a = 0.5 and 5, both schemes; Fig. 6 cases) and
    15 (Taylor-Couette, omega = 5 and 20)."""
    t_end = {**T_END, **(t_end or {})}
    if kind == "full":
        pois = [(r, a) for r in PAPER_POISEUILLE_RESOLUTIONS for a in PAPER_ACCELS]
        tc = [(r, w) for r in PAPER_TC_RESOLUTIONS for w in PAPER_OMEGAS]
        fig6 = FIG6_FULL
    elif kind == "quick":
        pois = [(20, 0.5), (20, 5.0)]
        tc = [(15, 5.0), (15, 20.0)]
        fig6 = [(20, a) for a in FIG6_ACCELS]
    else:
        raise MpsshearError(f"study matrix {kind!r} is unknown; use quick or full")
    cases = [StudyCase("poiseuille", float(r), "accel", float(a), t_end["poiseuille"], DT_OUT["poiseuille"], scheme)
             for scheme in SCHEMES for r, a in pois]
    cases += [StudyCase("taylor_couette", float(r), "omega", float(w), t_end["taylor_couette"], DT_OUT["taylor_couette"])
              for r, w in tc]
    cases += [StudyCase("poiseuille", float(r), "accel", float(a), FIG6_T_END, FIG6_DT_OUT) for r, a in fig6]
    return cases
