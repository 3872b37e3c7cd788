"""Shared fixtures."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

# The offscreen GL backend robot_drummer's own import chooses (headless EGL), set before any test module
# imports MuJoCo itself: MuJoCo reads MUJOCO_GL once, at its first import in the process.
if sys.platform.startswith("linux"):
    os.environ.setdefault("MUJOCO_GL", "egl")

from tests.helpers import SHARED_MIDI

if int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")) > 1:
    # Several test processes share the cores: one torch (OpenMP) thread each, in this process and the
    # commands it starts, so that idle OpenMP threads do not spin on the cores the other workers simulate on.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)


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
