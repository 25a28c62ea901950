"""Speed of the wall-shear estimators on a body (issue 18, "Speed"): a 3D sphere and a 2D strip.

Side by side in one run, on each scene: (a) a bare cKDTree build over the fluid plus one
fixed-radius ball query of the wall points at the default method's radius, (b)
``wall_shear(method="quadratic")``, (c) the default method; printed as the ratios b/a and c/a.
Then (c) on the sphere is profiled (cProfile, the top 15 by cumulative time) and run again on the
same sphere in a larger box (the same near-wall fluid, 2.5x the far fluid): the functions whose
own time grows with the far fluid are those that scan the whole snapshot rather than the fluid
near the walls. The profile and that list go to ``docs/benchmarks/bench_bodies_profile.txt``.

Scenes:

- sphere: a/l0 = 20, the fluid a cubic lattice (59 points a side, the sphere at its centre) kept at
  r >= a + l0 and jittered by +-0.15 l0 (uniform per axis), the wall row on the sphere (a
  Fibonacci lattice of 4 pi a^2 / l0^2 points) and 2 dummy rows inside at a - l0, a - 2 l0; Stokes
  flow past the sphere at rest (velocity and pressure), no surface declared (the case schema has no
  sphere yet): about 181k particles, 5k wall points.
- strip: the steady Poiseuille strip of ``bench_estimators.py`` section 1 (resolution 20, 5e4
  columns: 9.5e5 fluid, 1e5 wall points), the README's "1.64x a bare cKDTree" figure.

Measured 2026-12-25 before the speed work of issue 18 (``bench_bodies.py``, best of 3; 2 cores at load
average 12-20 from other sessions, so the wall clock is mostly waiting: the CPU columns are the figures
to compare; wall_pressure not yet attached to every method):

    scene                       particles  walls   wall clock: a / b / c [s]   b/a   c/a   CPU: a / b / c [s]   b/a   c/a
    sphere a/l0 = 20, 3D          180,373  5,027   1.19 / 10.5 / 25.9          8.8  21.7   0.106 / 0.665 / 1.462  6.3  13.8
    strip res 20, 5e4 l0, 2D    1,250,000  1e5     2.21 / 23.3 / 17.6         10.5   8.0   0.584 / 1.916 / 2.549  3.3   4.4

(the issue's figures, measured before: sphere default 14.9x, quadratic 5.2x; the strip 1.64x for
quadratic on a quiet machine.) Then the wall pressure (a 20-column cubic fit over 1.5 radii) was
attached to every method, and the speed work of h/speed followed: before / after it, consecutive runs
of the same ``timed`` (best of 2, CPU, load average 3 on 2 cores):

    scene                         before: b/a   c/a    after: b/a   c/a
    sphere a/l0 = 20, undeclared          29.8  35.9          19.4  21.1
    sphere a/l0 = 20, declared            29.3  27.7          20.9  20.3
    strip res 20, 5e4 l0, 2D               2.5   2.6           2.7  3.4 (2.8 in the run of this script beside it)

with the per-point wall shear stress and wall pressure of both methods identical to the bit on the
sphere (undeclared, declared) and the 5e3-column strip. What changed: the orientation of the rough
normals of an undeclared wall reads the fluid band within its reach (a tree over it, not over every
fluid particle); the 3D extent check reads a strided sample; the spacing check's windows scan one
contiguous column; the balance's pressure fit and the wall pressure share one gather (the same samples);
the per-sample frames of estimated curved walls are formed from column gathers; the cubic and
tangential designs are formed in place. The default's CPU against the box (``box_growth``, the same
sphere and near-wall fluid): 1.00 / 0.94 / 1.00 at 1.8e5 / 6.8e5 / 1.6e6 particles (the bare search
0.10 / 0.26 / 0.65 s): it no longer grows with the whole snapshot. Still far from 3x on the sphere:
the pressure fits over 1.5 radii (about 1.7e6 sample pairs at 5,027 wall points: ``compatible``'s
10-column field fit and the wall pressure's 20-column fit, normal matrices by group sums) are most of
the time. The profile: docs/benchmarks/bench_bodies_profile.txt.

Then issue 18's speed work on the fits (h/fits, with h/scan's one search per scene merged): one pressure fit for
the wall pressure and the balance's tangential gradient (a cubic at the resolution indicator's 4.6 spacings in
3D, the shear fit's and indicator's samples; 1.5 radii in 2D; docs/bodies.md "One pressure fit"),
``batched_lstsq`` by blocks of BLAS products (groups padded to their block's largest count, <= 32 MB a block)
with the plain inverse where no eigenvalue is cut. Before / after, CPU, best of 2, consecutive runs of
``timed`` on a quiet machine (load average 0.6 on 2 cores; before = main at the start of that work):

    scene                         before: b/a   c/a    after: b/a   c/a   (this script's own run after: b/a  c/a)
    sphere a/l0 = 20, undeclared          20.8  23.1           7.6   7.6                                  8.1  8.8
    sphere a/l0 = 20, declared            20.6  20.2           6.4   6.5                                  7.8  7.7
    strip res 20, 5e4 l0, 2D               3.6   3.4           3.5   2.9                                  2.3  3.4

Not within 3x on the sphere. The default's profile there (quiet, CPU 0.66 s against the bare search's
0.085 s): the pressure fit 0.37 s (the one search and per-sample frames of 7.9e5 pairs 0.11 s, the 20-column
fit 0.22 s, of which 0.09 s the 5,027 small eigenvalue and inverse problems), build_scene 0.19 s, the shear
fit and the resolution indicator 0.07 s, particle checks 0.02 s (docs/benchmarks/bench_bodies_profile.txt).
3x is 0.25 s: it would take the quadratic pressure fit at the shear fit's radius
(``wall_pressure.PRESSURE_BASIS = "quadratic"``: about 0.15 s less, the wall pressure at twice the error)
and a scene built in a third of today's time.

2026-12-25, h/lsq (the fits; measured with ``benchmarks/sphere_speed.py``, CPU, best of 3, interleaved
with main's code on the same machine, load average 1.4-2.3 on 2 cores, three runs): the default against the bare
search, sphere a/l0 = 20 undeclared 8.0-8.6x -> 6.2-6.4x (0.69-0.74 -> 0.52-0.57 s), declared 6.4-7.0x ->
4.7-5.1x (0.53-0.57 -> 0.41-0.44 s). The fits' own CPU (the pressure fit without its search, the shear fits, the
resolution indicator) 0.27-0.30 -> 0.12 s (2.3x): the pressure cubic formed block by block from (d, s) inside
``batched_lstsq`` (no (P, 20) design, no Fortran->C copy), blocks of 2 MB padded with a zero sample (no weight
pass), the condition's eigenvalues only where the Frobenius bound does not settle ``MAX_CONDITION``, the
indicator's cubic fitted in the pressure fit's blocks (the same samples in 3D). Results identical to round-off
(wall shear stress and wall pressure within 1.2e-12 of the maximum, statuses equal, on 7 scenes).

2026-12-25, h/build (building the scene, issue 18): the rough normals' search among an undeclared wall's
particles is a self-join (``neighbors.pairs_self``) cut to every smaller neighbourhood (``neighbors.pairs_among``:
the refine, the osculating surfaces, the density elements; a second search among the facing row where it is a
small part of the wall-kind rows or the surface points stand off them, SPH), the refine's quadric fit reused by
the osculating surfaces, the 3x3 PCA eigenpairs in closed form (LAPACK where the two smallest are within 1 % of
the spread), the group sums in one ``np.add.reduceat`` a block, the orientation's 16-nearest sums over a narrower
band, 3D surface elements and facing candidates from k-nearest queries, the sphere's Voronoi areas from its hull
directly (``geometry.rows.spherical_cell_areas``), and the spacing and coincident-particle checks cheaper for the
same answers. CPU, best of 5, interleaved runs of the start commit (4cb4619) and the branch, load average 1.5-2
on 2 cores: ``build_scene`` alone by ``benchmarks/bench_scene.py``, the default ``wall_shear`` against the bare
cKDTree build + ball query as in this script (two runs of the branch around one of the start):

    a/l0 = 20 sphere     build_scene before / after [s]    wall_shear default / bare search, before / after
    undeclared           0.202 / 0.088  (0.44)             8.7x / 6.9x   (0.709 s / 0.552-0.625 s, bare 0.08-0.09 s)
    declared             0.069 / 0.032  (0.47)             7.1x / 6.4x   (0.633 s / 0.535-0.576 s)
    SPH rows, a/l0 = 10  0.089 / 0.051  (0.57)             (undeclared)

check_spacing 30 -> 15 ms, particle_checks.screen 24 -> 9 ms. The normals, elements and curvatures equal
before's to 1e-15 relative (sphere centres 6e-14 of the largest; declared sphere elements 1.7e-12: the Voronoi
triangles summed in another order), wall_shear_stress within 9e-13 and wall_pressure within 1.2e-11 of its
largest value on the 7 scenes of the check, every status equal. Short of a third for the undeclared build: left
are the orientation's 16-nearest query (~17 ms, the same neighbours kept), the rough and refined PCA and the
quadric fit over 3.6e5 and 1.4e5 pairs (~25 ms), the facing masks, densities and elements (~20 ms).

Then (h/gather, 2026-12-25) the scene's searches and the samples (``benchmarks/bench_gather.py``: CPU of
``gather`` + ``pairs_within`` inside one default ``wall_shear``; benchmarks/sphere_speed.py for the ratios):
the sphere's samples formed block by block in cache from the pairs' offsets and velocity rows (no frames,
positions, velocities or copies), the per-wall dot products in blocks, the k-nearest trees built as
``pairs_within``'s. (The branch also had a hand-written cell-grid search for open boxes and a cache of
searches; the integrator left both out: cKDTree is the neighbour search here, and build_scene's one search
among the wall particles is h/build's explicit ``pairs_self`` / ``pairs_among``. The table below is the
branch's, with them.) main / this branch, three alternating runs of each (best of 3 calls a run; the best run and the
spread), CPU, load average 0.9-1.3 on 2 cores:

    sphere a/l0 = 20          gather + pairs_within [s]        wall_shear [s]            ratio to the bare search
    undeclared                0.160-0.198 / 0.098-0.106        0.61-0.69 / 0.55-0.61     8.3-8.4 / 7.3-7.4
    declared                  0.113-0.144 / 0.082-0.090        0.50-0.54 / 0.46-0.51     6.8 / 6.2-6.4

(results on sphere_speed.py's 7 scenes: wall shear stress and wall pressure within 1.3e-11 of max of main's,
statuses equal; measure_bodies_targets.py 3: every figure as listed there). Not the half the part aimed
at on the declared sphere: the search (0.035-0.045 s for 785k pairs with the cell grid) and the
sphere components (0.016 s, ~50 passes a pair) are near what numpy column operations give; inside
``wall_shear`` the first touch of the gather's pair arrays costs 3-15k page faults (up to 0.04 s, with
glibc's default trimming; none with ``MALLOC_TRIM_THRESHOLD_`` and ``MALLOC_MMAP_THRESHOLD_`` large).

Then (h/build2, 2026-12-25) the undeclared scene build and the checks before it, on what decides their
answers: ``particle_checks.screen`` gathers no particle for declared-surface checks when none is declared;
``check_spacing`` searches the windows' nearest distances up to the band's top (a median inside it is exact,
one beyond it is measured again) and, as ``wall_shear`` calls it (``verdict_only``), stops once the windows
measured prove the median inside the band (3 of 4 windows here; a contradiction is measured in full, for its
message); the facing test with the refined normals reuses the first test's candidates where the search centre
moved less than ``rows.FACING_SLACK`` (the shadow region stays inside the old search: the same mask); an
undeclared 3D scene's 4-nearest surface elements come from the refine's pairs in hand (the same distances,
summed in the same order); leaves of 32 in the orientation's 16-nearest tree. CPU of the three calls as
``wall_shear`` makes them on the undeclared a/l0 = 20 sphere (arguments captured from one call, best of 5 calls,
three alternating runs of HEAD-before / after, load average 1.4-1.7 on 2 cores):

    build_scene      0.105-0.106 / 0.101-0.103 s
    check_spacing    0.021-0.022 / 0.013 s
    screen           0.012-0.013 / 0.008 s
    together         0.138-0.141 / 0.122-0.125 s   (0.88; the aim was 0.6)

Scene arrays (normals, points, elements, curvatures, flags, kept fluid) equal to the bit; sphere_speed.py's
7 scenes within 9.2e-13 (shear) and 8.6e-12 (pressure) of max of ref_main, statuses equal. Short of the aim:
left are the orientation's 16-nearest query (15 of its 21 ms are cKDTree's query itself; a thinner fluid band
saves 3 ms on MPS rows but costs 8 ms on SPH rows), the rough self-join and PCA over 3.6e5 pairs (~15 ms),
the refine's PCA and quadric fit over 1.4e5 (~18 ms) and the osculating surfaces (~9 ms).

Then (h/gather2, 2026-12-25, round 2 of the search and the samples): the sphere pass
(``sphere_foot_components``) forms the samples' tangential coordinates ``s`` in its own blocks from the t0 it
already gathers (``along=``; before, a separate ``along_table`` pass over the 785k pairs: 7.5 ms alone, now
~1 ms inside the pass), one body's and all-osculating-sphere walls are decided on the 5,027 walls rather than
per pair, a table of sides all +1 skips the products by it, and a request for no walls skips the pass over the
kept pairs (1.7 ms). The same bits as before (every Samples array equal; wall_shear_stress bit-equal in one
process, old vs new). CPU in ``gather`` (its ``_gather`` + ``_served``) inside one default ``wall_shear``, the
start commit's gather (67191a4) and the branch's alternating in one process, best of 8 each, load 2.3-3.8 on
2 cores (``benchmarks/gather_side_by_side.py --other <67191a4's src>``): undeclared 0.130 -> 0.117 s (0.90;
0.88 in a second run), declared 0.149 -> 0.140 s (0.94-0.95); the first ``_gather`` alone,
interleaved: undeclared 0.91-0.93, declared 0.95-0.97. The whole default (this script's table, two alternating
runs, best): undeclared 0.466 -> 0.432 s, declared 0.400 -> 0.390 s, c/a1 3.30 -> 3.22 and 2.79 -> 2.53, within
the load's noise. Far from the 0.65 aimed at: ``pairs_within`` is ~70 % the cKDTree dual-tree query itself
(sparse_distance_matrix over 54k near-wall fluid x 5,027 wall points, 785k pairs: 0.035 s quiet; leafsize 8-64,
balanced_tree, compact_nodes tried: the default 16 / sliding midpoint / no shrinking is the fastest build +
query; query_ball_point with lists 2x slower), and the sphere pass is ~80 element passes a pair. Tried and left
out: the tree's own distances instead of the displacements' lengths (bit-equal without periodic axes, no
measurable gain); the sphere pass on (3, B) row blocks (one gather and one reduce per vector, fewer calls):
5-7 % slower than the column loop. Left: the per-pair arrays' first touch inside ``wall_shear`` (the same gather
costs 0.09-0.10 s called alone, 0.12-0.14 s inside: page faults of ~75 MB of fresh pair arrays).

2026-12-25, h/lsq2 (the pressure fit's solve, issue 18 round 2). The fit reads its inverse normal matrix in three
columns (the value's and the gradient's standard errors) and its condition only against ``MAX_CONDITION``: a block
of fits that a Cholesky factorisation of ``A - (|A|_F / 500^2) I`` proves below the limit (70 of the 73 blocks on
the undeclared a/l0 = 20 sphere) takes one LU solve for the coefficients and those columns instead of the inverse
and the Frobenius bound (``batched_lstsq(..., inverse_columns=...)``); the blocks are gathered straight from the
caller's arrays (padded lanes zeroed in the block; before, padded copies of the coordinates and right-hand sides,
~44 MB); the unweighted residuals are formed as (n, k, width) rows and summed along them (the indicator's 4-column
fit over the same blocks cost 27 ms of the call's ~120 ms, most of it tiny per-group products). CPU of the
pressure fit's own ``batched_lstsq`` call (its inputs captured on the undeclared sphere; main's lsq.py and the
branch's in one process, 40 interleaved pairs, load average 2.3-2.7 on 2 cores, ``make test`` of another session
running): median ratio of the pairs 0.875 and 0.887 in two runs (quartiles 0.77-0.93), best-of ratio 0.86-0.93
(0.12-0.14 s -> 0.10-0.12 s); the block solves alone (the 73 blocks' normal matrices replayed) 36.6 -> 28.8 ms
(0.79). The target, 0.6, is not reached: the LAPACK part is at numpy's floor for 5,027 20x20 systems (cholesky
6 ms + solve 15 ms against inv 27 ms; scipy's batched solve and cho_solve are slower), and the rest is the
blocks' BLAS products (the rank-k updates ~21 ms; the right-hand sides as extra columns of one update: no
faster), the cubic's fill (~13 ms) and gathers (~13 ms), the indicator's fit and ~100 numpy calls a block;
1-16 MB blocks measured again, 2 MB still the best. The whole default call moves by about 0.01-0.015 s, within
the noise of the shared machine (alternating runs of main and the branch, undeclared 0.45-0.50 s both). Results:
wall shear stress equal to main's to 1e-13, wall pressure within 9.9e-12 of its maximum of main-before-round-1's on
the 7 scenes (main: 8.6e-12; the declared sphere 1.1e-12 -> 9.9e-12: an LU solve's round-off against the
inverse's at design conditions up to 500), statuses equal.

Asserts nothing; times are the best of ``--repeat`` calls (the machine is shared), the ratios are
what to compare. Run: ``.venv/bin/python benchmarks/bench_bodies.py [--quick]`` (``--quick``: a/l0
= 10 and a 5e3-column strip).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import mpsshear
from mpsshear import estimators, synthetic
from mpsshear.estimators import resolution, wall_pressure
from mpsshear.estimators.status import FAILED, FLAGS
from mpsshear.datamodel import DUMMY, FLUID, WALL, case_of, snapshot_dataset
from timing import best_of  # benchmarks/timing.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
PROFILE = ROOT / "docs" / "benchmarks" / "bench_bodies_profile.txt"
GLYCERIN = synthetic.GLYCERIN


def cpu_of(fn, repeat):
    """Smallest process CPU time [s] of ``repeat`` calls of ``fn`` (steadier than the wall clock on a
    machine with more runnable processes than cores)."""
    return best_of(fn, repeat, clock=time.process_time)[0]


# ----------------------------------------------------------------------------------------------
# Scenes


def fibonacci_sphere(radius: float, spacing: float) -> np.ndarray:
    """About 4 pi radius^2 / spacing^2 points (n, 3) [m] spread evenly on a sphere about the origin."""
    n = max(int(round(4 * np.pi * radius**2 / spacing**2)), 1)
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    rho = np.sqrt(1 - z**2)
    return radius * np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def stokes_sphere(x: np.ndarray, radius: float, speed: float, viscosity: float) -> tuple[np.ndarray, np.ndarray]:
    """Stokes flow past a sphere of ``radius`` [m] at rest at the origin, uniform stream ``speed``
    [m/s] along x far away: velocity (n, 3) [m/s] and pressure (n,) [Pa] at ``x`` (n, 3) [m]."""
    r = np.linalg.norm(x, axis=1)[:, None]
    e = x / r
    u_inf = np.array([speed, 0.0, 0.0])
    ue = (e @ u_inf)[:, None]
    a = radius
    u = u_inf - 0.75 * a / r * (u_inf + ue * e) - 0.25 * a**3 / r**3 * (u_inf - 3 * ue * e)
    p = -1.5 * viscosity * a * (x @ u_inf) / r[:, 0] ** 3
    return u, p


def sphere_scene(a_over_l0: float = 20, *, half_width: int = 29, jitter: float = 0.15, spacing: float = 1e-3,
                 speed: float = 1e-3, seed: int = 0):
    """The sphere scene of the module docstring: a snapshot Dataset (fluid, wall, dummy; velocity and
    pressure) with its case (one undeclared wall ``sphere``). ``half_width``: the fluid lattice spans
    -half_width..half_width spacings along each axis."""
    rng = np.random.default_rng(seed)
    a = a_over_l0 * spacing
    g = np.arange(-half_width, half_width + 1) * spacing
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    fluid = lattice[np.linalg.norm(lattice, axis=1) >= a + spacing - 1e-12]
    fluid = fluid + rng.uniform(-jitter, jitter, fluid.shape) * spacing
    rows = [fibonacci_sphere(a - k * spacing, spacing) for k in range(3)]
    position = np.concatenate([fluid, *rows])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(rows[0]), WALL),
                           np.full(len(rows[1]) + len(rows[2]), DUMMY)]).astype(np.int8)
    u, p = stokes_sphere(fluid, a, speed, GLYCERIN["viscosity"])
    velocity = np.zeros_like(position)
    pressure = np.zeros(len(position))
    velocity[: len(fluid)], pressure[: len(fluid)] = u, p
    case = {"schema": "mpsshear-case/1", "dimension": 3, "fluid": dict(GLYCERIN), "spacing": spacing,
            "periodic": {}, "kinds": None, "walls": [{"name": "sphere", "surface": None, "motion": None}],
            "reference": None}
    attrs = {"source_format": "synthetic", "solver": "mpsshear-synthetic", "time_source": "file", "skipped": [],
             "files": [], "wall_surface_offset_spacings": 0.0}
    return snapshot_dataset(position, velocity, kind, 0.0, arrays={"pressure": pressure}, attrs=attrs, case=case)


def declared_sphere(ds):
    """``ds`` (a :func:`sphere_scene`) with its wall declared: ``{"sphere": {"center": 0, "radius": a}}``, a
    the radius of the wall row (the surface the particles stand on)."""
    case = dict(case_of(ds))
    wall = ds["position"].values[0][ds["kind"].values[0] == WALL]
    radius = float(np.median(np.linalg.norm(wall, axis=1)))
    case["walls"] = [{"name": "sphere", "surface": {"sphere": {"center": [0.0, 0.0, 0.0], "radius": radius}},
                      "motion": None}]
    out = ds.copy()
    out.attrs["case"] = json.dumps(case)
    return out


def strip_scene(columns: int):
    """The steady Poiseuille strip of bench_estimators.py section 1 (resolution 20, ``columns`` l0 long)."""
    return synthetic.poiseuille_channel(20, strip_length=columns * 0.2 / 20)


# ----------------------------------------------------------------------------------------------
# (a) the bare search


def bare_inputs(ds, points: np.ndarray):
    """(a)'s inputs: the fluid positions, ``points`` and the tree's ``boxsize``; with periodic axes
    (the strip) the tree is periodic in them as in bench_estimators.py (positions shifted into the box)."""
    pos = ds["position"].values[0]
    fluid = pos[ds["kind"].values[0] == FLUID]
    periodic = case_of(ds).get("periodic") or {}
    boxsize = None
    if periodic:
        shift, boxsize = np.zeros(pos.shape[1]), np.zeros(pos.shape[1])
        for k, axis in enumerate("xyz"[: pos.shape[1]]):
            if axis in periodic:
                start, end = periodic[axis]
                shift[k], boxsize[k] = -start, end - start
            else:  # not periodic: shifted to positive coordinates, in a box far larger than the scene
                shift[k], boxsize[k] = 1.0 - min(fluid[:, k].min(), points[:, k].min()), 1e6
        fluid, points = np.mod(fluid + shift, boxsize), np.mod(points + shift, boxsize)

    return fluid, points, boxsize


def bare_search(fluid: np.ndarray, points: np.ndarray, boxsize, radius: float):
    """(a): a cKDTree build over ``fluid`` plus a ball query of ``points`` at ``radius`` [m]."""
    return cKDTree(fluid, boxsize=boxsize).query_ball_point(points, radius, return_sorted=False)


# ----------------------------------------------------------------------------------------------
# Runs


def search_reach(ds, radius: float) -> float:
    """The radius [m] of the default's one neighbour search per scene (``wall_shear``'s ``gather_reach``):
    the largest of the shear fit's ``radius``, the resolution indicator's and the wall pressure's reach."""
    spacing = float(case_of(ds)["spacing"])
    dim = int(ds.sizes["axis"])
    reach = max(radius, resolution.RADIUS * spacing)
    return max(reach, wall_pressure.largest_reach(dim, radius, spacing)) if "pressure" in ds else reach


