"""The compiled scene and the rest pose come from a disk cache: the same model, rebuilt when damaged, and a
native env that finds them there simulates without loading mjlab."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from robot_drummer.scene_cfg import DrummerCfg, KitCfg
from robot_drummer.sim import cache
from robot_drummer.sim.robot import rest_pose
from robot_drummer.sim.scene import compile_scene

ROOT = Path(__file__).resolve().parents[2]


def _bytes(model: mujoco.MjModel) -> bytes:
    buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return buffer.tobytes()


def test_a_cached_scene_is_the_compiled_one_and_a_damaged_entry_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(tmp_path))
    built = compile_scene(DrummerCfg(), KitCfg(), 0.005)
    (entry,) = (tmp_path / "scene").glob("model-*.mjb")
    assert _bytes(compile_scene(DrummerCfg(), KitCfg(), 0.005)) == _bytes(built)
    other = compile_scene(DrummerCfg(), KitCfg(), 0.004)  # another key, another entry
    assert other.opt.timestep == 0.004 and len(list((tmp_path / "scene").glob("model-*.mjb"))) == 2
    entry.write_bytes(b"not a model")
    assert _bytes(compile_scene(DrummerCfg(), KitCfg(), 0.005)) == _bytes(built)
    assert _bytes(mujoco.MjModel.from_binary_path(str(entry))) == _bytes(built)  # written again


def test_the_rest_pose_is_cached_by_its_configuration(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(tmp_path))
    pose = rest_pose(DrummerCfg())
    assert rest_pose(DrummerCfg()) == pose
    assert len(list((tmp_path / "scene").glob("rest_pose-*.json"))) == 1
    assert rest_pose(DrummerCfg(), legs=True).keys() > pose.keys()
    assert len(list((tmp_path / "scene").glob("rest_pose-*.json"))) == 2


def _edit(spec: mujoco.MjSpec) -> None:
    """A spec edit (module-level: the cache keys it by name and by its file)."""


def test_the_key_covers_the_code_and_the_spec_edit(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(tmp_path))
    key = (DrummerCfg(), KitCfg(), 0.005)
    assert cache.entry_path("model", key, ".mjb") == cache.entry_path("model", key, ".mjb")
    assert cache.entry_path("model", key, ".mjb") != cache.entry_path("model", key, ".mjb", (__file__,))
    assert cache.entry_path("model", key, ".mjb") != cache.entry_path("model", (*key, _edit), ".mjb")
    with pytest.raises(ValueError, match="module-level function"):  # a lambda has no name to key it by
        cache.entry_path("model", (*key, lambda spec: None), ".mjb")


@pytest.mark.slow
def test_a_native_env_with_a_warm_cache_loads_no_mjlab(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(tmp_path))
    code = (
        "import sys, torch\n"
        "from robot_drummer.music.song import load_song\n"
        "from robot_drummer.native.env import NativePlayEnv\n"
        "from robot_drummer.options.task import TaskOptions\n"
        "env = NativePlayEnv(load_song('builtin:rock-beat').chain, TaskOptions(), 1, nthread=1)\n"
        "env.reset()\n"
        "obs = env.step(torch.zeros(1, 15))\n"
        "print('mjlab' in sys.modules, float(obs['actor'].sum()))\n"
    )

    def run() -> list[str]:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=600)
        assert out.returncode == 0, out.stderr
        return out.stdout.splitlines()[-1].split()  # the last line: pyfluidsynth prints on import under CI=1

    cold, warm = run(), run()
    assert cold[0] == "True" and warm[0] == "False"  # the first built the scene with mjlab, the second read it
    assert cold[1] == warm[1]  # and played the same
