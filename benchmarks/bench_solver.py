"""Speed of the reference MPS solver (issue 4, item 7). Prints figures; asserts nothing about time.

1. microseconds per particle-step at about 10^3, 1,680 (the size of PySPH's example), 10^4 and
   10^5 particles (Poiseuille strips), CPU time of this process (robust on a shared machine) and
   wall time;
2. the ratio of a whole step to the neighbour search alone (goal: at most 8x);
3. the wall time to reach the steady Poiseuille wall shear within 1 % at resolution 40
   (a = 0.5 m/s^2, glycerin, H = 0.2 m), with an estimate for a weakly compressible SPH code
   at PySPH's 4.3 us per particle-step.

With ``--compare K=V,...`` (e.g. ``--compare laplacian=consistent``), item 1 is measured for the
default scheme and for the scheme with those options side by side (interleaved, twice each,
the faster of the two kept) and the ratio new/old is printed per size. ``--compare previous``
times the scheme before remeshing (:data:`PREVIOUS_DEFAULT`, issue 12) as "old" against today's
default as "new", and the cost of one remesh in steps of the same run.

With ``--matrix`` (not part of the default run, a few minutes): the solver's own velocity error
over the paper's matrix at the cheap resolutions (Poiseuille res 20 and 40, a = 0.1 ... 10, to
t = 1 s; Taylor-Couette res 15, omega = 5 ... 50, to t = 0.5 s), read back through mpsshear.

Run: ``.venv/bin/python benchmarks/bench_solver.py [--skip-steady] [--sizes 1e3,1e4,1e5] [--compare K=V,...] [--matrix]``.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # BLAS threads only fight on a shared 2-core box

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from reference_solver.neighbors import query_pairs  # noqa: E402
from reference_solver.scenes import BUILDERS, SCENES, SCHEME_DEFAULTS  # noqa: E402
from reference_solver.solver import Simulation  # noqa: E402

PYSPH_US = 4.3  # PySPH's compiled serial solver, its 1,680-particle Poiseuille example
#: the default scheme before issue 12's remeshing and rotation options became the default
PREVIOUS_DEFAULT = {"gradient_at_start": False, "residual_min": False, "repulsion": 1.0,
                    "corrective_divergence": False, "remesh_disorder": 0.0}


def strip(resolution: int, target: int, options: dict | None = None) -> Simulation:
    """A Poiseuille strip of about ``target`` particles at ``resolution`` (H / l0), a = 0.5, with
    the scheme options ``options`` over the defaults."""
    params = dict(SCENES["poiseuille"]["params"])
    l0 = params["height"] / resolution
    params["length"] = max(7, round(target / (resolution + 5))) * l0
    return Simulation(BUILDERS["poiseuille"](resolution, params, 2.1), {**SCHEME_DEFAULTS, **(options or {})})


def parse_options(text: str) -> dict:
    """``"K=V,K=V"`` -> scheme options, typed like their defaults (through the solver's own parser)."""
    from reference_solver.run import split_params

    given = dict(item.split("=", 1) for item in text.split(",") if item)
    _, scheme = split_params("poiseuille", given)
    return {k: scheme[k] for k in given}


def compare(targets: list[int], options: dict, baseline: dict | None = None) -> None:
    """Per particle-step, the scheme ``baseline`` (None: the default) against ``options``, side by
    side in this run; with the new scheme's remeshing on, also one remesh's cost in its steps."""
    old_name = "default scheme" if baseline is None else f"{baseline}"
    print(f"side by side: {old_name} (old) against {options or 'the default scheme'} (new); CPU us per "
          "particle-step, interleaved old/new/old/new, the faster of each pair")
    for target in targets:
        resolution = {1000: 20, 1680: 20, 10000: 50, 100000: 100}.get(target, 40)
        best = {}
        for _ in range(2):
            for name, opts in (("old", baseline), ("new", options)):
                sim = strip(resolution, target, opts)
                steps = max(3, min(60, int(3e5 // sim.N)))
                cpu, _, _ = per_step(sim, steps)
                best[name] = min(best.get(name, np.inf), cpu / sim.N * 1e6)
                if name == "new" and (sim.o["remesh"] or sim.o["remesh_disorder"]):
                    c0 = time.process_time()
                    for _ in range(3):
                        sim.remesh()
                    best["remesh"] = min(best.get("remesh", np.inf), (time.process_time() - c0) / 3 / sim.N * 1e6)
        remesh = (f"; one remesh = {best['remesh'] / best['new']:.2f} steps of the new scheme"
                  if "remesh" in best else "")
        print(f"  N = {sim.N:6d} (resolution {resolution}): old {best['old']:6.2f}, new {best['new']:6.2f} us/particle-step: "
              f"new/old = {best['new'] / best['old']:.3f}{remesh}")


def per_step(sim: Simulation, steps: int) -> tuple[float, float, float]:
    """(CPU s, wall s, neighbour-search CPU s) per step, after a 3-step warm-up from a moving state."""
    sim.vel[sim.fluid, 0] = 0.5  # a sheared, moving state: rows slide, the Verlet list is rebuilt
    for _ in range(3):
        sim.step(sim.time_step())
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(steps):
        sim.step(sim.time_step())
    cpu, wall = (time.process_time() - c0) / steps, (time.perf_counter() - w0) / steps
    pts = np.concatenate([sim.pos, sim._mirrors(sim.pos)])
    c0 = time.process_time()
    reps = max(3, steps)
    for _ in range(reps):
        query_pairs(pts, sim.r_e + sim.skin, sim.scene.box)
    search = (time.process_time() - c0) / reps
    return cpu, wall, search


def wall_shear(sim: Simulation) -> float:
    """Mean bottom-wall shear stress [Pa]: least squares u = b y + c y^2 (no slip) over y <= 4 l0."""
    f = sim.fluid & (sim.pos[:, 1] <= 4.01 * sim.l0)
    y, u = sim.pos[f, 1], sim.vel[f, 0]
    (b, _c), *_ = np.linalg.lstsq(np.stack([y, y * y], 1), u, rcond=None)
    return sim.scene.viscosity * b


def steady(resolution: int = 40) -> None:
    sim = strip(resolution, 0)
    s = sim.scene
    tau_steady = s.density * s.accel[0] * 0.1  # rho a h
    c0, w0 = time.process_time(), time.perf_counter()
    t_check, hit = 0.25, None
    while sim.t < 40.0:
        remaining = t_check - sim.t  # equal steps onto the check time, as run_scene does
        sim.step(remaining / max(1, int(np.ceil(remaining / sim.time_step() - 1e-9))))
        if sim.t >= t_check - 1e-12:
            t_check += 0.25
            if abs(wall_shear(sim) / tau_steady - 1.0) < 0.01:
                hit = sim.t
                break
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    if hit is None:
        print("  steady wall shear not reached within 1 % by t = 40 s")
        return
    nu = s.viscosity / s.density
    k = 2 * np.arange(2000) + 1  # start-up wall shear, PHYSICS.md section 3
    rate = s.accel[0] * 0.2 / (2 * nu) - np.sum(4 * s.accel[0] * 0.2 / (nu * np.pi**2 * k**2) * np.exp(-(k**2) * np.pi**2 * nu * hit / 0.2**2))
    note = (f"  (at that time the start-up solution is {100 * (1 - s.viscosity * rate / tau_steady):.2f} % below steady and the "
          f"fitted estimate {100 * (wall_shear(sim) / (s.viscosity * rate) - 1):+.2f} % off it; simulating to t = 16 s costs "
          f"about {cpu * 16 / hit:.0f} s CPU)")
    u_max = s.accel[0] * 0.2**2 / (8 * nu)
    # weakly compressible SPH: c0 = 10 u_max, dt = min(0.25 h / c0, 0.125 h^2 / nu) with h = l0
    dt_wc = min(0.25 * sim.l0 / (10 * u_max), 0.125 * sim.l0**2 / nu)
    wc_cost = hit / dt_wc * sim.N * PYSPH_US * 1e-6
    print(f"  resolution {resolution}, {sim.N} particles: wall shear within 1 % of rho a h = {tau_steady:.4g} Pa at t = {hit:.2f} s "
          f"(analytic: t = 16 s) after {sim.steps} steps")
    print(f"  cost: {wall:.1f} s wall, {cpu:.1f} s CPU = {cpu / sim.steps / sim.N * 1e6:.2f} us per particle-step")
    print(f"  a weakly compressible SPH run at {PYSPH_US} us/particle-step would need {hit / dt_wc:.0f} steps "
          f"(dt = {dt_wc:.2e} s) = {wc_cost:.0f} s: ratio {wc_cost / cpu:.1f}x in our favour (estimate)")
    print(note)


def matrix() -> None:
    """Velocity error and disorder of the reference solver over the paper's matrix (cheap rows)."""
    import json
    import tempfile

    import mpsshear
    from mpsshear import analytic

    import reference_solver

    cases = [("poiseuille", res, {"accel": a}, 1.0) for res in (20, 40) for a in (0.1, 0.2, 0.5, 1, 2, 5, 10)]
    cases += [("taylor_couette", 15, {"omega": w}, 0.5) for w in (5, 10, 20, 50)]
    print("paper matrix, reference solver velocity error at t_end (relative L2 of the velocity vectors)")
    with tempfile.TemporaryDirectory() as tmp:
        for k, (scene, res, params, t_end) in enumerate(cases):
            c0 = time.process_time()
            try:
                out = reference_solver.run_scene(scene, resolution=res, params=params, t_end=t_end, dt_out=t_end,
                                                 out_dir=f"{tmp}/{k}", progress=False)
            except reference_solver.SolverError as error:
                print(f"  {scene:15s} res {res:4g} {params}: FAILED {error}")
                continue
            ds = mpsshear.open_series(out)
            case = json.loads(ds.attrs["case"])
            fluid = ds.kind.values[-1] == 0
            x, v = ds.position.values[-1][fluid], ds.velocity.values[-1][fluid]
            exact = analytic.velocity(case, x, t_end)
            err = np.linalg.norm(v - exact) / np.linalg.norm(exact)
            spread = np.std(ds.number_density.values[-1][fluid] / ds.number_density.values[0][fluid])
            print(f"  {scene:15s} res {res:4g} {json.dumps(params):16s}: error {100 * err:6.2f} %, "
                  f"disorder {100 * spread:5.2f} %, {time.process_time() - c0:6.1f} s CPU")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e3,1680,1e4,1e5", help="particle counts (1680: the size of PySPH's example)")
    ap.add_argument("--skip-steady", action="store_true")
    ap.add_argument("--matrix", action="store_true", help="only the paper-matrix velocity errors")
    ap.add_argument("--compare", default="", help="scheme options K=V,... timed side by side with the default scheme, or 'previous'")
    args = ap.parse_args()
    if args.matrix:
        matrix()
        return
    targets = [int(float(v)) for v in args.sizes.split(",")]
    if args.compare == "previous":
        compare(targets, {}, PREVIOUS_DEFAULT)
    elif args.compare:
        compare(targets, parse_options(args.compare))
    print("reference solver speed (CPU time of this process; wall time in brackets)")
    for target in targets:
        resolution = {1000: 20, 1680: 20, 10000: 50, 100000: 100}.get(target, 40)
        sim = strip(resolution, target)
        steps = max(3, min(60, int(3e5 // sim.N)))
        cpu, wall, search = per_step(sim, steps)
        print(f"  N = {sim.N:6d} (resolution {resolution}): {cpu / sim.N * 1e6:6.2f} us/particle-step "
              f"[{wall / sim.N * 1e6:.2f}], {cpu * 1e3:8.2f} ms/step; neighbour search {search * 1e3:7.2f} ms: "
              f"step/search = {cpu / search:.1f}x; vs PySPH {PYSPH_US} us: {PYSPH_US / (cpu / sim.N * 1e6):.2f}x; "
              f"PPE {sim.solver.method} ({sim.solver.iterations} CG its)")
    if not args.skip_steady:
        print("time to the steady Poiseuille wall shear:")
        steady()


if __name__ == "__main__":
    main()