def timed(ds, repeat: int) -> dict:
    """(a), (a1) (the bare search at the default's search reach), (b), (c) and (c1) (the default on the
    snapshot without its pressure field: no wall pressure, no balance) on ``ds``, wall clock and CPU,
    interleaved per repeat so that a change of load hits them alike; the best of ``repeat``."""
    default = estimators.DEFAULT_METHOD
    bare_ds = ds.drop_vars("pressure") if "pressure" in ds else ds
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # the default as a user calls it (no method: a balance term unknown is said once per wall, status ok);
        # method="compatible" by name would flag every such point balance_unknown
        results = {"quadratic": mpsshear.wall_shear(ds, method="quadratic"), default: mpsshear.wall_shear(ds)}  # warm
        mpsshear.wall_shear(bare_ds)
        res = results[default]
        radius = float(res.attrs["radius"])
        reach = search_reach(ds, radius)
        fluid, points, boxsize = bare_inputs(ds, res["position"].values[0])
        calls = {"quadratic": lambda: mpsshear.wall_shear(ds, method="quadratic"),
                 default: lambda: mpsshear.wall_shear(ds),
                 "no_pressure": lambda: mpsshear.wall_shear(bare_ds),
                 "bare": lambda: bare_search(fluid, points, boxsize, radius),
                 "bare_reach": lambda: bare_search(fluid, points, boxsize, reach)}
        wall = {k: np.inf for k in calls}
        cpu = dict(wall)
        for _ in range(repeat):
            for key, call in calls.items():
                wall[key] = min(wall[key], best_of(call, 1)[0])
                cpu[key] = min(cpu[key], cpu_of(call, 1))
    status = res["status"].values[0]
    return {"wall": wall, "cpu": cpu, "default": default, "walls": int(res.sizes["wall"]), "radius": radius,
            "reach": reach, "particles": int(ds.sizes["particle"]), "fluid": int((ds["kind"].values[0] == FLUID).sum()),
            "ok": float(np.mean(status == 0)), "trusted": float(np.mean(status < FAILED)),
            "flags": {name: int(np.sum(status == code)) for name, code in FLAGS.items() if np.any(status == code)},
            "radius_q": float(results["quadratic"].attrs["radius"])}


