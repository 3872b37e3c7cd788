"""Demonstrations of the planner drummer, and DAgger's relabelled visits.

A song is played from rest to its tail in the native play env, as ``evaluate``
plays it, by either the planner (behaviour cloning's demonstrations) or the
network being learned (DAgger). Every observation is labelled with what the
planner's table does at that song step (:class:`Teacher`): the planner is a
joint-target table over song time whose strikes were timed in closed-loop
simulation, and its PD controller is the feedback, so its action at a visited
state is its action at that state's song step. Rollout 0 plays without noise
(its F1 is the player's own); the others add Gaussian action noise, which widens
the states the labels cover.
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import torch
from tensordict import TensorDict

from robot_drummer.evaluate.rollout import rollout
from robot_drummer.metrics import timestep_prf
from robot_drummer.music.chain import ContactChain
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.plan import Planner
from robot_drummer.runs import make_env

Actor = Callable[[TensorDict], torch.Tensor]


@dataclass(frozen=True)
class Demo:
    """One song's recorded rollouts (N = rollouts × steps)."""

    obs: np.ndarray  # [N, D] the actor observations the player saw
    labels: np.ndarray  # [N, 15] the planner's action at each observation's song step
    f1: np.ndarray  # [R] paper-metric F1 of each rollout (rollout 0: noise-free)

    def save(self, path: Path) -> None:
        """Write ``path`` (.npz) atomically: a killed run leaves no half-written demo."""
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, obs=self.obs, labels=self.labels, f1=self.f1)
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path) -> Demo | None:
        """The demo in ``path``, or None if it is missing or unreadable (then it is recorded again)."""
        try:
            with np.load(path, allow_pickle=False) as z:
                return cls(z["obs"], z["labels"], z["f1"])
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            return None


class Teacher:
    """The planner drummer over a play env's window: the label of any state is its action at that step."""

    def __init__(self, chain: ContactChain, task: TaskOptions, env: NativePlayEnv):
        self.plan = Planner(chain, task.planner_cfg(), start_step=env.start_step, end_step=env.end_step)

    def labels(self, steps: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(self.plan.action_at(steps), dtype=torch.float32)


class Recorder:
    """The rollout policy that records: the teacher's (or the actor's) action plus noise, each observation
    kept with the teacher's label."""

    def __init__(
        self, env: NativePlayEnv, teacher: Teacher, actor: Actor | None, noise: torch.Tensor, gen: torch.Generator
    ):
        self.env, self.teacher, self.actor, self.noise, self.gen = env, teacher, actor, noise, gen
        self.obs: list[torch.Tensor] = []
        self.labels: list[torch.Tensor] = []

    def __call__(self, obs: TensorDict) -> torch.Tensor:
        label = self.teacher.labels(self.env.song_step)
        self.obs.append(obs["actor"].clone())
        self.labels.append(label)
        action = label if self.actor is None else self.actor(obs)
        return action + self.noise * torch.randn(action.shape, generator=self.gen)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``[R·S, D]`` observations and ``[R·S, 15]`` labels, rollout by rollout."""
        obs = torch.stack(self.obs, dim=1).flatten(0, 1)
        return obs.numpy().astype(np.float32), torch.stack(self.labels, dim=1).flatten(0, 1).numpy()


def record(
    chain: ContactChain, task: TaskOptions, actor: Actor | None, rollouts: int, noise_std: float, seed: int
) -> Demo:
    """Play ``chain`` ``rollouts`` times (the planner when ``actor`` is None), every visit labelled by the planner."""
    env = cast(NativePlayEnv, make_env(chain, task, play=True, seed=seed, backend="native", num_envs=rollouts))
    try:
        teacher = Teacher(chain, task, env)
        noise = torch.full((rollouts, 1), noise_std)
        noise[0] = 0.0
        rec = Recorder(env, teacher, actor, noise, torch.Generator().manual_seed(seed))
        ro = rollout(chain, task, rec, rollouts, backend="native", env=env, seed=seed)
    finally:
        env.close()
    f1 = np.array([timestep_prf(chain.targets, ro.executed(r)).f1 for r in range(rollouts)])
    return Demo(*rec.arrays(), f1)


def play_f1(chain: ContactChain, task: TaskOptions, actor: Actor, seed: int = 0) -> float:
    """Paper-metric F1 of ``actor`` (deterministic) on the whole song: no planner involved."""
    ro = rollout(chain, task, actor, 1, backend="native", seed=seed)
    return timestep_prf(chain.targets, ro.executed(0)).f1
