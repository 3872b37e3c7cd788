"""One tiny trained run shared by the tests of export and view (trained once per pytest run)."""

from __future__ import annotations

from pathlib import Path

import pytest


def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run directory of builtin:rock-beat after 2 PPO iterations on 4 envs (checkpoints model_0, model_1)."""
    run = tmp_path_factory.getbasetemp() / "shared-tiny-run"
    if not (run / "model_1.pt").is_file():
        from robot_drummer.music.song import load_song
        from robot_drummer.options.ppo import PPOOptions
        from robot_drummer.options.task import TaskOptions
        from robot_drummer.runs import new_run_config
        from robot_drummer.train import train

        song = load_song("builtin:rock-beat")
        # eval_every=0: train() is given no validation, so run.json must not promise one (no model_best.pt)
        cfg = new_run_config("builtin:rock-beat", TaskOptions(num_envs=4), PPOOptions(save_interval=1), eval_every=0)
        train(cfg, song.chain, run, 2, progress=False)
    return run
