"""Jobs on a Dask cluster, each in the same isolated worker as on one machine.

:func:`connect` opens a :class:`distributed.Client` on a scheduler address
(``tcp://HOST:PORT``, or ``local:N`` for a :class:`distributed.LocalCluster` of N
worker processes that closes with the client).  :func:`map_isolated` runs
``function(*args)`` for every ``args`` of a list of jobs on the cluster and yields
``(index, Outcome)`` as they finish, as :meth:`usd_xform.isolation.IsolatedPool.imap`
does on one machine:

* jobs travel in batches (a task costs the scheduler about 3 ms, a small file 0.6 ms
  to check): up to :data:`BATCH_FILES` jobs a task, fewer when their ``weights``
  (file sizes) add up past :data:`BATCH_BYTES`, and at least :data:`TASKS_PER_THREAD`
  tasks per worker thread while there are jobs enough, so that the load spreads;
* on the Dask worker, each job runs in an :class:`~usd_xform.isolation.IsolatedPool`
  worker forked from it (one per Dask worker thread, kept between tasks): a job that
  hangs, blows its memory limit or crashes usd-core fails alone and the Dask worker
  lives on;
* a Dask worker lost mid-task (killed, out of memory) has its tasks run again
  elsewhere by the scheduler (up to ``distributed.scheduler.allowed-failures`` times);
  a batch that still fails (:class:`distributed.KilledWorker`) is split into
  one-job tasks, and a one-job task that fails so is run again alone on the cluster
  at the end, so that a job that keeps killing its workers fails only itself
  (``"its Dask worker died 4 times ..."``) and a bystander that shared its workers
  is still run.

Workers need the same usd-xform version as the client (checked by every task) and
the same paths to the files; a relative path is resolved against the client's
working directory, in which every job runs when the worker has it.  ``distributed``
is an optional dependency (``pip install usd-xform[dask]``), imported only here and
only when a cluster is used.
"""

from __future__ import annotations

import itertools
import logging
import math
import multiprocessing
import os
import re
import threading
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

from usd_xform.errors import ClusterError, UsageError, UsdXformError
from usd_xform.isolation import IsolatedPool, Leftovers, Limits, Outcome

if TYPE_CHECKING:
    import distributed

__all__ = ["BATCH_BYTES", "BATCH_FILES", "CONNECT_TIMEOUT", "SCHEDULER_ENV", "TASKS_PER_THREAD", "TIMEOUT_ENV", "batches", "connect",
           "map_isolated", "scheduler_address"]

#: Environment variable naming the scheduler when no ``--scheduler`` is given.
SCHEDULER_ENV = "USD_XFORM_SCHEDULER"
#: Environment variable of :func:`connect`'s timeout in seconds.
TIMEOUT_ENV = "USD_XFORM_SCHEDULER_TIMEOUT"
#: Seconds :func:`connect` waits for the scheduler, and then for a first worker, by default.
CONNECT_TIMEOUT = 10.0
#: Most jobs in one task.
BATCH_FILES = 32
#: Most bytes of input (the jobs' weights) in one task, unless a single job weighs more.
BATCH_BYTES = 64 << 20
#: Tasks per worker thread that batching aims for at least, so that no thread idles
#: while another works through a long batch.
TASKS_PER_THREAD = 4

_LOCAL = re.compile(r"local:(\d+)")
_REMOTE = re.compile(r"(tcp|tls|ws|wss|ucx)://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9._-]+)(:\d{1,5})?/?")
_HOW = "give tcp://HOST:PORT (a running `dask scheduler`) or local:N (N worker processes on this machine)"


def scheduler_address(flag: str | None) -> str | None:
    """The scheduler to use: ``flag`` (``--scheduler``) when given, else
    ``$USD_XFORM_SCHEDULER``, else None (the local pool); empty = unset."""
    return flag or os.environ.get(SCHEDULER_ENV) or None


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:
        raise ClusterError(f"a Dask scheduler needs the distributed package ({exc}): "
                           "install usd-xform[dask] (pip install 'usd-xform[dask]')") from None
    return distributed


def _default_timeout() -> float:
    text = os.environ.get(TIMEOUT_ENV) or str(CONNECT_TIMEOUT)
    try:
        timeout = float(text)
    except ValueError:
        timeout = -1.0
    if not timeout > 0:
        raise UsageError(f"{TIMEOUT_ENV}={text!r}: give a number of seconds > 0")
    return timeout


