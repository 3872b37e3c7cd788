"""The set-up's forked workers."""

import gc
import os
from pathlib import Path

from robot_drummer.planner.variants import run_jobs


class _Cycle:
    """Unreachable as soon as it is made (it refers to itself): garbage for the next collection.
    Collecting it writes the collecting process's id to ``path``."""

    def __init__(self, path: Path):
        self.path, self.me = path, self

    def __del__(self):
        self.path.write_text(str(os.getpid()))


class _CollectGarbage:
    """A set-up job that runs the garbage collector, then says where it ran."""

    def __call__(self, progress) -> int:
        gc.collect()
        return os.getpid()


def test_forked_workers_leave_the_parents_garbage_alone(tmp_path):
    """Destroying the parent's uncollected garbage in a worker is what hung a set-up: a cycle that owned an
    ONNX Runtime session, whose thread pool's locks the fork had copied mid-use. The workers never collect it;
    the parent still does."""
    marker = tmp_path / "collected-by"
    enabled = gc.isenabled()
    gc.disable()  # the parent must not collect the cycle before the fork
    try:
        _Cycle(marker)
        pids = run_jobs([_CollectGarbage(), _CollectGarbage()], 2, lambda k: None)
    finally:
        if enabled:
            gc.enable()
    assert os.getpid() not in pids  # the jobs ran in forked workers
    assert not marker.exists(), f"collected in worker {marker.read_text()}"
    gc.collect()
    assert marker.read_text() == str(os.getpid())
