"""Where the chunks of a study run: in this process, or on Dask workers (a local cluster of worker
processes, each with its own Taichi runtime, or an existing dask.distributed scheduler). Every chunk
is the same pure function of its configurations, so the result does not depend on where it ran."""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from typing import Any, Callable

Task = tuple[int, tuple[Any, ...]]  # (chunk index, arguments of the chunk function)


def run_serial(function: Callable, tasks: Iterable[Task]) -> Iterator[tuple[int, Any]]:
    """Chunks one after the other in this process."""
    for chunk, args in tasks:
        yield chunk, function(*args)


def run_dask(function: Callable, tasks: Iterable[Task], *, workers: int | None = None,
             scheduler: str | None = None, retries: int = 2) -> Iterator[tuple[int, Any]]:
    """Chunks on Dask, yielded as they finish. ``workers``: a local cluster of that many worker
    processes (spawned, not forked: Taichi is not fork-safe, TAICHI.md), the machine's cores split
    between them; ``scheduler``: the address of a running dask.distributed cluster. A chunk whose
    worker dies is run again (``retries`` times), so a lost worker costs only its chunk."""
    import logging

    from distributed import Client, LocalCluster, as_completed

    logging.getLogger("distributed").setLevel(logging.WARNING)  # the run's own progress line says enough

    if (workers is None) == (scheduler is None):
        raise ValueError("run_dask needs exactly one of workers or scheduler")
    cluster = None
    if scheduler is None:
        if workers < 1:
            raise ValueError(f"--workers {workers} is out of range: must be >= 1")
        threads = max(1, (os.cpu_count() or 1) // workers)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               env={"MWA_CPU_THREADS": str(threads)})
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = {client.submit(function, *args, retries=retries, pure=False, key=f"mwa-chunk-{chunk}-{os.getpid()}"): chunk
                   for chunk, args in tasks}
        for future in as_completed(futures):
            chunk = futures.pop(future)
            result = future.result()
            future.release()  # the cluster need not hold a chunk once it is here
            yield chunk, result
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
