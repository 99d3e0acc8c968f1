"""orrery.dask.run_sweep on a local Dask cluster of worker processes.

The distributed rows must be the single-machine rows (Python ``Sweep.run``
and the CLI's ``orrery sweep`` store read with pandas: identical values),
and a worker process killed with SIGKILL while it runs tasks must lose no
row: Dask reruns its tasks on the other worker or on its restarted
replacement, and every run is in the result exactly once.
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import threading
import time

import numpy as np
import pandas as pd
import pytest
from distributed import Client, LocalCluster

import orrery
import orrery.dask

DATA = pathlib.Path(__file__).resolve().parent / "data"
SMALL = DATA / "ramps-small.toml"
LONG = DATA / "upshift-dask.toml"


def local_cluster() -> LocalCluster:
    """Two worker processes with one thread each, on the loopback interface only."""
    return LocalCluster(
        n_workers=2,
        processes=True,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
    )


@pytest.fixture(scope="module")
def client():
    """A client of a local cluster shared by the tests that kill nothing."""
    with local_cluster() as cluster, Client(cluster) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


def assert_same_rows(a: pd.DataFrame, b: pd.DataFrame, columns) -> None:
    """Identical values column by column (NaN equal to NaN), whatever the frames' dtypes."""
    assert list(a.columns) == list(b.columns)
    assert len(a) == len(b)
    for name, kind in columns:
        if kind == "float":
            np.testing.assert_array_equal(
                a[name].to_numpy(dtype=np.float64), b[name].to_numpy(dtype=np.float64), err_msg=name
            )
        elif kind == "int":
            assert a[name].astype(np.int64).tolist() == b[name].astype(np.int64).tolist(), name
        else:
            assert a[name].fillna("").astype(str).tolist() == b[name].fillna("").astype(str).tolist(), name


def test_distributed_rows_equal_the_single_machine_rows(client, tmp_path, orrery_bin):
    sweep = orrery.Sweep(SMALL)
    # Tasks run on the two worker processes, not in this one.
    pids = set(client.run(os.getpid).values())
    assert len(pids) == 2 and os.getpid() not in pids

    distributed = orrery.dask.run_sweep(SMALL, client, batch_size=3, out=tmp_path / "dask")
    assert distributed["run"].tolist() == list(range(len(sweep)))
    assert distributed.attrs["ran"] == len(sweep)

    # Python, one machine: identical frames, dtypes included.
    local = sweep.run()
    pd.testing.assert_frame_equal(distributed, local)
    # Without a store: the gathered rows, the same.
    gathered = orrery.dask.run_sweep(SMALL, client, batch_size=5)
    pd.testing.assert_frame_equal(gathered, local)

    # The CLI's store, read with pandas: identical values.
    cli_out = tmp_path / "cli"
    subprocess.run(
        [str(orrery_bin), "sweep", str(SMALL), "--out", str(cli_out), "--no-plots", "--jobs", "2"],
        check=True,
        capture_output=True,
    )
    cli = pd.read_parquet(cli_out / "rows").sort_values("run").reset_index(drop=True)
    assert_same_rows(cli[list(distributed.columns)], distributed, sweep.columns)
    csv = pd.read_csv(cli_out / "rows.csv", keep_default_na=False, na_values={
        name: [""] for name, kind in sweep.columns if kind == "float"
    })
    assert_same_rows(csv, distributed, sweep.columns)
    # The Dask store is the CLI's format: the CLI resumes it and runs nothing.
    resumed = subprocess.run(
        [str(orrery_bin), "sweep", str(SMALL), "--out", str(tmp_path / "dask"), "--no-plots"],
        check=True,
        capture_output=True,
        text=True,
    )
    assert "all runs already in the store, nothing to run" in resumed.stdout, resumed.stdout
    after = pd.read_parquet(tmp_path / "dask" / "rows").sort_values("run").reset_index(drop=True)
    assert_same_rows(after[list(distributed.columns)], distributed, sweep.columns)


def test_resume_skips_committed_runs(client, tmp_path):
    sweep = orrery.Sweep(SMALL)
    out = tmp_path / "store"
    # Runs 0-4 in the store already (as a sweep interrupted there leaves it).
    store = orrery._native.NativeStore.open(str(out), sweep._native, False)
    store.commit(sweep._native.run([0, 1, 2, 3, 4], 1))
    del store
    frame = orrery.dask.run_sweep(SMALL, client, batch_size=4, out=out)
    assert frame.attrs["skipped"] == 5 and frame.attrs["ran"] == len(sweep) - 5
    pd.testing.assert_frame_equal(frame, sweep.run())


def test_errors(client, tmp_path):
    with pytest.raises(ValueError, match=r"batch_size must be at least 1"):
        orrery.dask.run_sweep(SMALL, client, batch_size=0)
    with pytest.raises(ValueError, match=r"missing\.toml"):
        orrery.dask.run_sweep(tmp_path / "missing.toml", client)
    # A worker that reads another sweep at the path fails the task loudly.
    with pytest.raises(RuntimeError, match=r"is not the client's sweep"):
        client.submit(orrery.dask._run_batch, str(SMALL), "fnv1a64:0000", [0], 1, pure=False).result()


def test_a_killed_worker_loses_no_row(tmp_path):
    sweep = orrery.Sweep(LONG)
    total = len(sweep)
    reference = sweep.run()
    assert (reference["status"] == "ok").all()
    out = tmp_path / "store"
    batch_size = 2
    batches = -(-total // batch_size)

    with local_cluster() as cluster, Client(cluster) as client:
        client.wait_for_workers(2, timeout=60)
        pids = client.run(os.getpid)  # worker address -> worker process id
        result: dict = {}

        def sweep_on_the_cluster() -> None:
            try:
                result["frame"] = orrery.dask.run_sweep(LONG, client, batch_size=batch_size, out=out)
            except BaseException as e:  # reported by the main thread
                result["error"] = e

        thread = threading.Thread(target=sweep_on_the_cluster)
        thread.start()
        victim = None
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and thread.is_alive():
            committed = list((out / "rows").glob("part-*.parquet")) if (out / "rows").is_dir() else []
            busy = {a: list(k) for a, k in client.processing().items() if k and a in pids}
            if committed and busy:
                victim = next(iter(busy))
                running = busy[victim]
                parts_before = len(committed)
                os.kill(pids[victim], signal.SIGKILL)
                break
            time.sleep(0.02)
        thread.join(timeout=300)
        assert not thread.is_alive(), "the sweep did not finish within 300 s of the kill"
        assert victim is not None, "no moment with a committed part and a busy worker to kill"
        # Killed mid-sweep: some batches were done, others still to run.
        assert 1 <= parts_before < batches
        assert running
        assert "error" not in result, result.get("error")
        # The killed process is gone (the nanny started a new one).
        assert pids[victim] not in client.run(os.getpid).values()

    frame = result["frame"]
    pd.testing.assert_frame_equal(frame, reference)
    # Every run exactly once in the store's parts: a killed task committed
    # nothing, its rerun committed its rows once.
    runs = []
    for part in sorted((out / "rows").glob("part-*.parquet")):
        runs.extend(pd.read_parquet(part)["run"].tolist())
    assert sorted(runs) == list(range(total))
    assert len(runs) == total
