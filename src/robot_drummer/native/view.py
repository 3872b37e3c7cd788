"""What the term table (:mod:`robot_drummer.mdp.terms`) reads of a native env at one moment of a step.

:class:`NativeView` is the :class:`~robot_drummer.mdp.terms.StepView` of a
:class:`~robot_drummer.native.env.NativeTrainEnv`. ``stale=True``: the quantities mjlab's
reward manager reads — it computes rewards before its end-of-step ``forward()``, so the stick tips
and ``qacc`` are those of the last substep's start (float32, as the reward terms read them);
``stale=False``: the state after the step (site positions by ``mj_kinematics``, as mjlab's
``forward()``), what observations read.
"""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING

import torch

from robot_drummer.functional.hits import HitState

if TYPE_CHECKING:
    from robot_drummer.mdp.song import SongTimeline
    from robot_drummer.native.env import NativeTrainEnv


class NativeView:
    """The term table's view of ``env`` (``hits``: this step's hit state, for rewards)."""

    def __init__(self, env: NativeTrainEnv, hits: HitState | None, stale: bool):
        self.env, self.sim, self.hits, self.stale = env, env.sim, hits, stale

    def _hits(self) -> HitState:
        if self.hits is None:
            raise ValueError("this step's hits are read by rewards only")
        return self.hits

    @property
    def song(self) -> SongTimeline:
        return self.env.song

    @cached_property  # read by several reward rows and the score of one step: computed once
    def drum_hits(self) -> torch.Tensor:
        return torch.from_numpy(self._hits().hits.any(axis=1))

    @property
    def stick_hits(self) -> torch.Tensor:
        return torch.from_numpy(self._hits().hits)

    @property
    def peak_force(self) -> torch.Tensor:
        return torch.from_numpy(self._hits().peak).float()

    @property
    def joint_pos(self) -> torch.Tensor:
        return torch.from_numpy(self.sim.joint_pos)

    @property
    def default_joint_pos(self) -> torch.Tensor:
        return torch.from_numpy(self.sim.q_rest)

    @property
    def joint_vel(self) -> torch.Tensor:
        return torch.from_numpy(self.sim.joint_vel.copy())

    @property
    def joint_acc(self) -> torch.Tensor:
        return torch.from_numpy(self.sim.stale_qacc())

    @property
    def root(self) -> torch.Tensor:
        return torch.from_numpy(self.sim.root).expand(self.sim.num_envs, 3)

    @property
    def drums(self) -> torch.Tensor:
        drums = torch.from_numpy(self.sim.env_drums())
        return drums.float() if self.stale else drums

    @property
    def tips(self) -> torch.Tensor:
        return torch.from_numpy(self.sim.stale_tips()).float() if self.stale else torch.from_numpy(self.sim.tips())

    @property
    def action(self) -> torch.Tensor:
        return self.env.action

    @property
    def prev_action(self) -> torch.Tensor:
        return self.env.prev_action

    def planner_action(self, offset: int) -> torch.Tensor:
        return self.env.planner_action(offset)
