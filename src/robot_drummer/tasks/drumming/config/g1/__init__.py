"""Registration with mjlab's task registry (entry point group ``mjlab.tasks``).

mjlab imports this module at start-up, so its own scripts see the task:
``list-envs`` lists ``RobotDrummer-G1-v0`` and ``train RobotDrummer-G1-v0``
trains on the built-in default song with mjlab's launcher (multi-GPU
``--gpu-ids`` included) and this project's runner.
"""

from mjlab.tasks.registry import list_tasks, register_mjlab_task

from robot_drummer.tasks.drumming.config.g1.env_cfgs import unitree_g1_drumming_env_cfg
from robot_drummer.tasks.drumming.config.g1.rl_cfg import unitree_g1_drumming_ppo_runner_cfg
from robot_drummer.tasks.drumming.rl.runner import DrummerRunner

TASK_ID = "RobotDrummer-G1-v0"

if TASK_ID not in list_tasks():  # the module may be imported again under another name
    register_mjlab_task(
        task_id=TASK_ID,
        env_cfg=unitree_g1_drumming_env_cfg(),
        play_env_cfg=unitree_g1_drumming_env_cfg(play=True),
        rl_cfg=unitree_g1_drumming_ppo_runner_cfg(),
        runner_cls=DrummerRunner,
    )
