"""Defects found by a new-user review, each pinned by its exact message, flag or number."""
from __future__ import annotations

import numpy as np
import pytest

from mpsshear import synthetic
from mpsshear.datamodel import snapshot_dataset
from mpsshear.errors import EstimatorError
from mpsshear.estimators import wall_shear


def _as_3d_slice(ds):
    """A 2D snapshot written as 3D with every z = 0 (as a 2D solver's VTK files are)."""
    pos = ds["position"].values[0]
    vel = ds["velocity"].values[0]
    pos3 = np.column_stack([pos, np.zeros(len(pos))])
    vel3 = np.column_stack([vel, np.zeros(len(vel))])
    case = dict(ds.attrs["case"]) if isinstance(ds.attrs.get("case"), dict) else None
    return snapshot_dataset(pos3, vel3, ds["kind"].values[0], 0.0), case


def test_dimension_3_on_2d_data_is_refused():
    ds = synthetic.poiseuille_channel(10)
    ds3, _ = _as_3d_slice(ds)
    with pytest.raises(EstimatorError) as err:
        wall_shear(ds3, case={"dimension": 3, "fluid": {"viscosity": 1e-3}}, viscosity=1e-3)
    assert str(err.value) == ("dimension 3 but every particle has z = 0: the data are 2D; set dimension 2 "
                              "(--dimension 2 or 'dimension': 2 in the case file)")


def _write(folder, ds, name="flow"):
    from reference_solver.writer import SeriesWriter

    from mpsshear.datamodel import case_of

    writer = SeriesWriter(folder, name=name, case=case_of(ds))
    for it in range(ds.sizes["time"]):
        snap = ds.isel(time=it)
        writer.write(float(ds["time"].values[it]), snap["position"].values,
                     {"velocity": snap["velocity"].values, "kind": snap["kind"].values.astype(np.int32)})
    return folder


def test_3d_report_shows_every_drag_component(tmp_path):
    import pandas as pd

    from mpsshear import analyze

    run = _write(tmp_path / "pipe", synthetic.pipe_flow(10))
    out = tmp_path / "out"
    analyze(run, out=out, figures=False)
    summary = pd.read_csv(out / "summary.csv")
    drag_z = float(summary["drag_force_z"].iloc[-1])
    assert drag_z == pytest.approx(1.187, rel=5e-3)
    report = (out / "report.md").read_text()
    header = next(line for line in report.splitlines() if line.startswith("| body"))
    row = report.splitlines()[report.splitlines().index(header) + 2]  # after the |---| line
    cells = [c.strip() for c in row.strip("|").split("|")]
    names = [c.strip() for c in header.strip("|").split("|")]
    assert float(cells[names.index("drag_force_z")]) == pytest.approx(drag_z, rel=1e-3)


def test_body_force_disagreeing_with_poiseuille_accel_is_refused():
    import json

    from mpsshear.datamodel import case_of
    from mpsshear.errors import CaseError

    ds = synthetic.poiseuille_channel(20)
    case = case_of(ds)
    case["body_force"] = [5.0, 0.0]
    with pytest.raises(CaseError) as err:
        wall_shear(ds, case=case, method="compatible")
    assert str(err.value) == ("the case's body_force x = 5 m/s^2 disagrees with its reference poiseuille accel = "
                              "0.5 m/s^2 (the force along x that drives the flow): make them equal or drop "
                              "body_force (--body-force)")
    case["body_force"] = [0.5 * (1 + 1e-12), 0.0]  # equal within 1e-9: accepted
    assert (wall_shear(ds, case=case, method="compatible")["status"].values == 0).all()
    # a body force across the channel only (none along x: a pressure-driven channel): accepted, the
    # balance shows it, zero along the tangent
    case["body_force"] = [0.0, 0.5]
    res = wall_shear(ds, case=case, method="compatible")
    assert json.loads(res.attrs["balance_sources"])["bottom"]["body_force"] == "case body_force"
    assert np.abs(res["balance_body_force"].values[0][res["particle"].values[0] >= 0]).max() == 0.0


JAX_SPH = __import__("pathlib").Path(__file__).parent / "data" / "external" / "jax-sph"


