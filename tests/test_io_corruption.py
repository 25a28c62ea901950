"""Hostile bytes (hypothesis): every reader's files truncated or corrupted at random offsets.

The property: reading gives our InputError in one line, or a result that holds no value from
bytes that were not read. For a truncated file that means a result identical to the good one
(only trailing bytes that carry no data were cut); for one corrupted byte, at most the values
that byte belongs to may differ, never a whole array's tail of uninitialised memory.

What the formats can guarantee for one corrupted byte (none carries a checksum, so a changed data
byte is undetectable in general; only what shifts or cuts the data is):
- raw binary and ASCII: a data byte lies in one value, a changed digit changes one number; the
  bound stays the former 3 because a byte in a legacy header can still shift a few values
  (e.g. legacy binary ``LOOKUP_TABLE default`` with its blank set to NUL changes 10: a known
  reader hole, not a format limit);
- base64 (inline binary, appended base64): a character carries 6 bits, which span at most 2
  bytes, and 2 adjacent bytes lie in at most 2 values -> 2 values. A character turned into a
  blank or ``=`` (legal base64 whitespace/padding) would drop 6 bits and shift everything after
  it; the reader refuses it because the number of base64 characters then differs from what the
  block header's byte count encodes (``_scan.require_consistent_inline``), as it refuses a
  header whose count is not points x components x type size.
Hypothesis runs derandomized (the same examples on every run, no example database surprises).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mpsshear.errors import InputError
from mpsshear.io import list_snapshots, registry
from mpsshear.io.testing import write_jax_sph, write_legacy_vtk, write_xml_appended, write_xml_vtk

N = 12
_RNG = np.random.default_rng(7)
_POS = np.column_stack([_RNG.random((N, 2)), np.zeros(N)]).astype(np.float32)
_VEL = _RNG.normal(size=(N, 3)).astype(np.float32)
_KIND = np.repeat([0, 1], [8, 4]).astype(np.int32)
_ARRAYS = {"velocity": _VEL, "kind": _KIND}


def _legacy(folder, binary):
    return write_legacy_vtk(folder / "s_1.vtk", _POS, _ARRAYS, binary=binary)


WRITERS = {
    "legacy-ascii": lambda f: _legacy(f, False),
    "legacy-binary": lambda f: _legacy(f, True),
    "legacy-5.1": lambda f: write_jax_sph(f, 1, {"position": _POS[:, :2], "velocity": _VEL[:, :2], "tag": _KIND}),
    "vtu-ascii": lambda f: write_xml_vtk(f / "s_1.vtu", _POS, _ARRAYS, encoding="ascii"),
    "vtu-binary": lambda f: write_xml_vtk(f / "s_1.vtu", _POS, _ARRAYS, encoding="binary"),
    "vtu-appended": lambda f: write_xml_appended(f / "s_1.vtu", _POS, _ARRAYS),
    "vtu-appended-base64": lambda f: write_xml_appended(f / "s_1.vtu", _POS, _ARRAYS, encode=True),
    "vtp-ascii": lambda f: write_xml_vtk(f / "s_1.vtp", _POS, _ARRAYS, grid="PolyData"),
    "vtp-appended": lambda f: write_xml_appended(f / "s_1.vtp", _POS, _ARRAYS, grid="PolyData"),
}
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
#: values one corrupted byte may change without being refused (module doc)
LOCAL = {"legacy-ascii": 3, "legacy-binary": 3, "legacy-5.1": 3, "vtu-ascii": 3, "vtu-binary": 2, "vtu-appended": 3,
         "vtu-appended-base64": 2, "vtp-ascii": 3, "vtp-appended": 3}


def _read(path):
    return registry.reader_for(path).read(str(path))


def _values(raw) -> dict[str, np.ndarray]:
    out = {"points": np.asarray(raw.points, float)}
    out.update({k: np.asarray(v, float) for k, v in raw.arrays.items()})
    return out


def _differing(good: dict, bad: dict) -> int:
    """Values that differ between two reads (NaN equals NaN); a changed shape counts as all."""
    count = 0
    for name, value in good.items():
        if name not in bad:  # a corrupted name: that array is simply not there
            continue
        other = bad[name]
        if other.shape != value.shape:
            return 10**9
        count += int(np.count_nonzero(~((value == other) | (np.isnan(value) & np.isnan(other)))))
    return count


class _Files(dict):
    def __repr__(self):  # hypothesis prints the arguments of a failing example: keep it short
        return f"<good files {sorted(self)}>"


@pytest.fixture(scope="module")
def good_files(tmp_path_factory):
    out = _Files()
    for name, write in WRITERS.items():
        path = write(tmp_path_factory.mktemp(name))
        out[name] = (path, path.read_bytes(), _values(_read(path)))
    return out


def _check_error(error: InputError, path) -> None:
    message = str(error)
    assert "\n" not in message and str(path) in message, message


@pytest.mark.parametrize("fmt", list(WRITERS))
def test_good_files_read_exactly(good_files, fmt):
    _, _, values = good_files[fmt]
    np.testing.assert_array_equal(values["points"], _POS.astype(float))
    velocity = values["velocity"] if "velocity" in values else values["u"]
    np.testing.assert_array_equal(velocity[:, :2], _VEL[:, :2].astype(float))


@pytest.mark.parametrize("fmt", list(WRITERS))
@SETTINGS
@given(data=st.data())
def test_truncated_file_is_refused_or_unchanged(tmp_path, good_files, fmt, data):
    path, blob, values = good_files[fmt]
    cut = data.draw(st.integers(0, len(blob) - 1), label="cut")
    bad = tmp_path / f"cut_{cut}_{path.name}"
    bad.write_bytes(blob[:cut])
    try:
        result = _values(_read(bad))
    except InputError as error:
        _check_error(error, bad)
        return
    # a cut exactly between two sections leaves a shorter valid file: the arrays read are exact
    # (a missing array is then named by the solver layer)
    assert "points" in result and _differing(values, result) == 0, f"cut at {cut} of {len(blob)}"


@pytest.mark.parametrize("fmt", list(WRITERS))
@SETTINGS
@given(data=st.data())
def test_corrupted_byte_is_refused_or_local(tmp_path, good_files, fmt, data):
    path, blob, values = good_files[fmt]
    at = data.draw(st.integers(0, len(blob) - 1), label="offset")
    byte = data.draw(st.integers(0, 255).filter(lambda b: b != blob[at]), label="byte")
    bad = tmp_path / f"bad_{at}_{path.name}"
    bad.write_bytes(blob[:at] + bytes([byte]) + blob[at + 1 :])
    try:
        result = _values(_read(bad))
    except InputError as error:
        _check_error(error, bad)
        return
    assert _differing(values, result) <= LOCAL[fmt], f"byte {at} of {len(blob)} set to {byte}"


def _inline_points_start(blob: bytes) -> int:
    return blob.index(b'Name="Points" NumberOfComponents="3" format="binary">\n') + len(
        b'Name="Points" NumberOfComponents="3" format="binary">\n')


_DAMAGED = "; the file is damaged, re-export it"


@pytest.mark.parametrize("offset, byte, message", [
    # the example hypothesis found: a data character of the first block turned into a TAB (blank)
    (8, 9, "inline array 'Points' has 199 base64 characters where its header's 144 bytes take 200"),
    (8, ord("="), "inline array 'Points' holds base64 padding '=' inside its data"),
    # the block header's byte count: 144 -> 148 ('k' -> 'l' in the first character: 0b100100 -> 0b100101)
    (0, ord("l"), "inline array 'Points' declares 148 bytes in its header where it needs 144 "
                  "(points x components x type size)"),
])
def test_inline_binary_shift_or_header_is_refused(tmp_path, good_files, offset, byte, message):
    path, blob, _ = good_files["vtu-binary"]
    at = _inline_points_start(blob) + offset
    bad = tmp_path / "bad.vtu"
    bad.write_bytes(blob[:at] + bytes([byte]) + blob[at + 1 :])
    with pytest.raises(InputError) as error:
        _read(bad)
    assert str(error.value) == f"{bad}: {message}{_DAMAGED}"


def test_inline_binary_data_character_changes_at_most_two_values(tmp_path, good_files):
    """Every base64 data character of the Points block turned into another one (the next letter):
    not detectable, and at most 2 values change."""
    path, blob, values = good_files["vtu-binary"]
    start = _inline_points_start(blob)
    worst = 0
    for at in range(start + 8, start + 200 - 2):  # the data characters (after the 6-byte group holding the header)
        swap = b"B" if blob[at : at + 1] == b"A" else b"A"
        bad = tmp_path / f"bad_{at}.vtu"
        bad.write_bytes(blob[:at] + swap + blob[at + 1 :])
        worst = max(worst, _differing(values, _values(_read(bad))))
    assert worst == 2


@SETTINGS
@given(data=st.data())
def test_pvd_truncated_or_corrupted(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("pvd")
    for i in range(3):
        write_xml_vtk(folder / f"s_{i}.vtu", _POS, _ARRAYS)
    entries = "".join(f'<DataSet timestep="{0.5 * i}" part="0" file="s_{i}.vtu"/>\n' for i in range(3))
    blob = f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n{entries}</Collection>\n</VTKFile>\n'.encode()
    good = [(r.files, r.time) for r in list_snapshots(_write(folder / "run.pvd", blob))]
    at = data.draw(st.integers(0, len(blob) - 1), label="offset")
    corrupt = data.draw(st.booleans(), label="corrupt")
    bad_blob = blob[:at] + bytes([data.draw(st.integers(0, 255))]) + blob[at + 1 :] if corrupt else blob[:at]
    bad = _write(folder / "bad.pvd", bad_blob)
    try:
        listed = [(r.files, r.time) for r in list_snapshots(bad)]
    except InputError as error:
        _check_error(error, bad)
        return
    if not corrupt:
        assert listed == good
    else:  # a changed digit or name is a read byte; never one file twice, never more snapshots
        files = [f for fs, _ in listed for f in fs]
        assert len(files) == len(set(files)) and len(listed) <= len(good)


def _write(path, blob):
    path.write_bytes(blob)
    return path
