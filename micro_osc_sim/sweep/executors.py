"""Where points run: a local process pool or a Dask cluster, behind one interface.

``executor.run(fn, items)`` yields ``(item, result, failure)`` as each item finishes, in
completion order; ``failure`` is the text of an infrastructure failure (a worker process
died, the cluster lost the task) and then ``result`` is None. ``fn`` itself should not raise
(``runner.run_point`` never does). Both back ends load the numba kernels once per worker
process (``runner.ensure_warm``), not once per point.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from micro_osc_sim.sweep.runner import ensure_warm

# The model build's eigen-solve (LAPACK) gives results that differ in the last digits with
# the number of BLAS threads, and these grow through the contact dynamics (1e-4 relative in
# the compression). Every worker therefore runs BLAS on one thread — the parallelism is one
# point per worker — like Dask's nannies do by default (distributed's pre-spawn-environ).
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@contextlib.contextmanager
def single_thread_blas_env():
    """os.environ with BLAS_ENV while worker processes are started, then as it was."""
    old = {k: os.environ.get(k) for k in BLAS_ENV}
    os.environ.update(BLAS_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _exit_with_parent(parent: int, poll: float = 0.25) -> None:
    """Watchdog thread of a worker: end the process as soon as its parent is gone (killed
    with SIGKILL, or died), instead of finishing a point nobody will read."""
    while True:
        time.sleep(poll)
        if os.getppid() != parent:
            os._exit(3)


def worker_start(parent: int, initializer: Callable | None = None) -> None:
    """Initializer of every pool worker: leave Ctrl-C to the parent (which stops the pool),
    die with the parent, then warm up (``initializer``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True,
                     name="exit-with-parent").start()
    if initializer is not None:
        initializer()


class InlineExecutor:
    """Every item in this process, one after the other (``--workers 0``: debugging, tests).

    BLAS here runs with this process's thread count: values can differ in the last digits
    from the workers' (see BLAS_ENV) unless the process was started with BLAS_ENV set.
    """

    def run(self, fn: Callable, items: Iterable) -> Iterator[tuple[object, object, str | None]]:
        ensure_warm()
        for it in items:
            yield it, fn(it), None

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def _run_chunk(fn: Callable, items: list) -> list:
    """fn over a chunk of items in a worker, in order (fn does not raise: runner.run_point)."""
    return [fn(it) for it in items]


class PoolExecutor:
    """``n`` local worker processes (spawned: no state inherited from the parent), each
    warmed up once by its initializer. One item per task, or ``chunk`` items per task (a
    chunk's results come back together: fewer round trips through the parent, but a killed
    sweep loses the chunks that were running; bench/sweep_scaling.py --chunks measured no
    consistent gain on 2 shared cores, so it is not the default). A pool broken by a dying
    worker is rebuilt (up to ``max_restarts`` times) and its unfinished items are resubmitted."""

    def __init__(self, n: int, max_restarts: int = 2, initializer: Callable | None = ensure_warm,
                 chunk: int | None = None):
        self.n = max(1, int(n))
        self.max_restarts = max_restarts
        self.initializer = initializer
        self.chunk = chunk
        self._pool: ProcessPoolExecutor | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        init = functools.partial(worker_start, os.getpid(), self.initializer)
        return ProcessPoolExecutor(max_workers=self.n, initializer=init,
                                   mp_context=multiprocessing.get_context("spawn"))

    def worker_pids(self) -> list[int]:
        """PIDs of the live worker processes (for tests and diagnostics)."""
        procs = getattr(self._pool, "_processes", None) or {}
        return [p.pid for p in list(procs.values()) if p.is_alive()]

    def abort(self) -> None:
        """Stop now: cancel queued points and terminate the workers (their running points
        are lost, not saved: a rerun does them again)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.terminate()
        deadline = time.monotonic() + 5.0
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(max(0.0, deadline - time.monotonic()))
                if p.is_alive():
                    p.kill()
                    p.join(1.0)

    def run(self, fn: Callable, items: Iterable) -> Iterator[tuple[object, object, str | None]]:
        todo = list(items)
        restarts = 0
        while todo:
            if self._pool is None:  # kept across run() calls: workers stay warm
                self._pool = self._new_pool()
            k = max(1, int(self.chunk or 1))
            chunks = [todo[i:i + k] for i in range(0, len(todo), k)]
            # New workers start during submit; they get one-thread BLAS.
            with single_thread_blas_env():
                futs = {self._pool.submit(_run_chunk, fn, c): c for c in chunks}
            todo = []
            broken = False
            pending = set(futs)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    try:
                        res = f.result()
                    except BrokenProcessPool:
                        broken = True
                        todo.extend(futs[f])
                        continue
                    except Exception as e:  # noqa: BLE001 - reported, the sweep goes on
                        for it in futs[f]:
                            yield it, None, f"{type(e).__name__}: {e}"
                        continue
                    yield from ((it, r, None) for it, r in zip(futs[f], res, strict=True))
            if broken:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
                restarts += 1
                if restarts > self.max_restarts:
                    for it in todo:
                        yield it, None, ("worker process died (pool broken "
                                         f"{restarts} times); not retried in this run")
                    return

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _warmup_plugin():
    from distributed import WorkerPlugin

    class WarmupPlugin(WorkerPlugin):
        """Loads the numba kernels when a worker joins (off the worker's event loop)."""

        name = "micro-osc-sim-warmup"

        async def setup(self, worker):
            import asyncio

            await asyncio.to_thread(ensure_warm)

    return WarmupPlugin()


class DaskExecutor:
    """Points as tasks on a Dask cluster: ``address`` of a running scheduler, or 'local' for a
    LocalCluster of ``n`` single-threaded worker processes (closed with the executor).

    A task whose worker dies is retried by the scheduler (``distributed``'s allowed-failures);
    one that keeps killing workers comes back as a failure.
    """

    def __init__(self, address: str, n: int = 1):
        from distributed import Client, LocalCluster

        self._cluster = None
        if address == "local":
            self._cluster = LocalCluster(n_workers=max(1, int(n)), threads_per_worker=1,
                                         processes=True, dashboard_address=None)
            address = self._cluster.scheduler_address
        self.client = Client(address)
        # Warm the workers there now, and any worker that joins later.
        self.client.register_plugin(_warmup_plugin())

    def run(self, fn: Callable, items: Iterable) -> Iterator[tuple[object, object, str | None]]:
        from distributed import as_completed

        items = list(items)
        futs = {}
        for it in items:
            futs[self.client.submit(fn, it, pure=False)] = it
        for f in as_completed(list(futs)):
            it = futs.pop(f)
            try:
                res = f.result()
            except Exception as e:  # noqa: BLE001 - KilledWorker, CancelledError, ...
                yield it, None, f"{type(e).__name__}: {e}"
                continue
            finally:
                f.release()
            yield it, res, None

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def abort(self) -> None:
        """Cancel every task, then close (a LocalCluster takes its workers with it)."""
        with contextlib.suppress(Exception):
            self.client.cancel(list(self.client.futures.values()) if hasattr(
                self.client, "futures") else [])
        self.close()


def make_executor(workers: int, scheduler: str | None):
    """DaskExecutor(scheduler, workers) with a scheduler; else PoolExecutor(workers), or
    InlineExecutor for workers = 0."""
    if scheduler:
        return DaskExecutor(scheduler, workers)
    if workers <= 0:
        return InlineExecutor()
    return PoolExecutor(workers)