def test_reference_height_from_the_found_walls_on_jax_sph(tmp_path):
    import pandas as pd

    from mpsshear.cli import main as cli_main

    out = tmp_path / "out"
    with __import__("warnings").catch_warnings():
        __import__("warnings").simplefilter("ignore")
        rc = cli_main([
            "analyze", str(JAX_SPH), "--kinds", "tag:fluid=0,wall=1,2", "--periodic", "x=0:0.4",
            "--reference", "poiseuille:accel=1000", "--viscosity", "100", "--density", "1", "--out", str(out)])
    assert rc == 0
    errors = pd.read_csv(out / "errors.csv")
    tau = errors[errors["quantity"] == "wall_shear_stress"]
    # rho a H / 2 with H = 1 m, the channel between the walls found from the particles
    assert sorted(tau["analytic"].abs().round(9).unique()) == [500.0]
    assert sorted(tau["body"].unique()) == ["wall0", "wall1"]


def test_reference_height_no_walls_to_determine_it():
    from mpsshear.analysis.reference import place_reference_on_found_walls
    from mpsshear.case import load_case
    from mpsshear.errors import CaseError

    case = load_case({"dimension": 2, "walls": [{"name": "bottom", "surface": {"plane": {
        "point": [0, 0], "normal": [0, 1]}}}], "reference": {"flow": "poiseuille", "accel": 0.5}})
    with pytest.raises(CaseError) as err:
        place_reference_on_found_walls(case, {"flow": "poiseuille", "accel": 0.5}, None)
    assert str(err.value) == (
        "reference poiseuille: key 'reference.height' is not given and the declared walls do not determine it "
        "(two plane walls normal to y, or two cylinders about one centre): give height=VALUE in --reference "
        "(or the case file) or declare the walls")


@pytest.mark.parametrize("reference", [{"flow": "poiseuille", "accel": 0.5, "heigth": 0.2},
                                       {"flow": "poiseuille", "heigth": 0.2}])
def test_reference_unknown_key_is_named(reference):
    from mpsshear.case import load_case
    from mpsshear.errors import CaseError

    with pytest.raises(CaseError) as err:
        load_case({"dimension": 2, "reference": reference})
    assert str(err.value) == ("case: key 'reference.heigth' is not allowed here; remove or rename it (see "
                              "data_schemas/case.schema.json); known keys: flow, start, accel, height, y0")


def test_reference_flag_unknown_key_is_named(tmp_path, capsys):
    from mpsshear.cli import main as cli_main

    rc = cli_main(["analyze", str(JAX_SPH), "--reference", "poiseuille:accel=0.5,heigth=0.2", "--out",
                   str(tmp_path / "out")])
    assert rc == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "mpsshear analyze: error: case: key 'reference.heigth' is not allowed here; remove or rename it (see "
        "data_schemas/case.schema.json); known keys: flow, start, accel, height, y0")


def test_flipped_normal_warned_once_per_call():
    import warnings

    import xarray as xr

    from mpsshear.datamodel import case_of

    ds = xr.concat([synthetic.poiseuille_channel(10, t=t) for t in (1.0, 2.0, 3.0, 4.0)], dim="time")
    case = case_of(synthetic.poiseuille_channel(10))
    case["walls"][0]["surface"]["plane"]["normal"] = [0.0, -1.0]
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        res = wall_shear(ds, case=case)
    flips = [str(w.message) for w in said if "points away from the fluid" in str(w.message)]
    assert len(flips) == 1
    assert flips[0].startswith("case walls[bottom].surface.plane.normal [0.0, -1.0] points away from the fluid")
    assert res.sizes["time"] == 4
    bottom = res["body"].values == "bottom"
    assert np.allclose(res["normal"].values[..., 1][bottom], 1.0)


def test_periodic_axis_shorter_than_the_fluid_is_named():
    from mpsshear.datamodel import case_of

    ds = synthetic.poiseuille_channel(10)
    case = case_of(ds)
    case["periodic"]["y"] = [0.0, 0.07]
    case["spacing"] = None  # found from the fluid: the wrapped rows used to overlap, the spacing ~0
    with pytest.raises(EstimatorError) as err:
        wall_shear(ds, case=case)
    assert str(err.value) == ("case periodic.y = [0, 0.07] but the fluid particles span y = 0.02 to 0.18: set "
                              "periodic.y (--periodic y=LO:HI) to the period of the data, or remove it if the flow "
                              "is not periodic along y")


def test_dimension_3_flag_on_2d_files_exits_2(tmp_path, capsys):
    from mpsshear.cli import main as cli_main

    rc = cli_main(["analyze", str(JAX_SPH), "--kinds", "tag:fluid=0,wall=1,2", "--periodic", "x=0:0.4",
                   "--viscosity", "100", "--dimension", "3", "--out", str(tmp_path / "out")])
    assert rc == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "mpsshear analyze: error: dimension 3 but every particle has z = 0: the data are 2D; set dimension 2 "
        "(--dimension 2 or 'dimension': 2 in the case file)")
