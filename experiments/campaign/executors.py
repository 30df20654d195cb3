"""Execution engines for campaigns: a crash-tolerant local process pool and Dask.

Both engines take a trial-function path (see :mod:`ncgrasp.experiments.campaign.rows`)
and a list of :class:`~ncgrasp.experiments.campaign.specs.TrialSpec`, and yield one
results-log row per trial *as it finishes* (completion order).  Neither ever
raises for a bad trial:

* an exception in the trial, or an output breaking the contract → ``error``
  row (kind ``exception`` / ``invalid_output``) with the traceback;
* the worker process dying (segfault, ``os._exit``, OOM kill) → ``error`` row
  (kind ``crash``) naming the exit signal/status, with the tail of the
  worker's stderr (``faulthandler`` traceback); the worker is respawned and
  the other trials go on;
* a trial exceeding the per-trial wall-time limit → its worker is killed
  (SIGKILL), ``error`` row (kind ``timeout``), worker respawned.

Local engine: ``workers`` long-lived child processes
(``python -m ncgrasp.experiments.campaign.worker``, fresh interpreters — no fork
after Drake threads exist), each fed one trial at a time over its own pipe.
A child keeps its module-level caches (Drake diagrams, grasp databases)
across trials.  ``concurrent.futures.ProcessPoolExecutor`` is deliberately
not used: one dead worker there breaks the whole pool.

Dask engine: every trial is a task (:func:`dask_run_trial`) submitted to a
``distributed.Client``; inside the Dask worker each worker *thread* owns one
child process of the same kind, so crash isolation, the time limit and the
diagram cache work identically on a cluster.
"""
from __future__ import annotations

import collections
import json
import os
import select
import selectors
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from ncgrasp.experiments.campaign.rows import error_row
from ncgrasp.experiments.campaign.specs import TrialSpec
from ncgrasp.models.fileio import open_append

#: Default per-trial wall-time limit (s).  Generous: the first trial of a
#: worker also imports Drake and builds the station's diagram.
DEFAULT_TIMEOUT_S = 900.0

_STDERR_TAIL_BYTES = 4000

#: Thread-count variables set to 1 in workers unless the user set them.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _child_env() -> dict[str, str]:
    """The parent's environment with its import path, so children import the
    same packages (including test modules that define trial functions)."""
    env = dict(os.environ)
    paths = [os.path.abspath(p) if p else os.getcwd() for p in sys.path]
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(paths))
    env.setdefault("PYTHONFAULTHANDLER", "1")
    # One compute thread per worker process: the pool provides the
    # parallelism; nested BLAS/OpenMP threads would oversubscribe the cores.
    for var in _THREAD_VARS:
        env.setdefault(var, "1")
    return env


def describe_exit(returncode: int | None) -> str:
    """``"killed by signal SIGSEGV"`` / ``"exited with status 3"``."""
    if returncode is None:
        return "still running"
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"killed by signal {name}"
    return f"exited with status {returncode}"


