"""Property-based round trips (hypothesis): random particle sets written, then read back."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mpsshear.io import open_snapshot
from mpsshear.io.testing import write_legacy_vtk
from reference_solver.writer import SeriesWriter

FLOATS = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def particle_sets(draw, width=64):
    n = draw(st.integers(2, 40))
    dim = draw(st.sampled_from([2, 3]))
    elements = FLOATS if width == 64 else st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, width=32)
    position = draw(arrays(np.float64 if width == 64 else np.float32, (n, dim), elements=elements))
    if dim == 3:  # a 3D set must not be flat in z, or it is (rightly) read as 2D
        position[0, 2], position[1, 2] = 0.0, 1.0
    velocity = draw(arrays(np.float64 if width == 64 else np.float32, (n, dim), elements=elements))
    kind = draw(arrays(np.int32, n, elements=st.integers(0, 2)))
    kind[0], kind[1] = 0, 1  # at least one fluid and one wall particle
    return position, velocity, kind


@settings(max_examples=25, deadline=None, derandomize=True)
@given(particle_sets(), FLOATS)
def test_writer_round_trip(tmp_path_factory, data, time):
    position, velocity, kind = data
    folder = tmp_path_factory.mktemp("w")
    path = SeriesWriter(folder, name="p", case={"dimension": position.shape[1]}).write(time, position, {"velocity": velocity, "kind": kind})
    ds = open_snapshot(path)
    np.testing.assert_array_equal(ds["position"].values[0], position)
    np.testing.assert_array_equal(ds["velocity"].values[0], velocity)
    np.testing.assert_array_equal(ds["kind"].values[0], kind)
    assert float(ds["time"][0]) == time


@settings(max_examples=25, deadline=None, derandomize=True)
@given(particle_sets(width=32), st.booleans(), st.sampled_from(["POLYDATA", "UNSTRUCTURED_GRID"]))
def test_legacy_big_endian_round_trip(tmp_path_factory, data, binary, dataset):
    position, velocity, kind = data
    n, dim = position.shape
    pad = np.zeros((n, 3 - dim), np.float32)
    path = tmp_path_factory.mktemp("l") / "snap_3.vtk"
    write_legacy_vtk(path, np.hstack([position, pad]), {"velocity": np.hstack([velocity, pad]), "kind": kind},
                     binary=binary, dataset=dataset)
    ds = open_snapshot(path, case={"dimension": dim})
    np.testing.assert_array_equal(ds["position"].values[0], position.astype(np.float64))
    np.testing.assert_array_equal(ds["velocity"].values[0], velocity.astype(np.float64))
    np.testing.assert_array_equal(ds["kind"].values[0], kind)
