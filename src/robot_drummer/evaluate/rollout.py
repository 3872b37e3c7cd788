"""Full-song rollouts: a policy plays the whole song in N parallel envs, every hit logged.

The play env is the training env with one segment covering the whole song and
no music state initialization: every rollout starts ``lead_in_steps`` before
the first contact step in the rest pose and runs through every segment
boundary to the last contact step plus the tail. Policies see only
proprioception, positions and the lookahead window, so a policy trained on
segments can play the song end to end.

Policies: a trained run (mean action by default, ``stochastic=True`` samples),
or the baselines ``zero`` (hold the default pose) and ``random`` (uniform
actions in [-1, 1]).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUMS
from robot_drummer.planner.plan import Planner
from robot_drummer.runs import load_policy, load_run, make_env, quiet
from robot_drummer.sim.names import HIT_SENSOR, ROBOT
from robot_drummer.tasks.drumming.drumming_env_cfg import TaskOptions
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND

STICK_NAMES = ("left", "right")


@dataclass
class Rollouts:
    """What N rollouts of one song recorded (R = rollouts, S = recorded steps).

    Attributes:
        chain: the song's chain (targets).
        steps: ``[S]`` song control step of each recorded env step (may start < 0).
        hits: ``[R, S, 2, 6]`` bool, stick × drum struck in that step.
        force: ``[R, S, 2, 6]`` peak normal force (N).
        substep: ``[R, S, 2, 6]`` physics substep of the onset (-1 if none).
        qpos: ``[S, nq]`` joint positions of rollout 0 after each step (for video).
        decimation: physics substeps per control step.
        policy: a description of the policy.
    """

    chain: ContactChain
    steps: np.ndarray
    hits: np.ndarray
    force: np.ndarray
    substep: np.ndarray
    qpos: np.ndarray
    decimation: int
    policy: str
    mj_model: object = None  # the compiled scene, for rendering

    @property
    def num_rollouts(self) -> int:
        return int(self.hits.shape[0])

    def executed(self, r: int) -> np.ndarray:
        """``[T, 6]`` drums hit (by either stick) in each song step of rollout r."""
        t = self.chain.num_steps
        out = np.zeros((t, len(DRUMS)), dtype=bool)
        inside = (self.steps >= 0) & (self.steps < t)
        out[self.steps[inside]] = self.hits[r][inside].any(axis=1)
        return out

    def hit_log(self, r: int) -> list[dict]:
        """Every executed hit and every missed target of rollout r, in time order."""
        fps = self.chain.fps
        targets = self.chain.targets
        log = []
        hit_cells = set()
        for k, s in enumerate(self.steps):
            for stick in range(2):
                for d in np.flatnonzero(self.hits[r, k, stick]):
                    inside = 0 <= s < self.chain.num_steps
                    correct = bool(inside and targets[s, d] > 0)
                    hit_cells.add((int(s), int(d)))
                    log.append(
                        {
                            "time_s": round(float((s + self.substep[r, k, stick, d] / self.decimation) / fps), 4),
                            "step": int(s),
                            "drum": DRUMS[d],
                            "stick": STICK_NAMES[stick],
                            "force_n": round(float(self.force[r, k, stick, d]), 2),
                            "result": "correct" if correct else "wrong",
                        }
                    )
        for s, d in zip(*np.nonzero(targets), strict=False):
            if (int(s), int(d)) not in hit_cells:
                log.append(
                    {
                        "time_s": round(float(s / fps), 4),
                        "step": int(s),
                        "drum": DRUMS[d],
                        "stick": None,
                        "force_n": 0.0,
                        "result": "missed",
                    }
                )
        log.sort(key=lambda e: (e["time_s"], e["drum"]))
        return log


def rollout(
    chain: ContactChain,
    task: TaskOptions,
    policy: str | Callable,
    num_rollouts: int = 20,
    device: str = "cpu",
    seed: int = 0,
    env=None,
) -> Rollouts:
    """Play the whole song ``num_rollouts`` times in parallel.

    ``policy`` is "zero", "random", "planner" or a callable ``obs TensorDict -> actions [N, 15]``.
    """
    if num_rollouts < 1:
        raise ValueError("num_rollouts must be >= 1")
    opts = task.replace(num_envs=num_rollouts)
    own_env = env is None
    if own_env:
        env = make_env(chain, opts, device, play=True, seed=seed)
    base = env.unwrapped
    gen = torch.Generator(device="cpu").manual_seed(seed)
    name = policy if isinstance(policy, str) else getattr(policy, "description", "policy")
    try:
        with quiet(), torch.inference_mode():
            act_dim = base.action_manager.total_action_dim
            song = base.command_manager.get_term(SONG_COMMAND)

            def act(obs):
                if policy == "zero":
                    return torch.zeros(num_rollouts, act_dim, device=base.device)
                if policy == "random":
                    return (torch.rand(num_rollouts, act_dim, generator=gen) * 2 - 1).to(base.device)
                if policy == "planner":
                    return torch.tensor(
                        plan.action_at(song.step.cpu().numpy()), dtype=torch.float32, device=base.device
                    )
                return policy(obs)

            plan = None
            if policy == "planner":
                env.reset()
                plan = Planner(chain, opts.planner_cfg(), start_step=int(song.step[0]), end_step=int(song.end_step[0]))
            ro = _play(env, base, act, chain, opts, name)
    finally:
        if own_env:
            env.close()
    return ro


def _play(env, base, act, chain: ContactChain, opts: TaskOptions, name: str) -> Rollouts:
    """One batch of rollouts from a fresh reset to the end of the song."""
    obs, _ = env.reset()
    song = base.command_manager.get_term(SONG_COMMAND)
    start, end = int(song.step[0]), int(song.end_step[0])
    robot = base.scene[ROBOT]
    rec_steps, hits, force, sub, qpos = [], [], [], [], []
    for _ in range(end - start + 1):
        rec_steps.append(int(song.step[0]))
        obs, _, _, _ = env.step(act(obs))
        d = base.scene[HIT_SENSOR].data
        hits.append(d.hits.cpu().numpy())
        force.append(d.peak_force.cpu().numpy())
        sub.append(d.onset_substep.cpu().numpy())
        qpos.append(robot.data.joint_pos[0].cpu().numpy().copy())
    return Rollouts(
        chain=chain,
        steps=np.array(rec_steps),
        hits=np.stack(hits, axis=1),
        force=np.stack(force, axis=1),
        substep=np.stack(sub, axis=1),
        qpos=np.stack(qpos),
        decimation=opts.decimation,
        policy=name,
        mj_model=base.sim.mj_model,
    )


def load_run_policy(
    run_dir: str | Path, num_rollouts: int, device: str = "cpu", stochastic: bool = False, checkpoint: str | None = None
):
    """(run config, chain, task options, play env, policy callable) of a trained run directory."""
    run_dir = Path(run_dir)
    cfg, chain = load_run(run_dir)
    task = cfg.task.replace(num_envs=num_rollouts)
    env = make_env(chain, task, device, play=True, seed=cfg.seed)
    try:
        model, ckpt = load_policy(run_dir, env, device, checkpoint)
    except BaseException:
        env.close()
        raise

    def policy(obs):
        return model(obs.to(device), stochastic_output=stochastic)

    policy.description = f"{run_dir.name}/{ckpt.name}" + (" (stochastic)" if stochastic else "")  # type: ignore[attr-defined]
    return cfg, chain, task, env, policy
