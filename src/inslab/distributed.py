"""Running member batches (Monte Carlo, sweeps) on a Dask cluster.

:func:`cluster_client` connects to an existing scheduler (``tcp://HOST:PORT``) or starts a
local cluster of N worker processes on 127.0.0.1; :class:`DaskExecutor` runs the tasks of
:func:`inslab.batch.run_members` on it. The results are the same bits as in-process
(:mod:`inslab.batch` explains why).

Tasks are pure functions of (scenario, member range): when a worker dies the scheduler
re-runs its tasks elsewhere, so a lost worker costs time, not results. Each worker computes
a scenario's truth once and keeps it in a per-process cache
(:func:`inslab.batch.shared_truth`). At most ``window`` tasks are in flight, so the client's
memory does not grow with the number of members. ``docs/scale-out.md`` has the how-to and
the scaling model.
"""
from __future__ import annotations

import contextlib
import logging
import re
import time
import uuid

from inslab._exceptions import ConfigError

#: how long to try to reach a scheduler [s] before giving up with a clear message
CONNECT_TIMEOUT_S = 3.0
#: how long to wait for the first worker of a scheduler [s]
WORKER_WAIT_S = 30.0

_ADDRESS_RE = re.compile(r"^(?:(?:tcp|tls)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):\d{1,5}$")


class ClusterError(ConfigError):
    """A cluster that cannot be used (bad address, unreachable scheduler, no workers): a
    user error with one message and exit code 2."""

    def __init__(self, option: str, value, message: str):
        super().__init__(option, value, message=message)


def check_address(address: str) -> str:
    """The scheduler address, checked to be ``tcp://HOST:PORT`` (or ``tls://``, or ``HOST:PORT``)."""
    text = str(address).strip()
    if not _ADDRESS_RE.match(text):
        raise ClusterError("--scheduler", address, f"--scheduler {address!r}: expected a Dask scheduler "
                           "address tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786")
    return text if "://" in text else "tcp://" + text


def _serves_dashboard(dask_scheduler=None) -> bool:
    """On the scheduler: whether its HTTP server carries the bokeh dashboard (Dask mounts
    it as an extra application of the server; without bokeh, or with ``dashboard=False``,
    the server has only its JSON/Prometheus routes)."""
    return bool(getattr(dask_scheduler.http_application, "applications", None))


def dashboard_link(client) -> str | None:
    """The link to the scheduler's live dashboard, or None when it serves none.

    The dashboard is Dask's (bokeh >= 3.1 where the scheduler runs). The scheduler is asked
    whether its HTTP server carries it; a scheduler that refuses to run the question (a
    locked-down one) is trusted on its HTTP service alone.
    """
    try:
        services = client.scheduler_info().get("services", {})
    except Exception:  # pragma: no cover - a scheduler that went away
        return None
    if "dashboard" not in services:
        return None
    try:
        serves = client.run_on_scheduler(_serves_dashboard)
    except Exception:  # pragma: no cover - run_on_scheduler disabled on that scheduler
        serves = True
    return client.dashboard_link if serves else None


