"""The run figures drawn in a second process, started when ``inslab run`` starts.

Importing matplotlib and drawing the three error figures of a run take about half of a cached
``inslab run`` of the default scenario (docs/performance.md, "Start-up"). None of it needs the
simulation until the results exist, so the command forks a child at its start: the child
imports matplotlib (and :mod:`inslab.plot`) while the parent loads the scenario, imports the
kernels and runs; then the parent sends the columns the figures draw and the child draws and
writes them, while the parent writes the CSV and JSON files. On a machine with two cores the
two halves overlap; the figures are the same files as drawn in the parent
(``tests/test_plot_worker.py``).

The contract, so that a failure here never costs a result:

- anything that goes wrong in the child (it died, it could not import matplotlib, drawing
  raised, it did not answer within :data:`ANSWER_TIMEOUT_S`) makes the parent draw the figures
  itself, as if there were no child: an error of the drawing then surfaces there, with the
  command's usual message;
- the child writes only the files it is asked for, each atomically (:func:`inslab.io.save_figure`),
  and is stopped and reaped before the command's staged output folder is moved into place or
  removed (:meth:`PlotWorker.close`), so an interrupted or failed run leaves nothing of it;
- the child never returns into the caller's code: it ends with :func:`os._exit`, and it ends
  when the parent's end of the pipe closes (the parent died).

Used only where :func:`os.fork` exists and more than one CPU is available, and not when
``INSLAB_PLOT_PROCESS=off``; the command line starts it only in its own process
(:func:`inslab.cli.main`), where nothing but the command line's modules is imported yet (no
threads to fork from).
"""
from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import sys
import time

#: the longest the parent waits for the child to be ready and to finish drawing [s]; past it,
#: the parent draws the figures itself
ANSWER_TIMEOUT_S = 120.0
#: environment variable that disables the worker ("off", "0", "no", "false")
ENV = "INSLAB_PLOT_PROCESS"

_HEADER = struct.Struct("<Q")


def enabled() -> bool:
    """Whether a worker may be started here: :func:`os.fork`, two CPUs or more, not disabled."""
    if os.environ.get(ENV, "").strip().lower() in ("off", "0", "no", "false"):
        return False
    try:
        n_cpu = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n_cpu = os.cpu_count() or 1
    return hasattr(os, "fork") and n_cpu > 1


def _write_msg(fd: int, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view):]


def _read_exact(fd: int, n: int) -> bytes:
    chunks, got = [], 0
    while got < n:
        b = os.read(fd, n - got)
        if not b:
            raise EOFError("the other end closed the pipe")
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def _read_msg(fd: int):
    (n,) = _HEADER.unpack(_read_exact(fd, _HEADER.size))
    return pickle.loads(_read_exact(fd, n))


