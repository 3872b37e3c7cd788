"""Warm start: behaviour-clone the planner drummer into the actor before PPO."""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from robot_drummer.tasks.drumming.rl.runner import song_state


def behaviour_clone(
    runner, env, plan_action_at, seed: int, steps: int = 48, epochs: int = 40, device: str = "cpu"
) -> dict:
    """Fit the actor's mean action to the planner's actions.

    Demonstrations come from the training env itself (segments, music state
    initialization) driven by the planner with small action noise, so the
    states cover what PPO will see. The observation normalizer is updated on
    the same data.

    Args:
        plan_action_at: song steps ``[B]`` → planner actions ``[B, 15]`` (``Planner.action_at``).
    Returns: sample count and the action MSE before/after.
    """
    song = song_state(env)
    dev = env.device
    actor = runner.alg.get_policy()
    gen = torch.Generator(device="cpu").manual_seed(seed)
    xs, ys = [], []
    with torch.inference_mode():
        obs = env.get_observations()
        for _ in range(steps):
            target = torch.tensor(np.asarray(plan_action_at(song.step.cpu().numpy())), dtype=torch.float32, device=dev)
            xs.append(obs["actor"].clone())
            ys.append(target.clone())
            actor.update_normalization(obs)
            noise = 0.05 * torch.randn(target.shape, generator=gen).to(dev)
            obs, _, _, _ = env.step(target + noise)
        env.reset()  # PPO starts from fresh episodes (inside inference mode, like its rollouts)
    x = torch.cat(xs).to(device).clone()
    y = torch.cat(ys).to(device).clone()

    def mse() -> float:
        with torch.no_grad():
            return float(((actor(TensorDict({"actor": x}, batch_size=[len(x)])) - y) ** 2).mean())

    before = mse()
    opt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    batch = 512
    for _ in range(epochs):
        perm = torch.randperm(len(x), generator=gen).to(x.device)
        for i in range(0, len(x), batch):
            idx = perm[i : i + batch]
            loss = ((actor(TensorDict({"actor": x[idx]}, batch_size=[len(idx)])) - y[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    return {"samples": len(x), "mse_before": before, "mse_after": mse()}