@contextlib.contextmanager
def cluster_client(scheduler: str | None = None, workers: int | None = None, *, dashboard: bool = True,
                   connect_timeout: float = CONNECT_TIMEOUT_S, worker_wait: float = WORKER_WAIT_S):
    """A :class:`distributed.Client` on a scheduler address or on a new local cluster.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running scheduler.
    workers : int, optional
        Start a :class:`distributed.LocalCluster` of this many single-threaded worker
        processes bound to 127.0.0.1 (closed on exit).
    dashboard : bool
        Serve the dashboard of a local cluster on 127.0.0.1 (a free port), when bokeh is
        installed.
    connect_timeout : float
        [s] bound on reaching the scheduler.
    worker_wait : float
        [s] bound on waiting for the scheduler's first worker.

    Raises
    ------
    ClusterError
        Both or neither given, a bad address, an unreachable scheduler, no workers.
    """
    if (scheduler is None) == (workers is None):
        raise ClusterError("--scheduler", scheduler, "give either --scheduler tcp://HOST:PORT or --workers N, not both")
    import dask
    from distributed import Client, LocalCluster

    timeouts = {"distributed.comm.timeouts.connect": f"{connect_timeout}s"}
    with dask.config.set(timeouts), contextlib.ExitStack() as stack:
        if workers is not None:
            if int(workers) < 1:
                raise ClusterError("--workers", workers, f"--workers {workers}: expected at least 1 worker")
            # every listening socket on loopback; the HTTP server (and the dashboard, when on
            # and bokeh is installed) on a free port
            cluster = stack.enter_context(LocalCluster(
                n_workers=int(workers), threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": bool(dashboard)},
                silence_logs=logging.ERROR))
            client = stack.enter_context(Client(cluster, timeout=f"{max(connect_timeout, 10.0)}s"))
        else:
            address = check_address(scheduler)
            try:
                client = stack.enter_context(Client(address, timeout=f"{connect_timeout}s"))
            except (OSError, TimeoutError) as exc:
                raise ClusterError("--scheduler", scheduler, f"--scheduler {scheduler}: cannot reach a Dask "
                                   f"scheduler there within {connect_timeout:g} s ({type(exc).__name__}); "
                                   "is `dask scheduler` running and the port open?") from None
            try:
                client.wait_for_workers(1, timeout=worker_wait)
            except (OSError, TimeoutError):
                raise ClusterError("--scheduler", scheduler, f"--scheduler {scheduler}: the scheduler has no "
                                   f"workers after {worker_wait:g} s; start some with "
                                   f"`dask worker {address} --nthreads 1`") from None
        yield client


class DaskExecutor:
    """Runs :func:`inslab.batch.run_members` tasks on a Dask client.

    Parameters
    ----------
    client : distributed.Client
    window : int, optional
        Tasks in flight at most (default 2 per worker thread + 1): bounds the results
        waiting in the client.
    numba_threads : int
        numba threads per task (1: one task per worker thread, no oversubscription).
    """

    #: member sets are split into tasks (:func:`inslab.batch.map_member_ranges`)
    splits = True

    def __init__(self, client, window: int | None = None, numba_threads: int = 1):
        self.client = client
        self.numba_threads = numba_threads
        self.slots = max(1, sum(client.nthreads().values()))
        self.window = window or 2 * self.slots + 1
        self.description = f"Dask, {len(client.nthreads())} workers, {self.slots} threads"

    def map_unordered(self, fn, tasks):
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        token = uuid.uuid4().hex[:10]
        it = enumerate(tasks)
        ac = as_completed()

        def submit():
            k, args = next(it, (None, None))
            if args is None:
                return False
            ac.add(self.client.submit(fn, *args, key=f"inslab-members-{token}-{k}", pure=False))
            return True

        for _ in range(self.window):
            if not submit():
                break
        for fut in ac:
            try:
                res = fut.result()
            except KilledWorker as exc:
                raise RuntimeError(f"a task of members {fut.key} killed {exc.args[-1] if exc.args else ''} "
                                   "workers in a row (out of memory?); giving up") from None
            fut.release()
            submit()
            yield res


class MemberProgress:
    """Terminal progress of a member run: members done, members/s and the time left (rich).

    Call as ``progress(done, total)``; shows after ``delay`` seconds and only when ``console``
    (default: rich's, stdout) is a terminal (not in a pipe, a log or a test); :meth:`close`
    at the end.
    """

    def __init__(self, description: str, total: int, delay: float = 0.5, console=None):
        self.description = description
        self.total = total
        self.delay = delay
        self.console = console
        self.start = time.perf_counter()
        self._progress = None
        self._task = None

    def __call__(self, done: int, total: int):
        if self._progress is None:
            if time.perf_counter() - self.start < self.delay or done >= total:
                return
            if self.console is None:
                from rich.console import Console

                self.console = Console()
            if not self.console.is_terminal:
                return
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self._progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                      TextColumn("members, {task.fields[rate]}"), TimeRemainingColumn(),
                                      console=self.console, transient=True)
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=total, rate="")
        dt = time.perf_counter() - self.start
        rate = f"{done / dt:,.0f}/s" if dt > 0 else ""
        self._progress.update(self._task, completed=done, rate=rate)

    def close(self):
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
