"""The planner's two disk caches: solved poses per robot/kit/physics, and plan tables per song.

Both live under ``$ROBOT_DRUMMER_CACHE/planner`` (default ``~/.cache/robot_drummer/planner``), are
written atomically (temp file + rename) and are keyed by everything their contents depend on: the
configuration (:class:`~robot_drummer.planner.params.PlannerParams` included), the MuJoCo version
and a digest of the code. A damaged or stale file is computed again; a read-only cache only costs time.
No state is kept in memory between calls.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.sim.cache import cache_root

# Bump when the poses or leads of a configuration would come out differently for reasons the
# source digest cannot see (e.g. a changed mesh): cached set-ups of older versions are ignored.
PLANNER_VERSION = 5


def cache_dir() -> Path:
    """Where planner set-ups are cached: ``planner/`` in :func:`~robot_drummer.sim.cache.cache_root`."""
    return cache_root() / "planner"


def digest_files() -> list[Path]:
    """The source files a planner table depends on: planner/, sim/, and the modules outside them that
    they import (hit detection and a hit's velocity, the kit and scene settings, the F1 that picks
    variants, the chain, the error class their checks raise, the scene cache's file writes)."""
    root = Path(__file__).resolve().parents[1]
    outside = ("atomic.py", "errors.py", "functional/hits.py", "functional/velocity.py", "metrics.py", "scene_cfg.py")
    outside += ("music/chain.py", "music/kit.py", "music/feet.py")
    return sorted([*(root / "planner").glob("*.py"), *(root / "sim").glob("*.py"), *(root / f for f in outside)])


def source_digest() -> str:
    """Digest of :func:`digest_files`: a table cached by other code is never reused, without anyone
    having to remember to bump a version."""
    h = hashlib.sha256()
    for f in digest_files():
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def poses_path(cfg: PlannerCfg) -> Path:
    """The poses cache file of a configuration: robot, kit, physics, pose parameters, MuJoCo version."""
    import mujoco

    key = f"{cfg.model_key()}|planner {PLANNER_VERSION}|mujoco {mujoco.__version__}"
    return cache_dir() / f"poses-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"


def table_path(chain: ContactChain, cfg: PlannerCfg, window: tuple[int, int], digest: str | None = None) -> Path:
    """The plan-table cache file of a chain, configuration (all planner parameters) and window."""
    h = hashlib.sha256()
    for a in (chain.steps, chain.drums, chain.velocities, chain.sticks, chain.onset_times):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr((chain.fps, chain.num_steps, *window)).encode())
    h.update(cfg.params.digest().encode())
    h.update(poses_path(cfg).name.encode())  # robot, kit, physics, pose parameters, MuJoCo version
    h.update((digest or source_digest()).encode())
    return cache_dir() / f"table-{h.hexdigest()[:24]}.npz"


def save_npz(path: Path, arrays: dict[str, Any]) -> None:
    """Atomic write of a cache file (temp file + rename); a read-only cache only costs time later."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
    except OSError:
        pass


def load_npz(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of a cache file, or None if it is missing or damaged."""
    if not path.is_file():
        return None
    try:
        with np.load(path) as f:
            return {k: f[k] for k in f.files}
    except (OSError, KeyError, ValueError, EOFError):
        return None


def dataclass_arrays(obj: Any) -> dict[str, np.ndarray]:
    """A dataclass of arrays as the dict :func:`save_npz` writes."""
    return {f.name: np.asarray(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
