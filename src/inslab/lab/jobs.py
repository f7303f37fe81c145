"""Bounded computation of the lab server: a compute pool with admission control, and
background jobs with progress.

- :class:`Compute` runs the quick computations (simulate, compare, Monte Carlo) on a small
  thread pool; at most ``limits.max_pending`` are admitted at once (running + waiting), more
  are refused with HTTP 429 (``Retry-After``). When numba's threading layer is not thread-safe (``workqueue``)
  the runs are serialised.
- :class:`Jobs` keeps background jobs: in-process ones (the same computations with progress)
  and study/report jobs run in a child process (``python -m inslab.lab.worker``), one at a time,
  stopped after ``limits.job_timeout_s``. Their files stay in a private temporary folder of the
  server and are served by name from the job's own list, never by a path from the request.
"""
from __future__ import annotations

import asyncio
import json
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from inslab._exceptions import NumericalError
from inslab.lab.limits import Limits
from inslab.lab.core import LabError

#: ``Retry-After`` [s] of a busy answer: a run of the compute pool takes well under a second at
#: the bounds (docs/lab.md, "Speed"); a study or report process takes tens of seconds
RETRY_AFTER_RUN_S = 1
RETRY_AFTER_PROCESS_S = 10


class Compute:
    """The compute pool (see the module docstring)."""

    def __init__(self, limits: Limits):
        self.limits = limits
        self._pool = ThreadPoolExecutor(max_workers=max(1, limits.workers), thread_name_prefix="inslab-lab")
        self._lock = threading.Lock()
        self._serial = threading.Lock()
        self._pending = 0
        self.thread_safe: bool | None = None  # None: not known yet (serialise)

    @property
    def pending(self) -> int:
        return self._pending

    def admit(self) -> None:
        with self._lock:
            if self._pending >= self.limits.max_pending:
                raise LabError(f"server busy: {self._pending} runs in progress (the lab admits "
                               f"{self.limits.max_pending}); try again in a moment", status=429,
                               retry_after=RETRY_AFTER_RUN_S)
            self._pending += 1

    def release(self) -> None:
        with self._lock:
            self._pending -= 1

    def _call(self, fn, args, kw):
        if self.thread_safe:
            return fn(*args, **kw)
        with self._serial:
            out = fn(*args, **kw)
            self._learn_layer()
            return out

    def _learn_layer(self):
        if self.thread_safe is not None:
            return
        try:
            import numba

            layer = numba.threading_layer()
        except (ValueError, ImportError):  # no parallel region has run yet
            return
        self.thread_safe = layer in ("omp", "tbb")

    def submit(self, fn: Callable, *args, **kw):
        """Run ``fn`` on the pool (already admitted); a concurrent.futures.Future."""
        return self._pool.submit(self._call, fn, args, kw)

    async def run(self, fn: Callable, *args, **kw):
        """Admit, run ``fn(*args, **kw)`` on the pool and await its result."""
        self.admit()
        try:
            return await asyncio.wrap_future(self.submit(fn, *args, **kw))
        finally:
            self.release()

    def shutdown(self):
        self._pool.shutdown(wait=False, cancel_futures=True)


@dataclass
class Job:
    id: str
    kind: str
    state: str = "queued"
    progress: float = 0.0
    message: str = ""
    error: str | None = None
    key: str | None = None
    started: float = field(default_factory=time.monotonic)
    finished: float | None = None
    result: dict | None = None
    files: dict = field(default_factory=dict)   # name -> Path
    folder: Path | None = None
    proc: Any = None
    expected: list = field(default_factory=list)  # report: study names, for the progress

    def status(self, with_result: bool = True) -> dict:
        end = self.finished if self.finished is not None else time.monotonic()
        return {"id": self.id, "kind": self.kind, "state": self.state, "progress": round(self.progress, 4),
                "message": self.message, "error": self.error, "key": self.key,
                "elapsed_s": round(end - self.started, 3), "files": sorted(self.files),
                "result": self.result if with_result else None}