def connect(address: str, timeout: float | None = None) -> distributed.Client:
    """A client of the scheduler at ``address``, with at least one worker.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` (also ``tls://``, ``ws://``, ``wss://``, ``ucx://``) of a
        running scheduler, or ``local:N``: a :class:`distributed.LocalCluster` of N
        worker processes with one thread each, closed with the client.
    timeout : float, optional
        Seconds to reach the scheduler, then as many for a worker to join it
        (default ``$USD_XFORM_SCHEDULER_TIMEOUT``, else :data:`CONNECT_TIMEOUT`).

    Raises
    ------
    UsageError
        ``address`` is neither form.
    ClusterError
        ``distributed`` is not installed, the scheduler cannot be reached, or no
        worker joined it in time.

    Use the client as a context manager (or ``.close()`` it).
    """
    local = _LOCAL.fullmatch(address.strip())
    if local is None and not _REMOTE.fullmatch(address.strip()):
        raise UsageError(f"{address!r} is not a Dask scheduler address: {_HOW}")
    if local is not None and int(local.group(1)) < 1:
        raise UsageError(f"{address!r}: a local cluster needs at least 1 worker")
    timeout = _default_timeout() if timeout is None else timeout
    distributed = _import_distributed()
    if local is not None:
        # no address: the client starts the LocalCluster and closes it with itself; no dashboard,
        # and the scheduler's HTTP server (health, metrics) on a free port, not 8787
        return distributed.Client(n_workers=int(local.group(1)), threads_per_worker=1, processes=True,
                                  dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                  silence_logs=logging.CRITICAL, set_as_default=False)
    try:
        client = distributed.Client(address.strip(), timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(f"cannot reach the Dask scheduler at {address} within {timeout:g} s "
                           f"({' '.join(str(exc).split())})") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        client.close()
        raise ClusterError(f"the Dask scheduler at {address} has no worker (none joined within {timeout:g} s): "
                           f"start some with `dask worker {address}`") from None
    return client


def batches(weights: Sequence[float], threads: int, most: int = BATCH_FILES, budget: float = BATCH_BYTES) -> list[list[int]]:
    """Job indices in consecutive batches: at most ``most`` jobs, and at most ``budget``
    of weight unless one job alone weighs more; small enough that ``threads`` worker
    threads get :data:`TASKS_PER_THREAD` batches each while jobs last."""
    size = max(1, min(most, math.ceil(len(weights) / (TASKS_PER_THREAD * max(1, threads)))))
    found: list[list[int]] = []
    load = 0.0
    for index, weight in enumerate(weights):
        if not found or len(found[-1]) >= size or (found[-1] and load + weight > budget):
            found.append([])
            load = 0.0
        found[-1].append(index)
        load += weight
    return found


# -- on the Dask worker ------------------------------------------------------------------

_pools = threading.local()


def _pool(limits: Limits) -> IsolatedPool:
    """This Dask worker thread's isolated pool (one process) under ``limits``, kept
    between tasks so that each task does not fork anew."""
    pool = getattr(_pools, "pool", None)
    if pool is not None and pool.limits == limits:
        return pool
    if pool is not None:
        pool.close()
    # A Dask worker runs as a daemonic process, which multiprocessing forbids to have
    # children lest they outlive it; isolated workers die with the thread that forked
    # them (usd_xform.isolation.die_with_parent), so they cannot.
    multiprocessing.current_process().daemon = False
    _pools.pool = IsolatedPool(1, limits)
    return _pools.pool


def _worker_limits(limits: Limits, default_memory: bool) -> Limits:
    """``limits``, with ``memory_mb`` unset filled (``default_memory``) with this Dask
    worker's memory limit shared among its threads."""
    if limits.memory_mb is not None or not default_memory:
        return limits
    from distributed import get_worker

    from usd_xform.isolation import default_memory_mb

    worker = get_worker()
    threads = max(1, worker.state.nthreads)
    total = worker.memory_manager.memory_limit
    memory = int(total / threads) >> 20 if total else default_memory_mb(threads)
    return Limits(timeout=limits.timeout, memory_mb=memory)


def _in_directory(directory: str, function: Callable, args: tuple) -> Any:
    """``function(*args)`` from ``directory`` when it exists here (in an isolated worker,
    which has one thread, so changing directory disturbs nothing else)."""
    try:
        os.chdir(directory)
    except OSError:
        pass
    return function(*args)


def _run_batch(version: str, function: Callable, directory: str, limits: Limits, default_memory: bool,
               jobs: list[tuple[int, tuple, str | None]]) -> list[tuple[int, Outcome]]:
    """One task: ``(index, args, writes)`` jobs through this thread's isolated pool.
    The temporaries that a failed job left beside the file it ``writes`` are removed."""
    from usd_xform import __version__

    if version != __version__:
        from distributed import get_worker

        raise ClusterError(f"the Dask worker {get_worker().address} runs usd-xform {__version__}, "
                           f"this client {version}: install the same version on every worker")
    pool = _pool(_worker_limits(limits, default_memory))
    leftovers = Leftovers([writes for _, _, writes in jobs if writes is not None])
    results = []
    for position, outcome in pool.imap(_in_directory, [(directory, function, args) for _, args, _ in jobs]):
        index, _, writes = jobs[position]
        if not outcome.ok and writes is not None:
            leftovers.remove(writes)
        results.append((index, outcome))
    return results


# -- on the client -----------------------------------------------------------------------


def _lost(exc: BaseException) -> str:
    """The one-line error of a job whose workers all died while running it."""
    last = getattr(getattr(exc, "last_worker", None), "address", None)
    times = getattr(exc, "allowed_failures", 0) + 1
    return f"its Dask worker died {times} times while running it" + (f" (the last one was {last})" if last else "")


def _failure(exc: BaseException, what: str) -> UsdXformError:
    """The error that ends a run when a task failed by itself (not by losing workers):
    the workers cannot run usd-xform."""
    if isinstance(exc, UsdXformError):
        return exc
    from usd_xform import __version__

    why = " ".join(f"{type(exc).__name__}: {exc}".split())
    return ClusterError(f"the Dask cluster could not run {what} ({why}); every worker needs usd-xform {__version__} "
                        "installed and the same paths to the files")


def map_isolated(client: distributed.Client, function: Callable, jobs: Sequence[tuple], limits: Limits | None = None,
                 *, weights: Sequence[float] | None = None, writes: Sequence[str | None] | None = None,
                 default_memory: bool = False, name: str = "usd-xform") -> Iterator[tuple[int, Outcome]]:
    """Run ``function(*args)`` for each ``args`` of ``jobs`` on the cluster of ``client``,
    each in an isolated worker on a Dask worker; yield ``(index, Outcome)`` as jobs
    finish (not in order: sort by index where order matters).

    Parameters
    ----------
    client : distributed.Client
        From :func:`connect` (or any client).
    function : callable
        A module-level function the workers can import; ``args`` and its result must
        pickle.
    jobs : sequence of tuple
        The arguments of each call.
    limits : Limits, optional
        Per-job time and memory limits, as in :class:`usd_xform.isolation.IsolatedPool`.
    weights : sequence of float, optional
        Each job's cost (its file's size in bytes), for batching (default: equal).
    writes : sequence of (str or None), optional
        The file each job writes, if any: the temporaries a failed job left beside
        it are removed (:class:`usd_xform.isolation.Leftovers`).
    default_memory : bool
        With ``limits.memory_mb`` None, give each job its Dask worker's memory limit
        divided among the worker's threads instead of no limit.
    name : str
        Prefix of the task keys (what the Dask dashboard shows).

    Yields
    ------
    (int, Outcome)
        A job that timed out, crashed or ran out of memory has ``Outcome.error`` as
        locally; one whose Dask workers kept dying under it has
        ``"its Dask worker died N times while running it (...)"``.

    Raises
    ------
    ClusterError
        A task failed by itself: the workers run another usd-xform version, cannot
        import it, or the connection to the scheduler was lost.

    Closing the generator early (an error, a Ctrl-C) cancels the tasks not yet done.
    """
    distributed = _import_distributed()
    from usd_xform import __version__

    limits = limits or Limits()
    weights = [1.0] * len(jobs) if weights is None else list(weights)
    writes = [None] * len(jobs) if writes is None else list(writes)
    directory = os.getcwd()
    token = uuid.uuid4().hex[:8]
    keys = itertools.count()
    pending: dict[distributed.Future, list[int]] = {}

    def submit(indices: list[int]) -> distributed.Future:
        future = client.submit(_run_batch, __version__, function, directory, limits, default_memory,
                               [(i, jobs[i], writes[i]) for i in indices], key=f"{name}-{token}-{next(keys)}",
                               pure=False)
        pending[future] = indices
        return future

    def settle(future: distributed.Future) -> tuple[str, Any]:
        """How a task ended: ``("done", results)``; ``("killed", KilledWorker)``, every
        worker that ran it having died; or ``("lost", None)``, its result lost with the
        worker holding it before it was fetched (the future is pending again)."""
        del pending[future]
        if future.status not in ("finished", "error", "cancelled"):
            client.cancel(future)
            return "lost", None
        try:  # (a result lost meanwhile is computed again, and may end so)
            return "done", future.result()
        except distributed.KilledWorker as exc:
            return "killed", exc
        except distributed.CancelledError:
            raise ClusterError(f"the Dask scheduler dropped the tasks of {name} (was it restarted?)") from None
        except Exception as exc:  # noqa: BLE001 - raised by the task itself: the workers cannot run it
            raise _failure(exc, name) from None

    threads = sum(client.nthreads().values()) or 1
    suspects: list[int] = []
    try:
        running = distributed.as_completed([submit(b) for b in batches(weights, threads)], loop=client.loop)
        for future in running:
            indices = pending[future]
            how, what = settle(future)
            if how == "done":
                yield from what
            elif how == "lost":
                running.add(submit(indices))
            elif len(indices) > 1:  # a batch whose workers died: each of its jobs on its own
                for index in indices:
                    running.add(submit([index]))
            else:  # one job: it, or a job beside it on the same workers, kills them; run it alone later
                suspects += indices
        for index in suspects:  # alone on the cluster: only this job can kill the worker running it
            how, what = "lost", None
            while how == "lost":
                [future] = distributed.as_completed([submit([index])], loop=client.loop)
                how, what = settle(future)
            yield from what if how == "done" else [(index, Outcome(error=_lost(what)))]
    finally:
        if pending:
            client.cancel(list(pending))
