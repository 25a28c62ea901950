"""Is a run feasible? The cost of a run estimated before anything is built, and refused beyond limits.

The estimate uses the solver's own time-step rule (solver.py) at the scene's speed scale
(:func:`scenes.speed_scale`, the largest speed a start-up from rest should reach):
``dt = min(courant l0/U, diffusion l0^2/nu, 0.25 sqrt(l0/|a|), dt_out)``, steps = ``t_end/dt``
(an upper bound for a flow speeding up from rest), and the particle count of the layout
(:func:`scenes.layout_size`). The CPU time assumes :data:`US_PER_PARTICLE_STEP` (the
``benchmarks/bench_solver.py`` figure, 2.7-4.5 us on a quiet 2-core machine). A run beyond
:data:`LIMITS` raises SolverError naming the estimate and the fix, unless forced
(``--force``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import SolverError
from .scenes import layout_size, speed_scale

#: CPU cost of one particle for one step [us] (benchmarks/bench_solver.py, 10^3-10^5 particles)
US_PER_PARTICLE_STEP = 3.5

#: refused beyond these without --force: time steps, particles (memory: the pair lists and the
#: sparse pressure matrix grow with it), and particle-steps (about 2 CPU hours at 3.5 us)
LIMITS = {"steps": 1_000_000, "particles": 1_000_000, "particle_steps": 2e9}


@dataclass(frozen=True)
class Estimate:
    """A run's predicted size: ``particles``, ``steps``, the step ``dt`` [s] and what sets it,
    the speed scale ``speed`` [m/s] and the CPU time ``cpu_seconds`` [s]."""

    particles: int
    steps: int
    dt: float
    limited_by: str
    speed: float

    @property
    def cpu_seconds(self) -> float:
        return self.particles * self.steps * US_PER_PARTICLE_STEP * 1e-6


def estimate(scene: str, resolution: float, scene_p: dict, scheme: dict, t_end: float, dt_out: float) -> Estimate:
    """The predicted size of a run of ``scene`` from rest to ``t_end`` [s] (SolverError on a bad
    layout parameter, with the builder's message)."""
    particles, l0 = layout_size(scene, resolution, scene_p, scheme["re_factor"])
    nu = float(scene_p["viscosity"]) / float(scene_p["density"])
    speed = speed_scale(scene, scene_p, t_end, resolution)
    limits = {"the diffusion limit": scheme["diffusion"] * l0 * l0 / nu, "the output interval": dt_out}
    if speed > 0:
        limits[f"the Courant limit at the speed scale {speed:.3g} m/s"] = scheme["courant"] * l0 / speed
    accel = abs(float(scene_p.get("accel", 0.0) or 0.0))
    if accel > 0:
        limits["the body-force limit"] = 0.25 * math.sqrt(l0 / accel)
    limited_by = min(limits, key=limits.get)
    dt = limits[limited_by]
    return Estimate(particles, int(np.ceil(t_end / dt - 1e-9)), dt, limited_by, speed)


def _hours(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.3g} h"


#: the parameter that sets each scene's speed scale
SPEED_PARAM = {"poiseuille": "accel", "couette": "speed", "stokes_first": "speed", "taylor_couette": "omega", "cylinder_array": "reynolds"}


def check(scene: str, est: Estimate, t_end: float, force: bool) -> None:
    """Raise SolverError if ``est`` exceeds :data:`LIMITS` and ``force`` is false; the message
    names the estimate, what sets the step, the limits exceeded and the fixes."""
    over = []
    if est.steps > LIMITS["steps"]:
        over.append(f"{LIMITS['steps']:,} steps")
    if est.particles > LIMITS["particles"]:
        over.append(f"{LIMITS['particles']:,} particles")
    if est.particles * est.steps > LIMITS["particle_steps"]:
        over.append(f"{LIMITS['particle_steps']:.0e} particle-steps")
    if not over or force:
        return
    fixes = []
    if est.limited_by.startswith("the Courant"):
        fixes.append(f"lower --param {SPEED_PARAM[scene]}")
    if est.limited_by == "the diffusion limit" or est.particles > LIMITS["particles"]:
        fixes.append("coarsen --resolution")
    if est.limited_by == "the output interval":
        fixes.append("raise --dt-out")
    fixes.append("shorten --t-end")
    raise SolverError(
        f"{scene}: this run would take about {est.steps:,} time steps of {est.particles:,} particles "
        f"(dt = {est.dt:.3g} s, set by {est.limited_by}, to t = {t_end:g} s), about {_hours(est.cpu_seconds)} of CPU "
        f"at {US_PER_PARTICLE_STEP:g} us per particle-step, beyond the limit{'s' if len(over) > 1 else ''} of {' and '.join(over)}: "
        f"{', '.join(fixes[:-1]) + ' or ' if len(fixes) > 1 else ''}{fixes[-1]}, or give --force to run it anyway.")
