"""Parallel analysis on dask gives exactly the serial result (LocalCluster on loopback)."""

import warnings

import numpy as np
import pytest
import xarray as xr

from mpsshear import synthetic
from mpsshear import analyze

from test_analyze import write_series

TIMES = (1.0, 2.0, 3.0, 4.0, 5.0)


@pytest.fixture(scope="module")
def series(tmp_path_factory):
    # a jittered layout, so that every snapshot differs and the order matters
    snaps = [synthetic.taylor_couette_annulus(15, omega=5.0, t=t, layout="jittered", jitter=0.1, seed=i)
             for i, t in enumerate(TIMES)]
    return write_series(tmp_path_factory.mktemp("tc") / "run", snaps, name="tc")


def _without_run_facts(ds: xr.Dataset) -> xr.Dataset:
    ds = ds.copy()
    for key in ("history", "analysis_seconds", "output_dir"):
        ds.attrs.pop(key, None)
    return ds


def test_local_cluster_gives_the_serial_result(series, tmp_path):
    from distributed import Client, LocalCluster

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        serial = analyze(series, out=tmp_path / "serial", figures=False)
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://", host="127.0.0.1",
                          dashboard_address=None) as cluster, Client(cluster) as client:
            parallel = analyze(series, out=tmp_path / "parallel", figures=False, client=client)
            used = {w for w, tasks in client.has_what().items()}
            by_address = analyze(series, figures=False, write=False, scheduler=cluster.scheduler_address)
    assert len(used) == 2
    xr.testing.assert_identical(_without_run_facts(by_address), _without_run_facts(serial))
    np.testing.assert_array_equal(parallel["time"].values, TIMES)
    xr.testing.assert_identical(_without_run_facts(parallel), _without_run_facts(serial))
    assert (tmp_path / "serial" / "summary.csv").read_text() == (tmp_path / "parallel" / "summary.csv").read_text()
    assert (tmp_path / "serial" / "errors.csv").read_text() == (tmp_path / "parallel" / "errors.csv").read_text()


def test_dask_run_skips_a_damaged_snapshot_like_the_serial_run(series, tmp_path):
    import shutil

    from distributed import Client, LocalCluster

    run = tmp_path / "run"
    shutil.copytree(series, run)
    victim = sorted(run.glob("*.vtu"))[2]
    victim.write_bytes(b"<VTKFile broken")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://", host="127.0.0.1",
                          dashboard_address=None) as cluster, Client(cluster) as client:
            result = analyze(run, figures=False, write=False, client=client)
    np.testing.assert_array_equal(result["time"].values, [1.0, 2.0, 4.0, 5.0])
    assert victim.name in result.attrs["skipped"]


def test_jobs_starts_a_local_cluster_of_processes(series):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        serial = analyze(series, figures=False, write=False)
        parallel = analyze(series, figures=False, write=False, jobs=2)
    xr.testing.assert_identical(_without_run_facts(parallel), _without_run_facts(serial))


def test_unreachable_scheduler_is_one_clear_error(series, monkeypatch):
    from mpsshear.errors import InputError

    monkeypatch.setattr("mpsshear.analysis.pipeline.SCHEDULER_TIMEOUT", "1s")
    with pytest.raises(InputError, match="--scheduler tcp://127.0.0.1:9: cannot connect"):
        analyze(series, figures=False, write=False, scheduler="tcp://127.0.0.1:9")
