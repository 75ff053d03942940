"""Where the chunks of a study run: in this process, or on Dask workers (a local cluster of worker
processes, each with its own Taichi runtime, or an existing dask.distributed scheduler). Every chunk
is the same pure function of its configurations, so the result does not depend on where it ran."""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator
from typing import Any, Callable

Task = tuple[int, tuple[Any, ...]]  # (chunk index, arguments of the chunk function)

# a dask.distributed address: [protocol://]host:port, the host a name, an IPv4 or a bracketed IPv6 address
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ucx|ws|wss)://)?(?:[A-Za-z0-9_.-]+|\[[0-9A-Fa-f:.]+\]):(\d{1,5})")


def check_executor(workers: int | None, scheduler: str | None) -> None:
    """A ValueError naming the option when ``workers`` and ``scheduler`` are not a valid choice of
    executor: at most one of them, a worker count >= 1, a scheduler address ``[tcp://]HOST:PORT``.
    Cheap, and called before anything is created, so a typo leaves nothing behind."""
    if workers is not None and scheduler is not None:
        raise ValueError("--workers and --scheduler exclude each other: a local cluster or an existing one")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"--workers {workers!r} is out of range: must be an integer >= 1")
    if scheduler is not None:
        match = _ADDRESS.fullmatch(scheduler) if isinstance(scheduler, str) else None
        if match is None or not 1 <= int(match.group(1)) <= 65535:
            raise ValueError(f"--scheduler {scheduler!r} is not a scheduler address: use tcp://HOST:PORT "
                             "(as the dask scheduler prints it)")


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
    check_executor(workers, scheduler)
    cluster = None
    if scheduler is None:
        threads = max(1, (os.cpu_count() or 1) // workers)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               env={"MWA_CPU_THREADS": str(threads)})
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler)
        except (OSError, TimeoutError) as exc:  # no scheduler there: one line, not distributed's traceback
            raise ValueError(f"--scheduler {scheduler}: cannot connect ({exc}); is the scheduler running?") from None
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
