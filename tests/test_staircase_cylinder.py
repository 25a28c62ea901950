"""Issue 22 item 7: a staircase (lattice) cylinder's torque is its stress summed over elements of the declared
surface: the elements of its facing wall particles add up to the circumference, whatever the staircase."""

import warnings

import numpy as np
import pytest

from mpsshear import analytic, synthetic
from mpsshear.datamodel import DUMMY, FLUID, WALL, case_of, snapshot_dataset
from mpsshear.estimators import status as st
from mpsshear.estimators import wall_shear
from mpsshear.forces import drag


def _staircase(resolution: float, shift) -> tuple:
    """Exact steady Taylor-Couette flow with fluid, wall and dummy particles on one Cartesian lattice
    (offset ``shift`` spacings): both cylinders are staircases of lattice points."""
    ring = synthetic.taylor_couette_annulus(resolution)
    case = case_of(ring)
    r1, r2, l0 = case["reference"]["inner_radius"], case["reference"]["outer_radius"], case["spacing"]
    n = int((r2 + 4 * l0) / l0) + 1
    grid = np.arange(-n, n + 1) * l0
    pos = np.stack(np.meshgrid(grid, grid), -1).reshape(-1, 2) + np.asarray(shift) * l0
    r = np.hypot(pos[:, 0], pos[:, 1])
    kind = np.full(len(pos), -1)
    kind[(r > r1) & (r < r2)] = FLUID
    kind[((r <= r1) & (r > r1 - l0)) | ((r >= r2) & (r < r2 + l0))] = WALL
    kind[((r <= r1 - l0) & (r > r1 - 4 * l0)) | ((r >= r2 + l0) & (r < r2 + 4 * l0))] = DUMMY
    keep = kind >= 0
    pos, kind, r = pos[keep], kind[keep].astype(np.int8), r[keep]
    vel = analytic.velocity(case, pos, np.inf)
    vel[kind != FLUID] = 0.0
    inner = (kind != FLUID) & (r <= r1)
    vel[inner] = case["reference"]["omega"] * np.column_stack([-pos[inner, 1], pos[inner, 0]])
    return snapshot_dataset(pos, vel, kind, np.inf, attrs=dict(ring.attrs), case=case), case


@pytest.mark.parametrize("shift", [(0.0, 0.0), (0.5, 0.5), (0.3, 0.1)])
def test_staircase_cylinder_elements_sum_to_the_circumference_and_the_torque_follows(shift):
    ds, case = _staircase(15, shift)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the staircase rows lie off the circle: surface_offset, said
        res = wall_shear(ds, method="quadratic")
    forces = drag(res)
    mu = case["fluid"]["viscosity"]
    for name, radius in (("inner", case["reference"]["inner_radius"]), ("outer", case["reference"]["outer_radius"])):
        mine = res["body"].values[0] == name
        assert np.all(res["status"].values[0][mine] < st.FAILED)
        element = res["surface_element"].values[0][mine]
        # +0.83 / -0.76 % reported in the issue; the sum of arcs between foot points on the circle is exact
        # up to the chords the facing rows leave uncovered (measured <= 6e-5 at 15 spacings across the gap)
        assert element.sum() == pytest.approx(2 * np.pi * radius, rel=1e-3)
        tau = analytic.wall_shear_rate(case, name, np.inf) * mu
        assert abs(float(forces["torque"].sel(body=name).values[0])) == pytest.approx(
            abs(tau) * 2 * np.pi * radius ** 2, rel=1e-3)
