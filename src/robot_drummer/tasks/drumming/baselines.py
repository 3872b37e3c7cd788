"""The baseline policies a trained run is compared with: zero, random and the planner drummer.

* ``zero`` — action 0 every step: the PD targets hold the default pose;
* ``random`` — uniform actions in [-1, 1] from a seeded generator;
* ``planner`` — the planner drummer's table over the play episode's window
  (``start_step … end_step`` of the env that plays it), looked up at the env's song step.

Full-song rollouts (:mod:`robot_drummer.evaluate.rollout`) and the live viewer
(:mod:`robot_drummer.viewer`) both take their baselines from here, so the two
play the same policies.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
import torch
from tensordict import TensorDict

from robot_drummer.music.chain import ContactChain
from robot_drummer.options.evaluate import BASELINES
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.plan import Planner

Policy = Callable[[TensorDict], torch.Tensor]


class SongStepper(Protocol):
    """What a baseline reads of the env it plays in (both play-env backends and the viewer's have it)."""

    num_envs: int
    start_step: int  # first song step of the episode (lead-in included)
    end_step: int  # last song step (tail included)

    @property
    def song_step(self) -> np.ndarray:
        """``[R]`` song step about to be played."""
        ...


def baseline_policy(
    name: str,
    chain: ContactChain,
    task: TaskOptions,
    env: SongStepper,
    generator: torch.Generator,
    progress: bool = False,
) -> tuple[Policy, Planner | None]:
    """The baseline ``name``'s policy ``obs -> actions [R, TaskOptions.action_dim]`` for ``env`` (after its
    reset), and with ``planner`` the planner it plays (built here: its set-up can take minutes; ``progress``: its bars).

    Raises ValueError naming the baselines for an unknown name.
    """
    n = env.num_envs
    if name == "zero":
        return (lambda obs: torch.zeros(n, task.action_dim)), None
    if name == "random":
        return (lambda obs: torch.rand(n, task.action_dim, generator=generator) * 2 - 1), None
    if name != "planner":
        raise ValueError(f"policy must be a callable or one of {BASELINES}, got {name!r}")
    plan = Planner(chain, task.planner_cfg(), start_step=env.start_step, end_step=env.end_step, progress=progress)
    return (lambda obs: torch.tensor(plan.action_at(env.song_step), dtype=torch.float32)), plan