def report(name: str, row: dict) -> str:
    d = row["default"]
    t = row["cpu"]
    return (f"{name:<28s} {row['particles']:>9,d} {row['walls']:>7,d} | {t['bare']:>7.3f} {t['bare_reach']:>7.3f} "
            f"{t['quadratic']:>7.3f} {t[d]:>7.3f} {t['no_pressure']:>7.3f} | {t['bare_reach'] / t['bare']:>5.2f} "
            f"{t['quadratic'] / t['bare']:>5.2f} {t[d] / t['bare']:>5.2f} {t['no_pressure'] / t['bare']:>5.2f} "
            f"{t[d] / t['bare_reach']:>5.2f} | wall clock c/a {row['wall'][d] / row['wall']['bare']:>5.2f}")


def profile_default(ds, top: int = 15, runs: int = 2) -> tuple[str, dict]:
    """cProfile (CPU time) of the default method on ``ds``: the text of the top ``top`` by cumulative
    time of the first of ``runs`` calls, and per function the smallest cumulative time over them."""
    texts, own = [], {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mpsshear.wall_shear(ds)  # warm: imports and caches out of the profile
        for _ in range(runs):
            prof = cProfile.Profile(time.process_time)
            prof.enable()
            mpsshear.wall_shear(ds)
            prof.disable()
            text = io.StringIO()
            stats = pstats.Stats(prof, stream=text)
            stats.sort_stats("cumulative").print_stats(top)
            texts.append(text.getvalue())
            for key, (t, calls) in own_times(stats).items():
                own[key] = (min(t, own.get(key, (np.inf, 0))[0]), calls)
    return texts[0], own


def own_times(stats: pstats.Stats) -> dict:
    """Per function ``file:line(name)``: (cumulative time [s], calls)."""
    out = {}
    for (path, line, name), (_, calls, _, cumtime, _) in stats.stats.items():
        out[f"{Path(path).name}:{line}({name})"] = (cumtime, calls)
    return out


def growth(a: dict, b: dict, n_small: int, n_large: int, top: int = 25) -> list[str]:
    """The functions whose cumulative time (:func:`profile_default`) grows most from the small box
    ``a`` to the large ``b`` (the same near-wall fluid; the whole snapshot ``n_small`` -> ``n_large``
    particles), with their growth ratio (the callers of a growing function grow with it)."""
    rows = []
    for key, (t_large, calls) in b.items():
        t_small = a.get(key, (0.0, 0))[0]
        if t_large - t_small > 0.01:
            rows.append((t_large - t_small, key, t_small, t_large, calls))
    rows.sort(reverse=True)
    out = [f"growth of cumulative CPU time (the smaller of two profiled calls), whole snapshot {n_small:,d} -> {n_large:,d} particles ({n_large / n_small:.2f}x), "
           "the same near-wall fluid; a ratio near the particles' grows with the whole snapshot:",
           f"{'added s':>8} {'small s':>8} {'large s':>8} {'ratio':>6} {'calls':>6}  function"]
    for added, key, t_small, t_large, calls in rows[:top]:
        ratio = t_large / t_small if t_small > 0 else float("inf")
        out.append(f"{added:8.3f} {t_small:8.3f} {t_large:8.3f} {ratio:6.2f} {calls:6d}  {key}")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a/l0 = 10 and a 5e3-column strip")
    parser.add_argument("--repeat", type=int, default=3, help="calls per timing, the best kept (default 3)")
    parser.add_argument("--profile-only", action="store_true", help="skip the timing table: the profile only")
    parser.add_argument("--profile", type=Path, default=PROFILE, help=f"the profile's text file (default {PROFILE})")
    args = parser.parse_args(argv)
    a_l0, half, columns = (10, 15, 5000) if args.quick else (20, 29, 50000)
    t0 = time.perf_counter()
    sphere = sphere_scene(a_l0, half_width=half)
    strip = strip_scene(columns)
    print(f"scenes built in {time.perf_counter() - t0:.1f} s; default method {estimators.DEFAULT_METHOD!r}")
    print(f"CPU [s], the best of {args.repeat} interleaved calls each; ratios of CPU")
    print(f"{'scene':<28s} {'particles':>9s} {'walls':>7s} | {'(a)':>7s} {'(a1)':>7s} {'(b)':>7s} {'(c)':>7s} {'(c1)':>7s} | "
          f"{'a1/a':>5s} {'b/a':>5s} {'c/a':>5s} {'c1/a':>5s} {'c/a1':>5s} |")
    rows = {}
    scenes = ((f"sphere a/l0 = {a_l0:g}, 3D", sphere), (f"sphere a/l0 = {a_l0:g}, declared", declared_sphere(sphere)),
              (f"strip res 20, {columns} l0, 2D", strip))
    for name, ds in () if args.profile_only else scenes:
        rows[name] = timed(ds, args.repeat)
        print(report(name, rows[name]), flush=True)
    print("(a) cKDTree build over the fluid + ball query of the wall points at the default's radius; (a1) the same at "
          "the default's search reach (its one search per scene: the cubic pressure fit's and the resolution indicator's "
          "4.6 spacings in 3D); (b) wall_shear(method='quadratic'); (c) the default; (c1) the default on the snapshot "
          "without its pressure field (no wall pressure, no momentum balance)")
    for name, row in rows.items():
        print(f"  {name}: radius {row['radius']:.4g} m, search reach {row['reach']:.4g} m (quadratic {row['radius_q']:.4g} m); "
              f"{100 * row['ok']:.1f} % of "
              f"the default's wall points ok, {100 * row['trusted']:.1f} % trusted; statuses {row['flags']}")

    if not args.profile_only:
        print(*box_growth(a_l0, half, args.repeat), sep="\n")
    text, small = profile_default(sphere)
    big = sphere_scene(a_l0, half_width=int(round(half * 1.5)))  # 3.3x the lattice volume, the same sphere
    _, large = profile_default(big)
    t_small = cpu_of(lambda: _quiet_default(sphere), args.repeat)
    t_large = cpu_of(lambda: _quiet_default(big), args.repeat)
    n_small, n_large = int(sphere.sizes["particle"]), int(big.sizes["particle"])
    growth_lines = growth(small, large, n_small, n_large)
    lines = [f"bench_bodies.py{' --quick' if args.quick else ''}: cProfile (CPU time) of the default method "
             f"({estimators.DEFAULT_METHOD}) on the sphere a/l0 = {a_l0:g} ({n_small:,d} particles), "
             "top 15 by cumulative time", "", text.rstrip(), "",
             f"the same sphere in a larger box ({n_large:,d} particles, {n_large / n_small:.2f}x; the near-wall fluid "
             f"the same): the default takes {t_large:.3f} s of CPU against {t_small:.3f} s ({t_large / t_small:.2f}x)", "",
             *growth_lines]
    args.profile.parent.mkdir(parents=True, exist_ok=True)
    args.profile.write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-(len(growth_lines) + 2):]))
    print(f"profile: {args.profile}")
    return 0


