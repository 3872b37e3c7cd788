"""One env factory (runs.make_env): every training and play env of either backend is built there."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from robot_drummer.music.song import load_song
from robot_drummer.options.perturb import Perturbation
from robot_drummer.options.task import TaskOptions
from robot_drummer.runs import make_env

SRC = Path(__file__).resolve().parents[1] / "src" / "robot_drummer"
CONSTRUCTORS = {"NativePlayEnv", "NativeTrainEnv", "make_drumming_env_cfg", "ManagerBasedRlEnv"}


def test_the_native_backend_builds_play_and_training_envs():
    from robot_drummer.native.env import NativePlayEnv, NativeTrainEnv

    chain = load_song("builtin:rock-beat").chain
    play = make_env(chain, TaskOptions(), play=True, backend="native", num_envs=2, nthread=1)
    try:
        assert isinstance(play, NativePlayEnv) and play.num_envs == 2 and play.nthread == 1
    finally:
        play.close()
    train = make_env([chain], TaskOptions(num_envs=3), backend="native", seed=1, nthread=1)
    try:
        assert type(train) is NativeTrainEnv and train.num_envs == 3
    finally:
        train.close()
    with pytest.raises(ValueError, match="perturbation"):
        make_env(chain, TaskOptions(), backend="native", perturbation=Perturbation(action_latency=1))


def test_no_module_but_the_factory_constructs_an_env():
    """Outside runs.make_env (and the backends' own packages) nothing calls an env's constructor."""
    calls = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel == "runs.py" or rel.startswith(("native/", "tasks/")):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call):
                f = node.func
                name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
                if name in CONSTRUCTORS:
                    calls.append(f"{rel}:{node.lineno}: {name}")
    assert not calls
