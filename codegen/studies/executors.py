"""Where a study's tasks run: here, local processes, or a Dask cluster.

Every executor calls the same task function with the same arguments and yields each
task's result as it finishes (in any order; the caller stores it under the task's key),
so a study's rows are the same whichever ran them.

* ``processes`` (the default): a pool of forked local processes (the context is inherited,
  not pickled); with one worker, this process;
* ``local``: a Dask ``LocalCluster`` of that many single-threaded worker processes;
* ``tcp://HOST:PORT`` (or ``tls://``): an existing Dask scheduler; its workers need this package
  installed (the same version: checked before any task is sent).
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Callable, Iterator
from typing import Any

from codegen.errors import DesignError, Problem

__all__ = ["SCHEDULERS", "check_scheduler", "Executor", "describe"]

SCHEDULERS = ("processes", "local")
"""The named executors; any other value must be a Dask scheduler address."""

_ADDRESS = re.compile(r"^(tcp|tls)://[A-Za-z0-9_.\-\[\]:]{1,253}:\d{1,5}$")
CONNECT_TIMEOUT_S = 10.0
"""How long a scheduler address may take to answer (s)."""

_CONTEXT = None     # the study context, inherited by forked processes


def check_scheduler(scheduler: str, path: str = "scheduler") -> None:
    """A scheduler that is neither a named executor nor a ``tcp://HOST:PORT`` address is one problem."""
    if scheduler in SCHEDULERS:
        return
    if not isinstance(scheduler, str) or not _ADDRESS.match(scheduler):
        raise DesignError([Problem(path, scheduler, f"one of {', '.join(SCHEDULERS)} or a Dask scheduler address "
                                                    f"tcp://HOST:PORT", argument=True)])


def describe(scheduler: str, workers: int) -> str:
    if scheduler == "processes":
        return f"{workers} local process{'es' if workers > 1 else ''}" if workers > 1 else "this process"
    if scheduler == "local":
        return f"Dask LocalCluster of {workers} worker process{'es' if workers > 1 else ''}"
    return f"Dask scheduler {scheduler}"


def _with_context(fn, *args):
    return fn(_CONTEXT, *args)


IN_FLIGHT_PER_WORKER = 4
"""Tasks submitted ahead per worker: a study of many tasks never holds them all as futures."""


def _processes(fn, context, tasks, workers: int) -> Iterator:
    global _CONTEXT
    if workers <= 1 or len(tasks) <= 1:
        for key, args in tasks:
            yield key, fn(context, *args)
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    _CONTEXT = context
    pool = ProcessPoolExecutor(min(workers, len(tasks)), mp_context=multiprocessing.get_context("fork"))
    try:
        queue = iter(tasks)
        pending: dict = {}
        for key, args in queue:
            pending[pool.submit(_with_context, fn, *args)] = key
            if len(pending) >= IN_FLIGHT_PER_WORKER * workers:
                break
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                key = pending.pop(f)
                yield key, f.result()
                nxt = next(queue, None)
                if nxt is not None:
                    pending[pool.submit(_with_context, fn, *nxt[1])] = nxt[0]
    except BaseException:
        # Ctrl-C, SIGTERM or a failed task: stop the workers now rather than finish the queue.
        for p in list(getattr(pool, "_processes", {}).values()):
            p.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown()
    finally:
        _CONTEXT = None


def _dask_client(scheduler: str, workers: int):
    import logging

    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise DesignError([Problem("scheduler", scheduler, "processes (Dask is not installed: pip install "
                                                           "'dask[distributed]')", argument=True)]) from None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
        return Client(cluster), cluster
    import socket

    host, _, port = scheduler.split("://", 1)[1].rpartition(":")
    try:
        # A refused or unroutable address answers here at once; Dask's client would retry until its timeout.
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S).close()
        client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = " ".join(str(exc).split())[:80] or type(exc).__name__
        if isinstance(exc, TimeoutError):
            reason = f"no answer in {CONNECT_TIMEOUT_S:g} s"
        raise DesignError([Problem("scheduler", scheduler, f"a reachable Dask scheduler address ({reason})",
                                   argument=True)]) from None
    return client, None


def _remote_version():
    from codegen.version import __version__

    return __version__


class Executor:
    """Where the tasks run, opened before any work (an unreachable scheduler is refused first).

    Use as a context manager; :meth:`run` yields ``(key, fn(context, *args))`` for every ``(key, args)`` of
    ``tasks`` as each finishes. A task that raises ends the iteration with its exception (the finished ones
    were yielded first).
    """

    def __init__(self, scheduler: str = "processes", workers: int = 2):
        self.scheduler = scheduler
        self.workers = workers
        self.client: Any = None
        self.cluster: Any = None

    def __enter__(self) -> Executor:
        if self.scheduler == "processes":
            return self
        import warnings

        from codegen.version import __version__

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")     # Dask's own notices (ports, versions) stay off the terminal
            self.client, self.cluster = _dask_client(self.scheduler, self.workers)
            if self.cluster is None:
                problem = None
                try:
                    versions = set(self.client.run(_remote_version).values())
                except Exception as exc:        # a worker without this package
                    problem = (f"workers that import codegen {__version__} (they fail: "
                               f"{' '.join(str(exc).split())[:80]})")
                else:
                    if not versions:
                        problem = "a scheduler with at least one worker (it has none)"
                    elif versions - {__version__}:
                        problem = f"workers running codegen {__version__} (they run {', '.join(sorted(versions))})"
                if problem is not None:
                    self.__exit__(None, None, None)
                    raise DesignError([Problem("scheduler", self.scheduler, problem, argument=True)])
        return self

    def __exit__(self, *exc) -> None:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        self.client = self.cluster = None

    def run(self, fn: Callable, context, tasks: list) -> Iterator:
        if self.client is None:
            yield from _processes(fn, context, tasks, self.workers)
            return
        if not tasks:
            return
        import warnings

        from dask.distributed import as_completed

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ctx = self.client.scatter(context, broadcast=True)
            # Keys unique to this run: two studies on one scheduler must never share a result.
            token = uuid.uuid4().hex
            queue = iter(tasks)
            window = IN_FLIGHT_PER_WORKER * max(1, len(self.client.scheduler_info().get("workers", {})))
            first = [next(queue) for _ in range(min(window, len(tasks)))]
            futures = {self.client.submit(fn, ctx, *args, key=f"codegen-study-{token}-{key}", pure=False): key
                       for key, args in first}
            ac = as_completed(list(futures))
            for f in ac:
                key = futures.pop(f)
                yield key, f.result()
                nxt = next(queue, None)
                if nxt is not None:
                    g = self.client.submit(fn, ctx, *nxt[1], key=f"codegen-study-{token}-{nxt[0]}", pure=False)
                    futures[g] = nxt[0]
                    ac.add(g)