def box_growth(a_l0: float, half: int, repeat: int, factors=(1.0, 1.5, 2.0)) -> list[str]:
    """CPU time of the default and of quadratic on the undeclared sphere in boxes ``factors`` x wider (the
    same sphere, the same near-wall fluid; the whole snapshot grows as factor^3), beside (a) over the
    whole fluid: the lines of a table."""
    lines = ["the same sphere in larger boxes (the near-wall fluid fixed): CPU [s], best of "
             f"{repeat}; a bare search over the whole fluid grows with the box, the estimators should not",
             f"{'box':>5} {'particles':>10} {'(a) s':>8} {'(b) s':>8} {'(c) s':>8} {'(b)/(b)1':>9} {'(c)/(c)1':>9}"]
    first = None
    for f in factors:
        ds = sphere_scene(a_l0, half_width=int(round(half * f)))
        radius = float(_quiet_default(ds).attrs["radius"])
        fluid, points, boxsize = bare_inputs(ds, ds["position"].values[0][ds["kind"].values[0] == WALL])
        t = {"bare": cpu_of(lambda: bare_search(fluid, points, boxsize, radius), repeat),
             "quadratic": cpu_of(lambda: _quiet_default(ds, "quadratic"), repeat),
             "default": cpu_of(lambda: _quiet_default(ds), repeat)}
        first = first or t
        lines.append(f"{f:5.2f} {int(ds.sizes['particle']):>10,d} {t['bare']:8.3f} {t['quadratic']:8.3f} "
                     f"{t['default']:8.3f} {t['quadratic'] / first['quadratic']:9.2f} {t['default'] / first['default']:9.2f}")
    return lines


def _quiet_default(ds, method=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mpsshear.wall_shear(ds, method=method) if method else mpsshear.wall_shear(ds)


if __name__ == "__main__":
    raise SystemExit(main())
