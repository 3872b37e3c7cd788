"""Planner-guided learning: the residual action term and the planner observation.

With ``TaskOptions(guidance="residual")`` the policy's action is a bounded
correction added to the planner drummer's action for the current song step:

    a_applied = a_planner(t) + residual_scale · clip(a_policy, −1, 1)

and then goes through the usual q_d = β·a + q0. The policy also observes the
planner's actions for steps t and t+1 (the term table's ``planner_targets``). The action-rate penalty and the
``last_action`` observation see the policy's own (residual) output.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import torch
from mjlab.envs.mdp.actions import JointPositionActionCfg
from mjlab.envs.mdp.actions.actions import JointPositionAction

from robot_drummer.functional import mdp as F
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND
from robot_drummer.tasks.drumming.mdp.view import song_command

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv


class ResidualJointPositionAction(JointPositionAction):
    def __init__(self, cfg: ResidualJointPositionActionCfg, env: ManagerBasedRlEnv):
        super().__init__(cfg, env)
        self._song = song_command(env, cfg.command_name)
        self._plan = torch.tensor(np.asarray(cfg.plan), dtype=torch.float32, device=self.device)
        self._plan_start = cfg.plan_start_step
        self._residual_scale = cfg.residual_scale

    def planner_action(self, offset: int = 0) -> torch.Tensor:
        """The planner's action for song step t + offset. Shape: [B, 15]."""
        return F.plan_action(self._plan, self._plan_start, self._song.step + offset)

    def process_actions(self, actions: torch.Tensor):
        super().process_actions(F.residual_action(self.planner_action(), actions, self._residual_scale))
        self._raw_actions[:] = actions  # regularizers and observations see the residual itself


@dataclass(kw_only=True)
class ResidualJointPositionActionCfg(JointPositionActionCfg):
    residual_scale: float = 0.25
    plan: np.ndarray = field(
        default_factory=lambda: np.zeros((1, 15))
    )  # [S, 15] planner actions of steps plan_start_step…
    plan_start_step: int = 0
    command_name: str = SONG_COMMAND

    def build(self, env) -> ResidualJointPositionAction:
        return ResidualJointPositionAction(self, env)