def _child(req_r: int, ans_w: int) -> None:
    """The child's whole life: import, say ready, draw one request, answer, exit."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C ends it at once, without a traceback
        try:
            import matplotlib.backends.backend_agg  # noqa: F401  (what savefig will use)
            import matplotlib.figure  # noqa: F401

            from inslab import plot
            status = ("ready", None)
        except BaseException as exc:  # cannot draw here: the parent will
            plot, status = None, ("failed", f"{type(exc).__name__}: {exc}")
        _write_msg(ans_w, status)
        if plot is None:
            return
        req = _read_msg(req_r)
        if req is None:
            return
        t_s, columns, title, outdir = req
        plot.plot_error_columns(t_s, columns, title, outdir)
        _write_msg(ans_w, ("done", None))
    except EOFError:  # the parent went away or closed the worker unused
        code = 0
    except BaseException as exc:  # any failure: the parent draws instead
        code = 1
        try:
            _write_msg(ans_w, ("failed", f"{type(exc).__name__}: {exc}"))
        except BaseException:
            pass
    finally:
        os._exit(code)


class PlotWorker:
    """A forked child that draws a run's error figures (module docstring).

    ``PlotWorker.start()`` returns a worker or None (not :func:`enabled`, or the fork failed);
    :meth:`submit` hands it the figures, :meth:`wait` waits for them (:meth:`draw`: both);
    :meth:`close` stops it. Also a context manager
    (close on exit).
    """

    def __init__(self, pid: int, req_w: int, ans_r: int):
        self.pid = pid
        self._req_w = req_w
        self._ans_r = ans_r
        self._closed = False
        self._deadline = 0.0
        self._outdir: str | None = None
        #: why the last :meth:`draw` fell back to the parent (None when the child drew)
        self.fallback_reason: str | None = None

    @classmethod
    def start(cls):
        """Fork the child; None where a worker is not :func:`enabled` or cannot be started."""
        if not enabled():
            return None
        try:
            req_r, req_w = os.pipe()
            ans_r, ans_w = os.pipe()
        except OSError:
            return None
        for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
            try:
                stream.flush()
            except Exception:
                pass
        try:
            pid = os.fork()
        except OSError:
            for fd in (req_r, req_w, ans_r, ans_w):
                os.close(fd)
            return None
        if pid == 0:  # the child
            os.close(req_w)
            os.close(ans_r)
            _child(req_r, ans_w)  # never returns
        os.close(req_r)
        os.close(ans_w)
        return cls(pid, req_w, ans_r)

    def _answer(self, deadline: float):
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no answer within {ANSWER_TIMEOUT_S:g} s")
            ready, _, _ = select.select([self._ans_r], [], [], left)
            if ready:
                return _read_msg(self._ans_r)

    def submit(self, t_s, columns, title: str, outdir) -> bool:
        """Hand the child :func:`inslab.plot.plot_error_columns` of these arguments (only
        :data:`inslab.plot.PANEL_COLUMNS` of ``columns`` are sent) once it is ready; True when
        it took them (then :meth:`wait`), False when it cannot draw them (:attr:`fallback_reason`;
        the worker is closed and the caller draws them itself)."""
        import numpy as np

        from inslab.plot import PANEL_COLUMNS

        if self._closed:
            self.fallback_reason = "the worker is closed"
            return False
        self._deadline = time.monotonic() + ANSWER_TIMEOUT_S
        try:
            status, why = self._answer(self._deadline)
            if status != "ready":
                raise RuntimeError(why)
            req = (np.asarray(t_s), {c: np.asarray(columns[c]) for c in PANEL_COLUMNS}, title, str(outdir))
            self._outdir = str(outdir)
            _write_msg(self._req_w, req)
        except Exception as exc:  # EOFError, OSError (a broken pipe), TimeoutError, RuntimeError
            return self._give_up(exc)
        return True

    def wait(self) -> bool:
        """Wait for the figures handed over by :meth:`submit`; True when the child wrote them,
        False when it did not (:attr:`fallback_reason`: the caller draws them itself). The
        worker is closed either way."""
        if self._closed:
            self.fallback_reason = "the worker is closed"
            return False
        try:
            status, why = self._answer(self._deadline)
            if status != "done":
                raise RuntimeError(why)
        except Exception as exc:
            return self._give_up(exc)
        self.fallback_reason = None
        self.close()
        return True

    def draw(self, t_s, columns, title: str, outdir) -> bool:
        """:meth:`submit` and :meth:`wait` in one call."""
        return self.submit(t_s, columns, title, outdir) and self.wait()

    def _give_up(self, exc) -> bool:
        self.fallback_reason = f"{type(exc).__name__}: {exc}"
        self.close()
        if self._outdir is not None:  # a child stopped while writing leaves only temporary files
            import glob

            for tmp in glob.glob(os.path.join(glob.escape(self._outdir), ".*.tmp")):
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
        return False

    def close(self) -> None:
        """Stop the child (at once, if it is still drawing) and reap it; idempotent."""
        if self._closed:
            return
        self._closed = True
        for fd in (self._req_w, self._ans_r):
            try:
                os.close(fd)
            except OSError:
                pass
        # the child exits by itself when it has answered or when its pipe closes; one that is
        # still drawing (an error or an interrupt in the parent) is killed: its output folder
        # is about to be removed
        try:
            pid, _ = os.waitpid(self.pid, os.WNOHANG)
            if pid == 0:
                os.kill(self.pid, signal.SIGKILL)
                os.waitpid(self.pid, 0)
        except (ChildProcessError, ProcessLookupError, OSError):
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
