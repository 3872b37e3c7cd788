"""Throughput benchmarks (``robot-drummer bench``).

* :func:`bench_env` — the real training environment of either backend (mjlab
  or native: observations, rewards, hit detection, song state) stepped with
  uniform random actions for N envs, and optionally PPO training on it
  (rsl_rl's runner, rollouts and updates);
* :func:`bench_rollout` — full-song evaluation rollouts on the native MuJoCo
  backend, policy inference included (a paper-size actor).

Both are compared with the raw single-thread ``mujoco.mj_step`` rate of the
same compiled model, measured in the same run (physics steps/s ÷ decimation =
env-steps/s one core gives without any of mjlab, MuJoCo Warp or the MDP).
"""

from __future__ import annotations

import time

import numpy as np


def raw_mj_env_steps_per_s(mj_model, decimation: int, seconds: float = 1.0) -> float:
    import mujoco

    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            data.ctrl[:] = np.random.uniform(-0.5, 0.5, mj_model.nu)
            mujoco.mj_step(mj_model, data)
        n += 100
    return n / (time.perf_counter() - t0) / decimation


def raw_scene_env_steps_per_s(task) -> float:
    """The raw single-thread rate of the drumming scene itself (the native training env's read-only
    reward sensors left out, so both backends are compared with the same model)."""
    from robot_drummer.sim.scene import compile_scene

    model = compile_scene(task.drummer, task.kit, task.physics_dt, task.force_threshold, task.decimation)
    return raw_mj_env_steps_per_s(model, task.decimation)


def bench_env(
    num_envs: int,
    device: str = "cpu",
    steps: int = 50,
    song: str = "builtin:rock-beat",
    backend: str = "native",
    ppo_iterations: int = 0,
) -> dict:
    """Env-steps/s of the training env of ``backend`` with uniform random actions (env only), and with
    ``ppo_iterations`` > 0 also of PPO training (rsl_rl's runner: rollouts and updates), beside the raw rate."""
    from robot_drummer.music.song import load_song
    from robot_drummer.runs import new_run_config
    from robot_drummer.train import make_train_env

    chain = load_song(song).chain
    cfg = new_run_config(song, changes={"task.num_envs": num_envs, "backend": backend}, device=device, eval_every=0)
    env = make_train_env([chain], cfg)
    try:
        rate = _env_rate(env, steps, device)
        raw = raw_scene_env_steps_per_s(cfg.task)
        row = {
            "backend": backend,
            "num_envs": num_envs,
            "env_steps_per_s": round(rate, 1),
            "raw_mj_env_steps_per_s": round(raw, 1),
            "ratio": round(rate / raw, 3),
        }
        if ppo_iterations > 0:
            train = _train_rate(env, cfg, ppo_iterations)
            row.update(train_env_steps_per_s=round(train, 1), train_ratio=round(train / raw, 3))
    finally:
        env.close()
    return row


def _env_rate(env, steps: int, device: str) -> float:
    """Env-steps/s of ``steps`` steps with uniform random actions (after 5 warm-up steps)."""
    import torch

    from robot_drummer.runs import quiet

    n = env.num_envs
    with quiet(), torch.inference_mode():  # warp prints kernel loads on the first steps

        def act() -> torch.Tensor:
            return torch.rand(n, env.num_actions, device=device) * 2 - 1

        for _ in range(5):  # warm-up: kernel compilation, caches
            env.step(act())
        if device.startswith("cuda"):
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(act())
        if device.startswith("cuda"):
            torch.cuda.synchronize()
        return n * steps / (time.perf_counter() - t0)


def _train_rate(env, cfg, iterations: int) -> float:
    """Env-steps/s of PPO training (rollouts + updates, logging included) over ``iterations`` iterations."""
    import tempfile

    from robot_drummer.runs import make_runner, quiet

    with tempfile.TemporaryDirectory() as run_dir, quiet():
        runner = make_runner(env, cfg, run_dir, iterations + 1)
        runner.learn(num_learning_iterations=1)  # warm-up: the logger's writer, the first update
        t0 = time.perf_counter()
        runner.learn(num_learning_iterations=iterations)
        dt = time.perf_counter() - t0
    return iterations * cfg.ppo.num_steps_per_env * env.num_envs / dt


def bench_rollout(num_rollouts: int, steps: int = 300, song: str = "builtin:rock-beat") -> dict:
    """Native rollout env-steps/s with a policy in the loop, next to the raw ``mj_step`` rate."""
    import torch

    from robot_drummer.music.song import load_song
    from robot_drummer.options.ppo import PPOOptions
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.runs import make_actor, make_env

    chain = load_song(song).chain
    task = TaskOptions()
    env = make_env(chain, task, play=True, backend="native", num_envs=num_rollouts)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as evaluate does on the native backend
    try:
        obs = env.reset()
        actor = make_actor(PPOOptions(), obs["actor"].shape[-1], task.action_dim).eval()
        with torch.inference_mode():
            for _ in range(10):  # warm-up
                obs = env.step(actor(obs))
            t0 = time.perf_counter()
            for _ in range(steps):
                obs = env.step(actor(obs))
            dt = time.perf_counter() - t0
        raw = raw_mj_env_steps_per_s(env.model, env.decimation)
    finally:
        torch.set_num_threads(threads)
        env.close()
    rate = num_rollouts * steps / dt
    return {
        "num_rollouts": num_rollouts,
        "threads": env.nthread,
        "rollout_env_steps_per_s": round(rate, 1),
        "raw_mj_env_steps_per_s": round(raw, 1),
        "ratio": round(rate / raw, 3),
    }
