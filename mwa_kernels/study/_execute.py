"""Where the chunks of a study run: in this process, or on Dask workers (a local cluster of worker
processes, each with its own Taichi runtime, or an existing dask.distributed scheduler). Every chunk
is the same pure function of its configurations, so the result does not depend on where it ran."""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator, Mapping
from typing import Any, Callable

from .._errors import InputError

Task = tuple[int, tuple[Any, ...]]  # (chunk index, arguments of the chunk function)

# a dask.distributed address: [protocol://]host:port, the host a name, an IPv4 or a bracketed IPv6 address
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ucx|ws|wss)://)?(?:[A-Za-z0-9_.-]+|\[[0-9A-Fa-f:.]+\]):(\d{1,5})")


def check_executor(workers: int | None, scheduler: str | None, names: Mapping[str, str] | None = None) -> None:
    """A ValueError naming the argument when ``workers`` and ``scheduler`` are not a valid choice of
    executor: at most one of them, a worker count >= 1, a scheduler address ``[tcp://]HOST:PORT``.
    Cheap, and called before anything is created, so a typo leaves nothing behind.

    Parameters
    ----------
    workers : int, optional
        local Dask workers.
    scheduler : str, optional
        the address of a running Dask scheduler.
    names : mapping, optional
        the caller's name of ``workers`` and ``scheduler`` in the messages (the command line's
        ``{"workers": "--workers", "scheduler": "--scheduler"}``); None: the argument names.

    Returns
    -------
    None

    Raises
    ------
    ValueError
        both given, a worker count < 1 or a malformed address.
    """
    name = {"workers": "workers", "scheduler": "scheduler"} | dict(names or {})
    if workers is not None and scheduler is not None:
        raise InputError(
            f"{name['workers']} and {name['scheduler']} exclude each other: a local cluster or an existing one"
        )
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"{name['workers']} = {workers!r} is out of range: must be an integer >= 1")
    if scheduler is not None:
        match = _ADDRESS.fullmatch(scheduler) if isinstance(scheduler, str) else None
        if match is None or not 1 <= int(match.group(1)) <= 65535:
            raise InputError(
                f"{name['scheduler']} = {scheduler!r} is not a scheduler address: use tcp://HOST:PORT "
                "(as the dask scheduler prints it)"
            )


def run_serial(function: Callable, tasks: Iterable[Task]) -> Iterator[tuple[int, Any]]:
    """Chunks one after the other in this process."""
    for chunk, args in tasks:
        yield chunk, function(*args)


#: How long [s] a Dask run waits with no worker connected (every worker died, or none joined) before it
#: gives up: long enough for a nanny to restart a worker or a batch system to start one (a worker's
#: Taichi start takes ~10 s), short enough that a run left without workers says so.
NO_WORKER_TIMEOUT = 120.0
#: How long [s] a Dask run waits for the scheduler to answer (a connection, a status query) before it
#: gives up; a scheduler that goes away mid-run is noticed at once (its futures are cancelled).
SCHEDULER_TIMEOUT = 30.0
#: How often [s] a Dask run looks at the cluster while no chunk finishes.
_POLL = 1.0


class ExecutorLost(RuntimeError):
    """The Dask cluster went away mid-run (no worker for too long, the scheduler lost, a chunk whose
    workers keep dying): the chunks finished before are kept. ``where`` names the cluster (``scheduler
    ADDRESS`` or ``N local workers``), ``what`` what happened; the message is ``where: what``."""

    def __init__(self, where: str, what: str) -> None:
        super().__init__(f"{where}: {what}")
        self.where, self.what = where, what