class Jobs:
    """The job table of one server."""

    def __init__(self, compute: Compute, limits: Limits):
        self.compute = compute
        self.limits = limits
        self._jobs: dict[str, Job] = {}
        self._lock = threading.RLock()
        self.root = Path(tempfile.mkdtemp(prefix="inslab-lab-"))

    # -- table ----------------------------------------------------------------------------
    def get(self, job_id: str) -> Job:
        job = self._jobs.get(job_id)
        if job is None:
            raise LabError(f"no job {job_id!r} (finished jobs are kept until {self.limits.max_jobs} newer ones)",
                           status=404)
        return job

    def _add(self, kind: str) -> Job:
        with self._lock:
            done = [j for j in self._jobs.values() if j.state in ("done", "failed", "cancelled")]
            while len(self._jobs) >= self.limits.max_jobs and done:
                old = done.pop(0)
                self._jobs.pop(old.id, None)
                if old.folder is not None:
                    shutil.rmtree(old.folder, ignore_errors=True)
            if len(self._jobs) >= self.limits.max_jobs:
                raise LabError(f"server busy: {len(self._jobs)} jobs in progress (the lab keeps "
                               f"{self.limits.max_jobs}); try again when one has finished", status=429,
                               retry_after=RETRY_AFTER_RUN_S)
            job = Job(secrets.token_hex(8), kind)
            self._jobs[job.id] = job
            return job

    # -- in-process jobs -------------------------------------------------------------------
    def start_compute(self, kind: str, fn: Callable, *args, **kw) -> Job:
        """A job running ``fn(*args, progress=..., **kw)`` on the compute pool."""
        self.compute.admit()
        try:
            job = self._add(kind)
        except LabError:
            self.compute.release()
            raise

        def progress(done, total):
            job.state = "running"
            job.progress = done / total if total else 1.0

        def work():
            job.state = "running"
            return fn(*args, progress=progress, **kw)

        fut = self.compute.submit(work)

        def finish(f):
            self.compute.release()
            job.finished = time.monotonic()
            exc = f.exception()
            if exc is None:
                job.result, job.state, job.progress = f.result(), "done", 1.0
            elif isinstance(exc, LabError):
                job.state, job.error, job.key = "failed", exc.message, exc.key
            elif isinstance(exc, NumericalError):
                job.state, job.error = "failed", str(exc)
            else:
                job.state, job.error = "failed", f"internal error: {type(exc).__name__}: {exc}"

        fut.add_done_callback(finish)
        return job

    # -- child-process jobs (study, report) -------------------------------------------------
    def start_process(self, kind: str, params: dict, expected: list | None = None) -> Job:
        with self._lock:  # check and add at once: two requests cannot both start a process
            busy = [j for j in self._jobs.values() if j.folder is not None and j.state in ("queued", "running")]
            if busy:
                raise LabError(f"a {busy[0].kind} job is already running (one at a time); wait for it to finish",
                               status=429, retry_after=RETRY_AFTER_PROCESS_S)
            job = self._add(kind)
            job.folder = self.root / job.id
        job.folder.mkdir()
        job.expected = list(expected or [])
        (job.folder / "params.json").write_text(json.dumps(params), encoding="utf-8")
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[2])  # the folder holding the inslab package
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        env.setdefault("MPLBACKEND", "Agg")
        log = open(job.folder / "worker.log", "wb")
        job.proc = subprocess.Popen([sys.executable, "-m", "inslab.lab.worker", str(job.folder)],
                                    stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
        log.close()
        job.state = "running"
        threading.Thread(target=self._watch, args=(job,), daemon=True, name=f"inslab-job-{job.id}").start()
        return job

    def _watch(self, job: Job):
        deadline = time.monotonic() + self.limits.job_timeout_s
        while True:
            try:
                rc = job.proc.wait(timeout=0.5)
                break
            except subprocess.TimeoutExpired:
                if job.expected:
                    done = sum((job.folder / n / f"{n}.json").exists() for n in job.expected)
                    job.progress = 0.95 * done / len(job.expected)
                    job.message = f"{done} of {len(job.expected)} studies done"
                if job.state == "cancelled" or time.monotonic() > deadline:
                    job.proc.kill()
                    job.proc.wait()
                    rc = None
                    break
        job.finished = time.monotonic()
        if job.state == "cancelled":
            if job.id not in self._jobs:  # deleted: its files go with it
                shutil.rmtree(job.folder, ignore_errors=True)
            return
        if rc is None:
            job.state, job.error = "failed", f"stopped after {self.limits.job_timeout_s:g} s (the lab's bound)"
            return
        out = job.folder / "result.json"
        if rc == 0 and out.exists():
            doc = json.loads(out.read_text(encoding="utf-8"))
            job.files = {name: job.folder / rel for name, rel in doc.pop("files", {}).items()}
            job.result, job.state, job.progress = doc, "done", 1.0
        else:
            err = job.folder / "error.txt"
            job.state = "failed"
            job.error = err.read_text(encoding="utf-8").strip() if err.exists() else f"worker exited with code {rc}"

    def cancel(self, job_id: str) -> Job:
        """Stop a study or report job (its process is killed by its watcher)."""
        job = self.get(job_id)
        if job.state in ("queued", "running") and job.proc is not None:
            job.state = "cancelled"
        return job

    def delete(self, job_id: str) -> Job:
        """``DELETE /api/jobs/{id}``: stop the job if it runs (a study or report process; a run
        of the compute pool finishes and its result is dropped) and remove it from the table
        with its files: afterwards the job is 404. Returns the job as it was removed."""
        with self._lock:
            job = self.get(job_id)
            self.cancel(job_id)
            self._jobs.pop(job_id, None)
        if job.state in ("queued", "running") and job.proc is None:
            job.state = "cancelled"
        if job.folder is not None and job.proc is None:
            shutil.rmtree(job.folder, ignore_errors=True)
        return job

    def file(self, job_id: str, name: str) -> Path:
        job = self.get(job_id)
        path = job.files.get(name)
        if path is None:
            raise LabError(f"job {job_id} has no file {name!r}; it has: {', '.join(sorted(job.files)) or 'none'}",
                           status=404)
        return path

    def shutdown(self):
        for job in list(self._jobs.values()):
            if job.proc is not None and job.proc.poll() is None:
                job.proc.kill()
                job.proc.wait()
        shutil.rmtree(self.root, ignore_errors=True)
