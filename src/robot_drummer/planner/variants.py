"""Running the set-up's independent simulations side by side: forked workers, one progress bar.

The closed-loop variants (each distinct stick assignment × each waist feedback) and the open-loop
replay are independent deterministic simulations, so they run in forked worker processes where the
machine has the cores: a forked worker starts at once and shares the compiled scene (a spawned one
would import the stack again). The result is the same in any order and with any worker count.
Workers report their progress in batches through the result queue; the parent draws one bar with
the total of every job's steps, so it can show an ETA.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import os
import queue
from collections.abc import Callable, Sequence
from typing import Any

from robot_drummer.errors import UsageError

# At most this many processes compute the set-up's simulations side by side (default: the cores this
# process may run on); 1: one after the other, in this process (e.g. a cluster task given one CPU).
WORKERS_ENV = "ROBOT_DRUMMER_PLANNER_WORKERS"
PROGRESS_BATCH = 50  # steps a worker counts before it reports them (a queue message costs ~20 µs)

Job = Callable[[Callable[[int], None]], Any]  # a job, called with its progress callback


class WorkersError(UsageError):
    """A bad worker count: ``workers`` (the set-up's parameter) or ``ROBOT_DRUMMER_PLANNER_WORKERS``
    (no field: the message names the variable)."""


def planner_workers(requested: int | None = None) -> int:
    """Processes the set-up may use: ``requested`` (or the cores this process may run on), capped by
    ``ROBOT_DRUMMER_PLANNER_WORKERS``. Raises :class:`WorkersError` on a bad setting (the CLI checks
    it up front, so a cached table does not hide it until the next song that needs a set-up)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if requested is not None:
        if requested < 1:
            raise WorkersError(f"must be a positive integer, got {requested}", setting="workers")
        cores = requested
    limit = os.environ.get(WORKERS_ENV, "").strip()
    if not limit:
        return cores
    if not limit.isdigit() or int(limit) < 1:
        raise WorkersError(f"{WORKERS_ENV} must be a positive integer, got {limit!r}")
    return min(cores, int(limit))


class _Batched:
    """A progress callback that sends its counts through a queue in batches."""

    def __init__(self, q: Any):
        self.q, self.pending = q, 0

    def __call__(self, k: int) -> None:
        self.pending += k
        if self.pending >= PROGRESS_BATCH:
            self.flush()

    def flush(self) -> None:
        if self.pending:
            self.q.put(("steps", self.pending))
            self.pending = 0


def run_jobs(jobs: Sequence[Job], workers: int, progress: Callable[[int], None]) -> list[Any]:
    """Every job's result, in order: in this process with one worker (or one job), else forked."""
    workers = min(workers, len(jobs))
    if workers < 2 or "fork" not in mp.get_all_start_methods():
        return [job(progress) for job in jobs]
    ctx = mp.get_context("fork")
    todo, done = ctx.Queue(), ctx.Queue()
    for i in range(len(jobs)):
        todo.put(i)
    for _ in range(workers):
        todo.put(None)

    def work() -> None:  # runs in a forked child: jobs and their scene are inherited, not pickled
        sink = _Batched(done)
        while (i := todo.get()) is not None:
            try:
                result = jobs[i](sink)
            except BaseException as exc:  # reported to the parent, which raises it
                sink.flush()
                done.put(("error", i, f"{type(exc).__name__}: {exc}"))
                return
            sink.flush()
            done.put(("result", i, result))

    procs = [ctx.Process(target=work, daemon=True) for _ in range(workers)]
    # The children never collect what the parent's garbage collector tracks: a cycle awaiting
    # collection may own a library's thread pool (an ONNX Runtime session, say) whose locks the fork
    # copied mid-use, and destroying it in a child waits for them forever (seen: a hung set-up).
    gc.freeze()
    try:
        for p in procs:
            p.start()
    finally:
        gc.unfreeze()
    try:
        return _collect(done, procs, len(jobs), progress)
    finally:
        for p in procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()


def _collect(done: Any, procs: list, n: int, progress: Callable[[int], None]) -> list[Any]:
    results: dict[int, Any] = {}
    while len(results) < n:
        try:
            msg = done.get(timeout=1.0)
        except queue.Empty:
            if any(p.exitcode not in (None, 0) for p in procs):
                raise RuntimeError("a planner worker process died") from None
            continue
        if msg[0] == "steps":
            progress(msg[1])
        elif msg[0] == "error":
            raise RuntimeError(f"planner set-up job {msg[1]} failed: {msg[2]}")
        else:
            results[msg[1]] = msg[2]
    return [results[i] for i in range(n)]
