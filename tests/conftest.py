"""Shared fixtures."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.helpers import SHARED_MIDI

TESTS = Path(__file__).resolve().parent
# `make test`'s xdist workers are handed whole files in collection order: the longest go first, so that
# neither worker is left with one of them at the end while the other has nothing (BENCHMARKS.md, "Test suite").
LONGEST_FIRST = (
    "experiments/test_grid.py",
    "planner/test_planner.py",
    "experiments/test_ray.py",
    "test_bench_scripts.py",
    "test_fault_tolerance.py",
    "test_train.py",
    "native/test_run_backends.py",
    "test_view.py",
    "planner/test_repair.py",
    "test_architecture.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.relative_to(TESTS).as_posix(), len(rank)))  # stable


@pytest.fixture
def shared_midi() -> Path:
    """The real MIDI files in ../shared/midi; skips when they are absent."""
    if not SHARED_MIDI.is_dir() or not list(SHARED_MIDI.glob("*.mid")):
        pytest.skip("../shared/midi is not present")
    return SHARED_MIDI


class PlannerCaches:
    """Planner caches for tests: no tables in them, the default robot and kit's poses already solved."""

    def __init__(self, root: Path, poses_file: Path, monkeypatch: pytest.MonkeyPatch):
        self.root, self.poses_file, self.monkeypatch = root, poses_file, monkeypatch

    def fresh(self, name: str = "cache") -> Path:
        """A new cache directory under the test's tmp dir, made the one ``$ROBOT_DRUMMER_CACHE`` names."""
        cache = self.root / name
        (cache / "planner").mkdir(parents=True)
        shutil.copyfile(self.poses_file, cache / "planner" / self.poses_file.name)
        self.monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(cache))
        return cache


@pytest.fixture(scope="session")
def solved_poses_file() -> Path:
    """The default robot and kit's planner poses, solved once per test process (in the user's cache)."""
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.cache import poses_path
    from robot_drummer.planner.poses import build_poses

    cfg = TaskOptions().planner_cfg()
    build_poses(cfg)
    return poses_path(cfg)


@pytest.fixture
def planner_caches(tmp_path, monkeypatch, solved_poses_file) -> PlannerCaches:
    """Empty planner table caches (so set-ups run) that do not solve the poses again each time."""
    return PlannerCaches(tmp_path, solved_poses_file, monkeypatch)
