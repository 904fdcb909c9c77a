"""Running a campaign's batches on Dask distributed, streaming each finished batch to disk.

:func:`run_batches` submits every batch of runs as one task (``experiment.run_batch``) to a Dask
cluster — an existing one (``scheduler``) or a ``LocalCluster`` with one single-threaded worker
process per core — and hands each batch's rows to ``on_batch`` as soon as it finishes
(``as_completed``), so the caller can write it at once. The experiment is scattered to every worker
once. A worker that dies loses nothing: the scheduler runs its batches again elsewhere (and a task
that raises is retried), and since run k depends on (seed, k) alone a batch run twice gives the
same rows.
"""

from __future__ import annotations

import os
import time
from typing import Callable

from ..util.errors import HinfgenError
from .experiment import Experiment, run_batch


def timed_batch(experiment: Experiment, indices) -> tuple[list[dict], float]:
    """``run_batch`` and the seconds it took in the worker (for Dask's share of the wall time)."""
    start = time.perf_counter()
    rows = run_batch(experiment, indices)
    return rows, time.perf_counter() - start


def client_for(scheduler: str | None, workers: int | None):
    """A Dask client: of the cluster at ``scheduler``, else of a new local one (processes, one thread each)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise HinfgenError("the campaign engine needs Dask: pip install 'hinfgen[campaign]'") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as err:
            raise HinfgenError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({err})") from None
    count = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=count, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
    )  # CRITICAL: no worker heartbeat noise at shutdown
    return Client(cluster)


def run_batches(
    client, experiment: Experiment, batches: dict[int, list[int]], on_batch: Callable[[int, list[dict], float], None]
) -> None:
    """Run every batch (number -> run indices) on ``client``; ``on_batch(number, rows, compute_seconds)``
    in the order they finish."""
    from dask.distributed import as_completed

    if not batches:
        return
    shared = client.scatter(experiment, broadcast=True, hash=False)
    futures, numbers = [], {}
    for number, indices in sorted(batches.items()):
        future = client.submit(
            timed_batch,
            shared,
            indices,
            retries=2,
            pure=False,
            key=f"campaign-batch-{number}-{os.getpid()}-{time.monotonic_ns()}",
        )
        futures.append(future)
        numbers[future.key] = number
    for future in as_completed(futures):
        rows, seconds = future.result()
        on_batch(numbers[future.key], rows, seconds)
        future.release()
