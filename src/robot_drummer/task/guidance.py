"""Planner-guided learning: the residual action term and the planner observation.

With ``TaskOptions(guidance="residual")`` the policy's action is a bounded
correction added to the planner drummer's action for the current song step:

    a_applied = a_planner(t) + residual_scale · clip(a_policy, −1, 1)

and then goes through the usual q_d = β·a + q0. The policy also observes the
planner's actions for steps t and t+1. The action-rate penalty and the
``last_action`` observation see the policy's own (residual) output.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from mjlab.envs.mdp.actions import JointPositionActionCfg
from mjlab.envs.mdp.actions.actions import JointPositionAction


class ResidualJointPositionAction(JointPositionAction):
    cfg: "ResidualJointPositionActionCfg"

    def __init__(self, cfg: "ResidualJointPositionActionCfg", env):
        super().__init__(cfg, env)
        from robot_drummer.music.chain import ContactChain
        from robot_drummer.planner.plan import Planner
        from robot_drummer.task.env_cfg import TaskOptions

        self._song = env.command_manager.get_term("song")
        plan = Planner(ContactChain.from_dict(self._song.cfg.chain), TaskOptions.from_dict(cfg.task))
        self._plan = torch.tensor(plan.actions(), dtype=torch.float32, device=self.device)
        self._plan_start = plan.start_step

    def planner_action(self, offset: int = 0) -> torch.Tensor:
        """The planner's action for song step t + offset. Shape: [B, 15]."""
        i = (self._song.step + offset - self._plan_start).clamp(0, self._plan.shape[0] - 1)
        return self._plan[i]

    def process_actions(self, actions: torch.Tensor):
        super().process_actions(self.planner_action() + self.cfg.residual_scale * actions.clamp(-1.0, 1.0))
        self._raw_actions[:] = actions  # regularizers and observations see the residual itself


@dataclass(kw_only=True)
class ResidualJointPositionActionCfg(JointPositionActionCfg):
    residual_scale: float = 0.25
    task: dict = field(default_factory=dict)  # TaskOptions.to_dict(), to rebuild the planner

    def build(self, env) -> ResidualJointPositionAction:
        return ResidualJointPositionAction(self, env)


def planner_targets(env, action_name: str = "joint_pos") -> torch.Tensor:
    """The planner's actions for steps t and t+1. Shape: [B, 30]."""
    term = env.action_manager.get_term(action_name)
    return torch.cat([term.planner_action(0), term.planner_action(1)], dim=-1)
