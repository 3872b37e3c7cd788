"""The drummer's joint-position action terms: action latency (domain randomization) and the residual on the planner.

With ``TaskOptions(randomize_latency=K)`` each env's motors receive the joint targets of ``latency``
control steps ago, its world's action latency (the ``randomize_world`` event's draw), as the native
env's latency buffer does: until an episode's first action reaches them they hold its start pose.

Planner-guided learning: the residual action term and the planner observation.

With ``TaskOptions(guidance="residual")`` the policy's action is a bounded
correction added to the planner drummer's action for the current song step:

    a_applied = a_planner(t) + residual_scale · clip(a_policy, −1, 1)

and then goes through the usual q_d = β·a + q0. With ``TaskOptions(plan_lead=K)`` the policy has one more
action, the lead λ = K·clip(a, 0, 1) control steps, and a_planner is the planner's action of t + λ
(:func:`~robot_drummer.functional.mdp.residual_targets`, the native env's too). The policy also observes the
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
from robot_drummer.tasks.drumming.mdp.events import world_term
from robot_drummer.tasks.drumming.mdp.view import song_command

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv


class LatencyBuffer:
    """The joint targets of the last ``max_latency`` + 1 control steps per env (row k: k steps ago)."""

    def __init__(self, num_envs: int, dim: int, max_latency: int, device) -> None:
        self.sent = torch.zeros(max_latency + 1, num_envs, dim, device=device)
        self.fresh = torch.ones(num_envs, dtype=torch.bool, device=device)  # reset since: fill with the start pose
        self.envs = torch.arange(num_envs, device=device)

    def __call__(self, targets: torch.Tensor, latency: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
        """This step's ``targets`` in, each env's targets of ``latency`` steps ago out (an env reset since
        the last call holds ``start``, its joint positions, until its first action arrives)."""
        if self.fresh.any():
            self.sent[:, self.fresh] = start[self.fresh]
            self.fresh[:] = False
        self.sent = torch.roll(self.sent, 1, dims=0)
        self.sent[0] = targets
        return self.sent[latency, self.envs]


class DrummerJointPositionAction(JointPositionAction):
    """mjlab's joint-position action, each env's targets delayed by its world's action latency."""

    def __init__(self, cfg: DrummerJointPositionActionCfg, env: ManagerBasedRlEnv):
        super().__init__(cfg, env)
        self._env = env
        self._max_latency = cfg.max_latency
        self._delay = LatencyBuffer(self.num_envs, self.action_dim, cfg.max_latency, self.device)

    def process_actions(self, actions: torch.Tensor):
        super().process_actions(actions)
        if self._max_latency > 0:
            latency = world_term(self._env).latency
            start = self._entity.data.joint_pos[:, self._target_ids]
            self._processed_actions = self._delay(self._processed_actions, latency, start)

    def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
        super().reset(env_ids)
        self._delay.fresh[slice(None) if env_ids is None else env_ids] = True


@dataclass(kw_only=True)
class DrummerJointPositionActionCfg(JointPositionActionCfg):
    max_latency: int = 0  # the largest action latency of the randomized worlds (0: none)

    def build(self, env) -> DrummerJointPositionAction:
        return DrummerJointPositionAction(self, env)


class ResidualJointPositionAction(DrummerJointPositionAction):
    def __init__(self, cfg: ResidualJointPositionActionCfg, env: ManagerBasedRlEnv):
        super().__init__(cfg, env)
        self._song = song_command(env, cfg.command_name)
        self._plan = torch.tensor(np.asarray(cfg.plan), dtype=torch.float32, device=self.device)
        self._plan_start = cfg.plan_start_step
        self._residual_scale = cfg.residual_scale
        self._plan_lead = cfg.plan_lead
        self._action_dim += 1 if cfg.plan_lead else 0  # the lead's action (the action manager splits by this)
        self._policy_actions = torch.zeros(self.num_envs, self.action_dim, device=self.device)

    def planner_action(self, offset: int = 0) -> torch.Tensor:
        """The planner's action for song step t + offset. Shape: [B, 15]."""
        return F.plan_action(self._plan, self._plan_start, self._song.step + offset)

    @property
    def raw_action(self) -> torch.Tensor:
        return self._policy_actions  # regularizers and observations see the residual itself

    def process_actions(self, actions: torch.Tensor):
        plan = (self._plan, self._plan_start, self._song.step)
        super().process_actions(F.residual_targets(*plan, actions, self._residual_scale, self._plan_lead))
        self._policy_actions[:] = actions

    def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
        super().reset(env_ids)
        self._policy_actions[slice(None) if env_ids is None else env_ids] = 0.0


@dataclass(kw_only=True)
class ResidualJointPositionActionCfg(DrummerJointPositionActionCfg):
    residual_scale: float = 0.25
    plan_lead: int = 0  # the largest lead of the planner's actions (control steps; 0: none, no lead action)
    plan: np.ndarray = field(
        default_factory=lambda: np.zeros((1, 15))
    )  # [S, 15] planner actions of steps plan_start_step…
    plan_start_step: int = 0
    command_name: str = SONG_COMMAND

    def build(self, env) -> ResidualJointPositionAction:
        return ResidualJointPositionAction(self, env)
