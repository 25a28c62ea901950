"""Real output of independent solvers, analysed as it came from the solver (issue 9, acceptance 1).

The files under ``tests/data/external/`` were written by the solvers themselves (SPlisHSPlasH
2.19.0, JAX-SPH 0.1.0, PySPH 1.0b2; how, with which parameters, at which times: ``tests/data/external/README.md``)
and are read here with no conversion: ``mpsshear.analyze`` on each folder, the walls declared as
planes in the dataset's case file (``tests/data/external/cases/``).

- SPlisHSPlasH exports fluid particles only (its Akinci boundary particles are never written) plus
  its box as a rigid-body mesh ``rb_data_0_1.vtk``: the walls exist as planes only, so mpsshear
  estimates at surface sample points (``particle`` = -1), and the mesh is set aside.
- JAX-SPH writes fluid and wall particles (``tag`` 0 and 1) in one pyvista PolyData per step; its
  own alias table reads ``u`` as the velocity.
- PySPH (``pysph dump_vtk`` of its stock ``poiseuille`` example) writes one VTU per particle array,
  ``poiseuille_fluid_<n>.vtu`` and ``poiseuille_channel_<n>.vtu`` (5 wall rows).

Each dataset is compared (a) with the analytic plane-Poiseuille wall shear at the file's time and
(b) with the run's own momentum balance over a window: the body force on the fluid in the window,
``rho * a * window length * channel height`` per unit depth, against the drag of both walls over
the window, ``sum tau * t_x * ds``. The tolerances are the solver's noise as measured in the
README ("Measured"), never a round number picked to pass.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
DATA = HERE / "data" / "external"


def _measure_module():
    spec = importlib.util.spec_from_file_location("external_measure", DATA / "measure.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


measure = _measure_module()
SETS = measure.datasets()

# --- tolerances, from the measurements in tests/data/external/README.md ("Measured") ----------
# SPlisHSPlasH: the window-mean wall shear of the steady channel swings between snapshots, both
# walls together (a global oscillation of the run with a period of about 0.2 s; the 80 sample
# points per wall average out the per-point scatter, not this). Over the 11 steady snapshots
# t = 1.0-2.0 s of the run (default radius, 3.6 spacings) the window mean has a standard deviation
# sigma_t = 19 % of the analytic value (README, "Measured"); per snapshot the bound is 3 sigma_t,
# on the mean of the 3 committed snapshots 3 sigma_t / sqrt(3). The symmetric channel's two walls
# agree within 0.1 % in every snapshot, so 1 % on their difference is a sharp check of the sample
# points' placement.
SPLASH_PER_SNAPSHOT = 0.57
SPLASH_MEAN = 0.33
SPLASH_WALLS_AGREE = 0.01
#: the exact steady wall shear of the SPlisHSPlasH channel, rho a H / 2 [Pa]
EXACT_SPLASH = 1000.0 * 9.81 * 1.0 / 2
# JAX-SPH and PySPH: periodic, wall particles on a lattice, float64; their snapshots hardly scatter.
# Measured with quadratic (3.6 spacings) on all files of the runs (README "Measured"):
# JAX-SPH -0.80 % at 1 ms (developing profile), -0.33 % at 10 ms; PySPH -0.13 % at t = 10 s,
# +0.34 % at 60 s; both walls equal to 1e-12. The default, compatible: JAX-SPH -0.31 / -0.23 %,
# PySPH +0.12 / +0.42 %. The bound is 1 % on steady files (issue 10: the
# default must stay no worse than quadratic; paper's +2 % on these fails it), 1.5 % during start-up.
# The balance holds in steady flow only (at one time constant the walls carry 70 % of the body
# force): 1 % on files whose exact flow is steady to 0.3 % (measured 0.33 % and 0.12 %).
PARTICLE_SETS = ["jax-sph", "pysph"]
STEADY_BOUND = 0.01
BALANCE_BOUND = 0.01
STARTUP_BOUND = 0.015
STEADY_TO = 0.997  # exact drag / body force above this: a steady file

def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mpsshear.cli", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def splash_result():
    return measure.analyse(SETS["splishsplash"])


@pytest.fixture(scope="module", params=PARTICLE_SETS)
def particle_set(request):
    """(name, result of the default analysis) for each dataset written with wall particles."""
    return request.param, measure.analyse(SETS[request.param])


# --- SPlisHSPlasH: fluid particles only, walls as planes --------------------------------------


def test_splishsplash_folder_is_fluid_only_and_a_mesh():
    """The committed folder holds what SPlisHSPlasH wrote: fluid files and its box mesh, no wall particles."""
    import mpsshear

    entry = SETS["splishsplash"]
    names = sorted(p.name for p in entry["folder"].iterdir())
    assert names == sorted([*entry["times"], "rb_data_0_1.vtk"])
    ds = mpsshear.open_snapshot(entry["folder"] / "ParticleData_Fluid_21.vtk", case=str(entry["case"]))
    kinds = dict(zip(ds["kind"].attrs["flag_meanings"].split(), ds["kind"].attrs["flag_values"]))
    assert int((ds["kind"].values == kinds["fluid"]).sum()) == 2574
    assert int((ds["kind"].values == kinds["wall"]).sum()) == 0


def test_splishsplash_info_sets_the_mesh_aside():
    """``info`` on the folder as it came: exit 0, the rigid-body mesh named as set aside, 2574 fluid."""
    entry = SETS["splishsplash"]
    run = _cli("info", str(entry["folder"]), "--case", str(entry["case"]))
    assert run.returncode == 0, run.stderr
    assert "rb_data_0_1.vtk" in run.stdout + run.stderr
    assert "2574" in run.stdout


def test_splishsplash_sample_points_cover_the_window(splash_result):
    """Walls as planes: sample points (particle -1) at the spacing over the wetted wall."""
    entry = SETS["splishsplash"]
    case = measure.case_dict(entry)
    assert splash_result.sizes["time"] == len(entry["times"])
    assert np.all(np.asarray(splash_result["particle"].values) == -1)
    for m in measure.measure(entry, splash_result):
        for wall in entry["walls"]:
            # window length / spacing = 80 points per wall, within 2 %
            assert abs(m.wall_points[wall] - 4.0 / case["spacing"]) <= 0.02 * 80, (m.time, wall, m.wall_points)
            # the default's balance is unknown there (no periodic tangent, no pressure field): every point
            # carries quadratic's number, said once per wall (balance_sources), the points ok (issue 19 item 5:
            # it was n_ok 0 on SPlisHSPlasH's stock output)
            assert m.wall_bad[wall] == 0, (m.time, wall, m.wall_bad)



def test_splishsplash_against_analytic(splash_result):
    entry = SETS["splishsplash"]
    rows = measure.measure(entry, splash_result)
    errors = np.array([[m.error(w) for w in entry["walls"]] for m in rows])
    assert np.all(np.abs(errors) <= SPLASH_PER_SNAPSHOT), errors
    assert abs(errors.mean()) <= SPLASH_MEAN, errors
    # the two walls of the symmetric channel move together
    assert np.all(np.abs(errors[:, 0] - errors[:, 1]) <= SPLASH_WALLS_AGREE), errors


def test_splishsplash_momentum_balance(splash_result):
    entry = SETS["splishsplash"]
    rows = measure.measure(entry, splash_result)
    balance = np.array([m.balance_error for m in rows])
    assert np.all(np.abs(balance) <= SPLASH_PER_SNAPSHOT), balance
    assert abs(balance.mean()) <= SPLASH_MEAN, balance


def test_splishsplash_particle_map_colours_the_wall_not_its_outliers(splash_result):
    """The slab-end fits (measured up to 7.3e4 Pa at t = 2 s, 24 of 322 trusted points beyond the
    fence) no longer set the colour range: it is 9.9e3 Pa, about twice the exact 4905 Pa, so the
    window's 3-6e3 Pa show as colours, and the label counts what is clipped."""
    import mpsshear
    from mpsshear.report import figures

    entry = SETS["splishsplash"]
    last = sorted(entry["times"], key=entry["times"].get)[-1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        snapshot = mpsshear.open_snapshot(Path(entry["folder"]) / last, case=str(entry["case"]))
    fig = figures.particle_map_figure(snapshot, splash_result.isel(time=[-1]))
    vmin, vmax = fig.axes[0].collections[-1].get_clim()
    assert vmax == -vmin and EXACT_SPLASH < vmax < 2.5 * EXACT_SPLASH, vmax
    label = fig.axes[-1].get_xlabel()
    assert label.startswith("wall shear stress [Pa]; 24 outlier(s) up to 7.34e+04 clipped to ±"), label


# --- JAX-SPH: fluid and wall particles, its own table ------------------------------------------


@pytest.mark.parametrize("name", PARTICLE_SETS)
def test_particle_set_read_by_its_own_table(name):
    """JAX-SPH by the jax-sph table (``u`` a 3-vector velocity, ``tag`` kinds), PySPH by its own
    (``<case>_<array>_<n>.vtu`` pairs of one time): fluid and wall counts as the solver wrote them."""
    import mpsshear

    entry = SETS[name]
    ds = mpsshear.open_series(entry["folder"], case=str(entry["case"]))
    assert ds.attrs.get("solver") == name
    kinds = dict(zip(ds["kind"].attrs["flag_meanings"].split(), ds["kind"].attrs["flag_values"]))
    kind = ds["kind"].isel(time=-1).values
    assert int((kind == kinds["fluid"]).sum()) == entry["counts"]["fluid"]
    assert int((kind == kinds["wall"]).sum()) == entry["counts"]["wall"]
    assert ds.sizes["axis"] == 2 and ds.sizes["time"] == len(entry["times"])
    # the velocity is the solver's: steady centre-line speed a H^2 / (8 nu) within 1 %
    case = measure.case_dict(entry)
    u_max = entry["body_force"][0] * entry["channel_height"] ** 2 * case["fluid"]["density"] / (8 * case["fluid"]["viscosity"])
    u = ds["velocity"].isel(time=-1).values[kind == kinds["fluid"], 0]
    assert abs(u.max() / u_max - 1.0) < 0.01, (u.max(), u_max)


@pytest.mark.parametrize("name", PARTICLE_SETS)
def test_particle_set_info_exit_zero(name):
    entry = SETS[name]
    run = _cli("info", str(entry["folder"]), "--case", str(entry["case"]))
    assert run.returncode == 0, run.stderr
    assert name in run.stdout


def test_particle_set_against_analytic(particle_set):
    name, result = particle_set
    entry = SETS[name]
    assert np.all(np.asarray(result["particle"].values) >= 0)  # estimated at the wall particles
    for m in measure.measure(entry, result):
        bound = STEADY_BOUND if m.exact_drag / m.body_force > STEADY_TO else STARTUP_BOUND
        for wall in entry["walls"]:
            assert m.wall_bad[wall] == 0, (m.time, wall, m.wall_bad)
            assert abs(m.error(wall)) <= bound, (name, m.time, wall, m.error(wall))


def test_particle_set_momentum_balance(particle_set):
    name, result = particle_set
    entry = SETS[name]
    steady = [m for m in measure.measure(entry, result) if m.exact_drag / m.body_force > STEADY_TO]
    assert steady, f"no steady {name} file"
    for m in steady:
        assert abs(m.balance_error) <= BALANCE_BOUND, (name, m.time, m.balance_error)


def _estimator_share(name: str, method: str) -> list[dict]:
    """Per snapshot (time order), wall name -> relative error of ``method``'s wall mean on the analytic
    field at the solver's own particle positions (walls at rest): the estimator's share of the error."""
    import mpsshear
    from mpsshear import analytic
    from mpsshear.case import load_case

    entry = SETS[name]
    case = load_case(measure.case_dict(entry))
    ds = mpsshear.open_series(entry["folder"], case=str(entry["case"]))
    kinds = dict(zip(ds["kind"].attrs["flag_meanings"].split(), ds["kind"].attrs["flag_values"]))
    out = []
    for it, t in enumerate(sorted(entry["times"].values())):
        snap = ds.isel(time=[it]).copy(deep=True)
        fluid = snap["kind"].values[0] == kinds["fluid"]
        vel = np.zeros_like(snap["velocity"].values[0])
        vel[fluid] = analytic.velocity(case, snap["position"].values[0][fluid], t)
        snap["velocity"].values[0] = vel
        res = mpsshear.wall_shear(snap, case=case, method=method)
        body = res["body"].values[0]
        out.append({w: float(np.mean(res["wall_shear_stress"].values[0][body == w])
                             / analytic.wall_shear_stress(case, w, t) - 1) for w in entry["walls"]})
    return out


def test_particle_set_default_no_worse_than_quadratic(particle_set):
    """Issue 10: on external solvers' output the default method is no worse than ``quadratic``.

    Against the analytic flow the error is the estimator's plus the solver's. The estimator's share
    (both methods on the analytic field at the solver's own particles) is measured here: the default
    is no worse there, on every file. Against the analytic flow the default is no worse on JAX-SPH
    (-0.23 / -0.31 % against -0.33 / -0.80 %); on PySPH it is +0.42 % against +0.34 %, where both
    estimators' share is below 1e-5 (quadratic -0.0009 %, compatible +0.0000 %): the difference is
    how each reads PySPH's own deviation from the analytic flow (its first fluid row 2.7 % fast, its
    profile's wall slope +0.55-0.60 % by a global fit), and it is inside quadratic's own spread over
    the radius (+0.24 % at 3.1 spacings, +0.43 % at 5.1). So the bound on the solver data is quadratic's
    error plus that spread, measured here."""
    from mpsshear.estimators import DEFAULT_METHOD

    name, result = particle_set
    entry = SETS[name]
    quadratic = measure.measure(entry, measure.analyse(entry, method="quadratic"))
    spread = [measure.measure(entry, measure.analyse(entry, method="quadratic", radius_spacings=r)) for r in (3.1, 5.1)]
    share_default, share_quadratic = _estimator_share(name, DEFAULT_METHOD), _estimator_share(name, "quadratic")
    for it, (m, q) in enumerate(zip(measure.measure(entry, result), quadratic)):
        for wall in entry["walls"]:
            assert abs(share_default[it][wall]) <= abs(share_quadratic[it][wall]) + 1e-9, (name, m.time, wall)
            radius_spread = abs(spread[1][it].error(wall) - spread[0][it].error(wall))
            assert abs(m.error(wall)) <= abs(q.error(wall)) + radius_spread, (name, m.time, wall, m.error(wall),
                                                                              q.error(wall), radius_spread)
            if name == "jax-sph":  # strictly better, as measured
                assert abs(m.error(wall)) < abs(q.error(wall)), (name, m.time, wall, m.error(wall), q.error(wall))


USER_TABLE = """\
name = "my-jax"
title = "a user's own table for JAX-SPH traj_<step>.vtk files"
wall_surface_offset_spacings = 0.5

[sniff]
all_of = ["u", "tag"]
file_name = '^traj_\\d+\\.vtk$'

[fields]
velocity = ["u"]
pressure = ["p"]
density = ["rho"]
mass = ["mass"]

[kinds]
field = "tag"
fluid = [0]
wall = [1, 2, 3]
dummy = []
"""


def test_jaxsph_with_a_user_table(tmp_path):
    """``--schema PATH.toml`` / ``schema=PATH``: a user's own alias table reads the files as they came."""
    import mpsshear

    entry = SETS["jax-sph"]
    user = tmp_path / "my-jax.toml"
    user.write_text(USER_TABLE)
    ds = mpsshear.open_series(entry["folder"], case=str(entry["case"]), schema=str(user))
    kinds = dict(zip(ds["kind"].attrs["flag_meanings"].split(), ds["kind"].attrs["flag_values"]))
    kind = ds["kind"].isel(time=-1).values
    assert int((kind == kinds["fluid"]).sum()) == entry["counts"]["fluid"]
    assert int((kind == kinds["wall"]).sum()) == entry["counts"]["wall"]
    run = _cli("info", str(entry["folder"]), "--case", str(entry["case"]), "--schema", str(user))
    assert run.returncode == 0, run.stderr