def run_dask(
    function: Callable,
    tasks: Iterable[Task],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    retries: int = 2,
    no_worker_timeout: float | None = None,
    scheduler_timeout: float | None = None,
) -> Iterator[tuple[int, Any]]:
    """Chunks on Dask, yielded as they finish. ``workers``: a local cluster of that many worker
    processes (spawned, not forked: Taichi is not fork-safe), the machine's cores split
    between them; ``scheduler``: the address of a running dask.distributed cluster. A chunk whose
    worker dies is run again (``retries`` times), so a lost worker costs only its chunk. With no
    worker for ``no_worker_timeout`` s (default NO_WORKER_TIMEOUT), a scheduler lost or not answering
    within ``scheduler_timeout`` s (default SCHEDULER_TIMEOUT),
    or a chunk whose workers died ``retries + 1`` times, an ExecutorLost says so in one line (the
    chunks yielded before are the caller's to keep)."""
    import logging
    import time
    from concurrent.futures import CancelledError

    from distributed import Client, LocalCluster, wait
    from distributed.scheduler import KilledWorker

    if (workers is None) == (scheduler is None):
        raise InputError("run_dask needs exactly one of workers or scheduler")
    check_executor(workers, scheduler)
    no_worker_timeout = NO_WORKER_TIMEOUT if no_worker_timeout is None else no_worker_timeout
    scheduler_timeout = SCHEDULER_TIMEOUT if scheduler_timeout is None else scheduler_timeout
    for name, value in (("no_worker_timeout", no_worker_timeout), ("scheduler_timeout", scheduler_timeout)):
        if not (isinstance(value, (int, float)) and value > 0):
            raise InputError(f"{name} = {value!r} is out of range: must be > 0 s")
    where = f"scheduler {scheduler}" if scheduler else f"{workers} local workers"
    # the run's own progress line and messages say enough; distributed's reconnect errors (logged by its
    # client's thread, also after the run) are ours to word
    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"]:
        logging.getLogger(name).setLevel(logging.CRITICAL)  # dask's config sets some children's levels itself
    cluster = None
    try:
        if scheduler is None:
            threads = max(1, (os.cpu_count() or 1) // workers)
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env={"MWA_CPU_THREADS": str(threads)},
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=scheduler_timeout)
            except (OSError, TimeoutError) as exc:  # no scheduler there: one line, not distributed's traceback
                raise InputError(f"scheduler {scheduler}: cannot connect ({exc}); is the scheduler running?") from None
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    try:
        futures = {
            client.submit(function, *args, retries=retries, pure=False, key=f"mwa-chunk-{chunk}-{os.getpid()}"): chunk
            for chunk, args in tasks
        }
        total, pending, idle_since = len(futures), set(futures), None

        def lost(what: str) -> ExecutorLost:
            return ExecutorLost(where, f"{what}: {len(pending)} of {total} chunks not run")

        while pending:
            try:
                done, pending = wait(pending, timeout=_POLL, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            except CancelledError:
                raise lost("lost the connection to the scheduler (killed, or the network)") from None
            for future in done:
                chunk = futures.pop(future)
                try:
                    result = future.result()
                except CancelledError:
                    raise lost("lost the connection to the scheduler (killed, or the network)") from None
                except KilledWorker:
                    raise lost(f"chunk {chunk} killed its worker {retries + 1} times (out of memory?)") from None
                future.release()  # the cluster need not hold a chunk once it is here
                yield chunk, result
            if done:
                idle_since = None
                continue
            try:
                count = len(client.scheduler_info()["workers"])
            except (OSError, TimeoutError, KeyError, ValueError):
                raise lost(
                    f"the scheduler does not answer (killed, or the network); waited up to {scheduler_timeout:g} s"
                ) from None
            if count:
                idle_since = None
            elif idle_since is None:
                idle_since = time.monotonic()
            elif time.monotonic() - idle_since > no_worker_timeout:
                raise lost(f"no worker for {no_worker_timeout:g} s (every worker died, or none joined)")
    finally:
        try:
            client.close(timeout=scheduler_timeout)
        except (OSError, TimeoutError):
            pass  # a scheduler that went away takes its client with it
        if cluster is not None:
            cluster.close()