class ChildWorker:
    """One child process running trials, fed over a pipe.

    Parameters
    ----------
    trial_fn : str
        ``"module:function"`` path of the trial function.
    log_path : Path or None
        Where the child's stderr goes (appended); ``None``: an anonymous
        temporary file.  Its tail goes into ``crash`` rows.
    slot : int
        The pool slot this worker fills (a respawned worker keeps the slot).
    """

    def __init__(self, trial_fn: str, log_path: Path | None = None, slot: int = 0):
        self.trial_fn = trial_fn
        self.slot = slot
        self._log = open_append(log_path, read=True) if log_path is not None else tempfile.TemporaryFile()
        self._log.seek(0, os.SEEK_END)
        self._log_start = self._log.tell()
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "ncgrasp.experiments.campaign.worker", trial_fn],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log,
            env=_child_env(), bufsize=0, close_fds=True)
        self._buf = b""
        self.spec: TrialSpec | None = None
        self.started_at = 0.0

    @property
    def fd(self) -> int:
        return self.proc.stdout.fileno()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def send(self, spec: TrialSpec, record: str | None = None) -> None:
        """Hand one trial to the child (raises ``BrokenPipeError`` if it died);
        with *record*, the child writes the trial's replay to that path."""
        self.spec = spec
        self.started_at = time.monotonic()
        self._buf = b""
        msg = spec.to_dict() if record is None else {**spec.to_dict(), "record": str(record)}
        self.proc.stdin.write((json.dumps(msg) + "\n").encode("utf-8"))
        self.proc.stdin.flush()

    def read_available(self) -> tuple[str, dict[str, Any] | None]:
        """Read what the child wrote; call when its fd is readable.

        Returns
        -------
        ("row", row) when a complete row arrived, ("pending", None) when only
        part of it did, ("eof", None) when the child closed its stdout (died).
        """
        data = os.read(self.fd, 1 << 16)
        if not data:
            return "eof", None
        self._buf += data
        if b"\n" not in self._buf:
            return "pending", None
        line, _, rest = self._buf.partition(b"\n")
        self._buf = rest
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            return "eof", None
        if self.spec is None or row.get("trial_id") != self.spec.trial_id:
            return "eof", None
        return "row", row

    def stderr_tail(self) -> str:
        self._log.flush()
        end = self._log.seek(0, os.SEEK_END)
        start = max(self._log_start, end - _STDERR_TAIL_BYTES)
        self._log.seek(start)
        return self._log.read(end - start).decode("utf-8", "replace")

    def crash_row(self) -> dict[str, Any]:
        """The ``crash`` row of the current trial (after the child died)."""
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.kill()
        assert self.spec is not None
        row = error_row(self.spec, "crash",
                        f"worker process {self.proc.pid} {describe_exit(self.proc.returncode)}",
                        detail=self.stderr_tail(),
                        wall_time_s=time.monotonic() - self.started_at)
        row["worker_pid"] = self.proc.pid
        return row

    def timeout_row(self, limit_s: float) -> dict[str, Any]:
        """Kill the child and return the ``timeout`` row of its trial."""
        self.kill()
        assert self.spec is not None
        row = error_row(self.spec, "timeout",
                        f"trial exceeded the wall-time limit of {limit_s:g} s; worker killed",
                        detail=self.stderr_tail(), wall_time_s=time.monotonic() - self.started_at)
        row["worker_pid"] = self.proc.pid
        return row

    def run_one(self, spec: TrialSpec, timeout_s: float | None,
                record: str | None = None) -> dict[str, Any]:
        """Run one trial synchronously (used inside Dask tasks)."""
        try:
            self.send(spec, record)
        except BrokenPipeError:
            return self.crash_row()
        while True:
            remaining = None
            if timeout_s is not None:
                remaining = timeout_s - (time.monotonic() - self.started_at)
                if remaining <= 0:
                    return self.timeout_row(timeout_s)
            ready, _, _ = select.select([self.fd], [], [], remaining)
            if not ready:
                continue
            status, row = self.read_available()
            if status == "row":
                return row
            if status == "eof":
                return self.crash_row()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()

    def close(self, grace_s: float = 2.0) -> None:
        """Ask the child to exit (EOF on stdin), kill it if it does not."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            self.kill()
        self.proc.stdout.close()
        self._log.close()


class LocalExecutor:
    """A pool of :class:`ChildWorker` processes on this machine.

    Parameters
    ----------
    trial_fn : str
        ``"module:function"`` path of the trial function.
    workers : int
        Number of child processes (``>= 1``).
    timeout_s : float or None
        Per-trial wall-time limit in seconds (``None``: no limit).
    log_dir : Path or None
        If given, worker ``i``'s stderr is appended to ``log_dir/worker-i.log``.
    """

    def __init__(self, trial_fn: str, workers: int, timeout_s: float | None = DEFAULT_TIMEOUT_S,
                 log_dir: Path | None = None):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if timeout_s is not None and timeout_s <= 0:
            raise ValueError(f"timeout must be > 0 s, got {timeout_s}")
        self.trial_fn = trial_fn
        self.workers = int(workers)
        self.timeout_s = timeout_s
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.respawns = 0

    def _spawn(self, slot: int) -> ChildWorker:
        log = self.log_dir / f"worker-{slot}.log" if self.log_dir is not None else None
        return ChildWorker(self.trial_fn, log, slot)

    def _respawn(self, w: ChildWorker) -> ChildWorker:
        w.close(grace_s=0.1)
        self.respawns += 1
        return self._spawn(w.slot)

    def close(self) -> None:
        """Nothing to release: :meth:`run` stops its workers when it ends."""

    def run(self, specs: Iterable[TrialSpec],
            record_for: Callable[[TrialSpec], str | None] | None = None) -> Iterator[dict[str, Any]]:
        """Run *specs*; yield one row per trial in completion order.

        *record_for(spec)*, asked when a trial is handed to a worker, gives the
        path of its replay or None (no recording).
        """
        pending = collections.deque(specs)
        if not pending:
            return
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        sel = selectors.DefaultSelector()
        idle = [self._spawn(i) for i in range(min(self.workers, len(pending)))]
        busy: dict[int, ChildWorker] = {}
        try:
            while pending or busy:
                while pending and idle:
                    w = idle.pop()
                    spec = pending.popleft()
                    try:
                        w.send(spec, record_for(spec) if record_for is not None else None)
                    except BrokenPipeError:  # died while idle: report, replace
                        row = w.crash_row()
                        idle.append(self._respawn(w))
                        yield row
                        continue
                    busy[w.fd] = w
                    sel.register(w.fd, selectors.EVENT_READ, w)
                timeout = None
                if self.timeout_s is not None and busy:
                    now = time.monotonic()
                    timeout = max(0.0, min(w.started_at + self.timeout_s - now
                                           for w in busy.values()))
                finished: list[tuple[ChildWorker, dict[str, Any], bool]] = []
                for key, _ in sel.select(timeout):
                    w = key.data
                    status, row = w.read_available()
                    if status == "row":
                        finished.append((w, row, False))
                    elif status == "eof":
                        finished.append((w, w.crash_row(), True))
                if self.timeout_s is not None:
                    now = time.monotonic()
                    done = {id(w) for w, _, _ in finished}
                    for w in list(busy.values()):
                        if id(w) not in done and now - w.started_at > self.timeout_s:
                            finished.append((w, w.timeout_row(self.timeout_s), True))
                for w, row, dead in finished:
                    sel.unregister(w.fd)
                    del busy[w.fd]
                    idle.append(self._respawn(w) if dead else w)
                for _, row, _ in finished:
                    yield row
        finally:
            for w in list(busy.values()) + idle:
                w.close(grace_s=0.5 if w in idle else 0.0)
            sel.close()


# ----------------------------------------------------------------- Dask engine

_thread_state = threading.local()


def dask_run_trial(trial_fn: str, spec: dict[str, Any], timeout_s: float | None,
                   record: str | None = None) -> dict[str, Any]:
    """Dask task: run one trial in this worker thread's child process.

    The child is created on first use and reused by later tasks of the same
    thread (same diagram cache as the local engine); it is replaced after a
    crash or timeout.  Never raises for a bad trial.
    """
    child: ChildWorker | None = getattr(_thread_state, "child", None)
    if child is not None and (child.trial_fn != trial_fn or not child.alive()):
        child.close(grace_s=0.1)
        child = None
    if child is None:
        child = ChildWorker(trial_fn)
        _thread_state.child = child
    row = child.run_one(TrialSpec.from_dict(spec), timeout_s, record)
    if not child.alive():
        child.close(grace_s=0.0)
        _thread_state.child = None
    return row


class DaskExecutor:
    """Trials as tasks on a Dask distributed cluster.

    Parameters
    ----------
    trial_fn : str
        ``"module:function"`` path, importable on the workers.
    scheduler : str or distributed.Client
        Scheduler address (``"tcp://host:8786"``) or an existing client.
    timeout_s : float or None
        Per-trial wall-time limit, enforced inside the task.
    connect_timeout_s : float
        How long to wait for the scheduler.

    Raises
    ------
    OSError
        If the scheduler cannot be reached within *connect_timeout_s*.
    """

    def __init__(self, trial_fn: str, scheduler: Any, timeout_s: float | None = DEFAULT_TIMEOUT_S,
                 connect_timeout_s: float = 10.0):
        from distributed import Client  # optional dependency (the cluster extra): only --executor dask

        self.trial_fn = trial_fn
        self.timeout_s = timeout_s
        if isinstance(scheduler, str):
            try:
                self.client = Client(scheduler, timeout=connect_timeout_s)
            except (OSError, TimeoutError) as exc:
                raise OSError(f"cannot reach Dask scheduler {scheduler!r}: {exc}") from exc
            self._own_client = True
        else:
            self.client = scheduler
            self._own_client = False

    def run(self, specs: Iterable[TrialSpec],
            record_for: Callable[[TrialSpec], str | None] | None = None) -> Iterator[dict[str, Any]]:
        """Submit every trial; yield rows in completion order.

        *record_for(spec)* is asked at submission (replays are written by the
        Dask workers: the path must be on a filesystem they share with this
        process).
        """
        from distributed import as_completed  # optional dependency (the cluster extra): only --executor dask

        specs = list(specs)
        futures = {}
        for spec in specs:
            record = record_for(spec) if record_for is not None else None
            fut = self.client.submit(dask_run_trial, self.trial_fn, spec.to_dict(), self.timeout_s, record,
                                     pure=False, key=f"ncgrasp-trial-{spec.trial_id.replace('/', '-')}-"
                                                     f"{os.getpid()}-{time.time_ns()}")
            futures[fut] = spec
        try:
            for fut in as_completed(list(futures)):
                spec = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:  # noqa: BLE001 - KilledWorker, lost worker, ...
                    row = error_row(spec, "lost", f"dask task failed: {type(exc).__name__}: {exc}")
                yield row
        finally:
            for fut in futures:
                if not fut.done():
                    fut.cancel()

    def close(self) -> None:
        if self._own_client:
            self.client.close()
