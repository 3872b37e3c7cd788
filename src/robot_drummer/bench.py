"""Throughput benchmarks (``robot-drummer bench``).

* :func:`bench_env` — the real training environment (mjlab: observations,
  rewards, hit detection, song command) stepped with uniform random actions
  for N envs;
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


def bench_env(num_envs: int, device: str = "cpu", steps: int = 50, song: str = "builtin:rock-beat") -> dict:
    import torch

    from robot_drummer.music.song import load_song
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.runs import make_env, quiet

    chain = load_song(song).chain
    env = make_env(chain, TaskOptions(num_envs=num_envs), device).unwrapped
    try:
        with quiet():  # warp prints kernel loads on the first steps
            env.reset()

            def act() -> torch.Tensor:
                return torch.rand(num_envs, env.action_manager.total_action_dim, device=device) * 2 - 1

            for _ in range(5):  # warm-up: kernel compilation, caches
                env.step(act())
            if device.startswith("cuda"):
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            for _ in range(steps):
                env.step(act())
            if device.startswith("cuda"):
                torch.cuda.synchronize()
            dt = time.perf_counter() - t0
            raw = raw_mj_env_steps_per_s(env.sim.mj_model, env.cfg.decimation)
    finally:
        env.close()
    rate = num_envs * steps / dt
    return {
        "num_envs": num_envs,
        "env_steps_per_s": round(rate, 1),
        "raw_mj_env_steps_per_s": round(raw, 1),
        "ratio": round(rate / raw, 3),
    }


def bench_rollout(num_rollouts: int, steps: int = 300, song: str = "builtin:rock-beat") -> dict:
    """Native rollout env-steps/s with a policy in the loop, next to the raw ``mj_step`` rate."""
    import torch

    from robot_drummer.music.song import load_song
    from robot_drummer.native.env import NativePlayEnv
    from robot_drummer.options.ppo import PPOOptions
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.runs import make_actor
    from robot_drummer.tasks.drumming.baselines import ACTION_DIM

    chain = load_song(song).chain
    env = NativePlayEnv(chain, TaskOptions(), num_rollouts)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as evaluate does on the native backend
    try:
        obs = env.reset()
        actor = make_actor(PPOOptions(), obs["actor"].shape[-1], ACTION_DIM).eval()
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
