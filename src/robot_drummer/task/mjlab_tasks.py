"""Registration with mjlab's task registry (entry point group ``mjlab.tasks``).

mjlab imports this module at start-up, so its own scripts see the task:
``list-envs`` lists ``RobotDrummer-G1-v0`` and ``train RobotDrummer-G1-v0``
trains on the built-in default song with mjlab's launcher (multi-GPU
``--gpu-ids`` included).
"""

from __future__ import annotations

import sys

from mjlab.tasks.registry import list_tasks, register_mjlab_task

TASK_ID = "RobotDrummer-G1-v0"


def _register() -> None:
    if TASK_ID in list_tasks():
        return
    if any(
        getattr(getattr(mod, "__spec__", None), "_initializing", False)
        for name, mod in list(sys.modules.items())
        if name.startswith("robot_drummer.") and name != __name__
    ):
        # mjlab loads entry points while one of our modules is importing mjlab:
        # importing the task now would be circular, and this process uses the
        # task directly, without mjlab's registry.
        return
    from robot_drummer.music.song import load_song
    from robot_drummer.music.songs import DEFAULT_SONG
    from robot_drummer.task.env_cfg import TaskOptions, drumming_env_cfg
    from robot_drummer.train import PPOOptions, runner_cfg

    chain = load_song(f"builtin:{DEFAULT_SONG}").chain
    rl = runner_cfg(PPOOptions(), seed=1, iterations=1500)
    register_mjlab_task(
        task_id=TASK_ID,
        env_cfg=drumming_env_cfg(chain, TaskOptions(num_envs=8192)),
        play_env_cfg=drumming_env_cfg(chain, TaskOptions(num_envs=1), play=True),
        rl_cfg=rl,
    )


_register()
