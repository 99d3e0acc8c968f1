"""Calibration sweeps on a Dask cluster.

:func:`run_sweep` cuts a sweep's runs into batches; each batch is one Dask
task that runs its runs in the Rust core inside a worker process
(``Sweep(path).run(indices)``, the GIL released) and returns their rows.
The client gathers the rows as tasks finish and, given ``out``, commits
each batch as an atomic Parquet part of the same store ``orrery sweep``
writes (so a sweep interrupted on the cluster resumes on the cluster or on
one machine, and the other way round).

Why Dask distributed (and not Ray): its wheels are pure Python (nothing to
compile or to match against this package's native code), a
``LocalCluster`` of worker processes starts inside a test or a notebook
with no daemon, and the scheduler reruns the tasks of a worker that dies
(up to ``distributed.scheduler.allowed-failures`` times per task), which
is what a long sweep on preemptible machines needs. A task whose worker
dies is simply run again: a run is a pure function of the sweep file and
its index, so the rerun gives the same row.

Every worker must be able to import ``orrery`` (install the same wheel)
and read the sweep file and what it names (model, scenario) at the same
path as the client: a shared file system, or the same checkout on every
machine. Each task checks the sweep's fingerprint against the client's, so
a worker that sees another version of the files fails loudly instead of
returning other rows.
"""

from __future__ import annotations

import functools
import os
import socket
import uuid
from typing import Any, Dict, List, Optional, Sequence

import pandas as pd

from . import Sweep, _native, rows_to_frame

__all__ = ["run_sweep"]


@functools.lru_cache(maxsize=8)
def _worker_sweep(path: str) -> Sweep:
    """The sweep at ``path``, loaded once per worker process (loading compiles the model)."""
    return Sweep(path)


def _run_batch(path: str, fingerprint: str, indices: Sequence[int], jobs: Optional[int]) -> List[list]:
    """A Dask task: runs ``indices`` of the sweep at ``path`` and returns their rows as column lists.

    Raises :class:`RuntimeError` if the worker's sweep is not the client's
    (another fingerprint: other files at that path on this machine).
    """
    sweep = _worker_sweep(path)
    if sweep.fingerprint != fingerprint:
        raise RuntimeError(
            f"{path} on worker {socket.gethostname()} (pid {os.getpid()}) is not the client's sweep: "
            f"fingerprint {sweep.fingerprint}, the client's is {fingerprint}; "
            "every worker needs the same sweep, model and scenario files"
        )
    return [list(column) for column in sweep._native.run(list(indices), jobs)]


def _batches(runs: Sequence[int], size: int) -> List[List[int]]:
    """``runs`` cut into consecutive batches of at most ``size``."""
    return [list(runs[i : i + size]) for i in range(0, len(runs), size)]


def run_sweep(
    path: "str | os.PathLike[str]",
    client: Any,
    batch_size: int = 4,
    out: "Optional[str | os.PathLike[str]]" = None,
    fresh: bool = False,
    jobs_per_task: Optional[int] = 1,
    retries: int = 2,
) -> pd.DataFrame:
    """Runs the sweep file ``path`` on the Dask cluster of ``client`` and returns every row.

    ``batch_size`` runs make one task (fewer, larger tasks cost less
    scheduling; smaller ones lose less work to a dead worker and balance
    better). ``jobs_per_task`` is the number of threads a task runs its
    batch on (1: one task per worker thread keeps the cores busy without
    oversubscription; None: all the worker machine's cores). ``retries``
    reruns a task that raised (a worker that dies is handled by the
    scheduler, not counted here).

    With ``out``, the rows go into the sweep store in that directory as
    they arrive, one atomic Parquet part per task (the store of ``orrery
    sweep --out``; see :meth:`orrery.Sweep.run_to`): runs already in the
    store are not run again, another sweep's store is refused unless
    ``fresh``. The returned frame is then read back from the store's
    Parquet parts with pandas and pyarrow.

    Returns one row per run, sorted by run, with the sweep's typed columns
    (int64, float64 with NaN for null, str). Raises :class:`RuntimeError`
    if the rows do not hold every run exactly once.
    """
    if batch_size < 1:
        raise ValueError(f"batch_size must be at least 1, got {batch_size}")
    from distributed import as_completed

    sweep = Sweep(path)
    total = len(sweep)
    store = None
    done: set = set()
    if out is not None:
        store = _native.NativeStore.open(os.fspath(out), sweep._native, fresh)
        done = set(store.done)
    pending = [i for i in range(total) if i not in done]
    tag = uuid.uuid4().hex[:8]
    futures = [
        client.submit(
            _run_batch,
            sweep.path,
            sweep.fingerprint,
            batch,
            jobs_per_task,
            key=f"orrery-sweep-{sweep.name}-{tag}-runs-{batch[0]}-{batch[-1]}",
            retries=retries,
            pure=False,
        )
        for batch in _batches(pending, batch_size)
    ]
    gathered: List[pd.DataFrame] = []
    try:
        for _, values in as_completed(futures, with_results=True):
            if store is not None:
                store.commit(values)
            gathered.append(rows_to_frame(sweep.columns, values))
    finally:
        # On an error (or an interrupt) stop the rest; what is committed stays.
        for f in futures:
            f.cancel()

    if store is not None:
        store.finish()
        frame = _read_parts(os.fspath(out), sweep.columns)
    elif gathered:
        frame = pd.concat(gathered, ignore_index=True)
    else:
        frame = rows_to_frame(sweep.columns, [[] for _ in sweep.columns])
    frame = frame.sort_values("run", kind="stable").reset_index(drop=True)
    runs = frame["run"].tolist()
    if runs != list(range(total)):
        missing = sorted(set(range(total)) - set(runs))
        extra = sorted(r for r in set(runs) if runs.count(r) > 1)
        raise RuntimeError(
            f"sweep `{sweep.name}`: the rows do not hold every run exactly once "
            f"(missing {missing[:10]}, repeated {extra[:10]})"
        )
    frame.attrs["sweep"] = {"name": sweep.name, "fingerprint": sweep.fingerprint, "runs": total}
    frame.attrs["ran"] = len(pending)
    frame.attrs["skipped"] = len(done)
    return frame


def _read_parts(out: str, columns: Sequence) -> pd.DataFrame:
    """The store's Parquet parts as one frame (pandas + pyarrow), in the sweep's column order and dtypes."""
    frame = pd.read_parquet(os.path.join(out, "rows"), engine="pyarrow")
    names = [name for name, _ in columns]
    if sorted(frame.columns) != sorted(names):
        raise RuntimeError(f"{out}: the Parquet parts have columns {list(frame.columns)}, expected {names}")
    frame = frame[names]
    dtypes: Dict[str, Any] = {"int": "int64", "float": "float64", "text": str}
    return frame.astype({name: dtypes[kind] for name, kind in columns})
