"""The scene's disk cache: compiled scenes and the drummer's rest pose, so that a process that finds
them there (the native backend, the planner's workers) simulates without loading mjlab.

Entries live under ``$ROBOT_DRUMMER_CACHE/scene`` (default ``~/.cache/robot_drummer/scene``), are
written atomically and are keyed by everything they depend on: the configuration, the MuJoCo and
mjlab versions, and a digest of the code that builds them (``sim/``, ``scene_cfg.py``, ``music/kit.py``
and the module of a spec edit). A damaged file is built again; a read-only or full cache only costs time.
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import json
import os
from collections.abc import Callable
from dataclasses import asdict, is_dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from robot_drummer.atomic import write_bytes, write_json

# Bump when a cached model or pose would come out differently for reasons the key cannot see (e.g. an
# edited mjlab asset in an editable install): older entries are then ignored.
SCENE_CACHE_VERSION = 1


def cache_root() -> Path:
    """The project's cache folder: ``$ROBOT_DRUMMER_CACHE`` or ``~/.cache/robot_drummer``."""
    env = os.environ.get("ROBOT_DRUMMER_CACHE")
    return Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "robot_drummer"


def _code_digest(extra: tuple[str, ...] = ()) -> str:
    root = Path(__file__).resolve().parents[1]
    files = sorted([*(root / "sim").glob("*.py"), root / "scene_cfg.py", root / "music" / "kit.py", *map(Path, extra)])
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def _plain(x: Any) -> Any:
    """``x`` as JSON-able data (dataclasses by their fields, callables by their qualified names)."""
    if is_dataclass(x) and not isinstance(x, type):
        return {type(x).__name__: asdict(x)}
    if callable(x):
        if not inspect.isfunction(x) or "<" in x.__qualname__:  # a lambda, closure or partial has no stable name
            raise ValueError(f"a cached scene's spec edit must be a module-level function, not {x!r}")
        return f"{x.__module__}.{x.__qualname__}"
    if isinstance(x, tuple | list):
        return [_plain(v) for v in x]
    return x


def entry_path(kind: str, key: Any, suffix: str, code: tuple[str, ...] = ()) -> Path:
    """The cache file of ``(kind, key)``; ``code``: further source files its content depends on."""
    versions = {"mujoco": mujoco.__version__, "mjlab": metadata.version("mjlab"), "cache": SCENE_CACHE_VERSION}
    text = json.dumps([kind, _plain(key), versions, _code_digest(code)], sort_keys=True, default=str)
    return cache_root() / "scene" / f"{kind}-{hashlib.sha256(text.encode()).hexdigest()[:20]}{suffix}"


def _writable(path: Path) -> bool:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path.parent, os.W_OK)


def cached_json(kind: str, key: Any, build: Callable[[], dict[str, float]]) -> dict[str, float]:
    """``build()``'s JSON result, from the cache when it holds one for ``(kind, key)``."""
    path = entry_path(kind, key, ".json")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        pass
    value = build()
    if _writable(path):
        with contextlib.suppress(OSError):  # a full or shared disk only costs the next process time
            write_json(path, value)
    return value


def cached_model(key: Any, build: Callable[[], mujoco.MjModel], code: tuple[str, ...] = ()) -> mujoco.MjModel:
    """``build()``'s compiled model, from the cache (MuJoCo's binary model file) when it holds one."""
    path = entry_path("model", key, ".mjb", code)
    try:
        return mujoco.MjModel.from_binary_path(str(path))
    except (OSError, ValueError):
        pass
    model = build()
    if _writable(path):
        buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
        mujoco.mj_saveModel(model, None, buffer)
        with contextlib.suppress(OSError):
            write_bytes(path, buffer.tobytes())
    return model


def source_file(fn: Callable | None) -> tuple[str, ...]:
    """The source file of a function (a spec edit the cache key must cover), if it has one."""
    return () if fn is None else (str(inspect.getsourcefile(fn)),)
