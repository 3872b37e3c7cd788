"""The term table on mjlab: one view of an mjlab env and the two manager terms that compute rows.

:class:`MjlabView` is the :class:`~robot_drummer.mdp.terms.StepView` of an mjlab env (its scene,
hit sensor, song command and action term). :class:`table_observation` and :class:`table_reward`
are mjlab class terms (mjlab builds them with ``(cfg, env)`` and calls them every step) that
compute one row of the table on that view: the config factory makes one of each per row, with
the row's params as the term's params.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import torch
from mjlab.managers.scene_entity_config import SceneEntityCfg

from robot_drummer.music.kit import DRUMS
from robot_drummer.sim.names import ACTUATED_JOINTS, HIT_SENSOR, KIT, ROBOT, TIP_SITES
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND, SongCommand

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.managers.manager_base import ManagerTermBaseCfg

    from robot_drummer.mdp.terms import ObservationTerm, RewardTerm
    from robot_drummer.sim.sensors import DrumHitSensor

ACTION_NAME = "joint_pos"  # the action term's name in the env config


def song_command(env: ManagerBasedRlEnv, command_name: str = SONG_COMMAND) -> SongCommand:
    term = env.command_manager.get_term(command_name)
    assert isinstance(term, SongCommand)
    return term


def hit_sensor(env: ManagerBasedRlEnv, sensor_name: str = HIT_SENSOR) -> DrumHitSensor:
    # Imported here: the task's entry point imports this module, and sim.sensors may be the module
    # whose import of mjlab loads that entry point.
    from robot_drummer.sim.sensors import DrumHitSensor

    sensor = env.scene[sensor_name]
    assert isinstance(sensor, DrumHitSensor)
    return sensor


def entity_params() -> dict[str, SceneEntityCfg]:
    """The scene entities a table term reads (mjlab resolves their ids when it builds the term)."""
    return {
        "joints": SceneEntityCfg(ROBOT, joint_names=ACTUATED_JOINTS, preserve_order=True),
        "drums": SceneEntityCfg(KIT, body_names=DRUMS, preserve_order=True),
        "tips": SceneEntityCfg(ROBOT, site_names=TIP_SITES, preserve_order=True),
    }


class MjlabView:
    """The :class:`~robot_drummer.mdp.terms.StepView` of an mjlab env, read when a term is computed."""

    def __init__(self, env: ManagerBasedRlEnv, joints: SceneEntityCfg, drums: SceneEntityCfg, tips: SceneEntityCfg):
        self.env = env
        self.robot, self.kit = env.scene[joints.name], env.scene[drums.name]
        self.joint_ids, self.drum_ids, self.tip_ids = joints.joint_ids, drums.body_ids, tips.site_ids

    @property
    def song(self) -> SongCommand:
        return song_command(self.env)

    @property
    def drum_hits(self) -> torch.Tensor:
        return hit_sensor(self.env).data.drum_hits

    @property
    def stick_hits(self) -> torch.Tensor:
        return hit_sensor(self.env).data.hits

    @property
    def peak_force(self) -> torch.Tensor:
        return hit_sensor(self.env).data.peak_force

    @property
    def joint_pos(self) -> torch.Tensor:
        return self.robot.data.joint_pos[:, self.joint_ids]

    @property
    def default_joint_pos(self) -> torch.Tensor:
        return self.robot.data.default_joint_pos[:, self.joint_ids]

    @property
    def joint_vel(self) -> torch.Tensor:
        return self.robot.data.joint_vel[:, self.joint_ids]

    @property
    def joint_acc(self) -> torch.Tensor:
        return self.robot.data.joint_acc[:, self.joint_ids]

    @property
    def root(self) -> torch.Tensor:
        return self.robot.data.root_link_pos_w

    @property
    def drums(self) -> torch.Tensor:
        return self.kit.data.body_link_pos_w[:, self.drum_ids]

    @property
    def tips(self) -> torch.Tensor:
        return self.robot.data.site_pos_w[:, self.tip_ids]

    @property
    def action(self) -> torch.Tensor:
        return self.env.action_manager.action

    @property
    def prev_action(self) -> torch.Tensor:
        return self.env.action_manager.prev_action

    def planner_action(self, offset: int) -> torch.Tensor:
        from robot_drummer.tasks.drumming.mdp.actions import ResidualJointPositionAction

        term = self.env.action_manager.get_term(ACTION_NAME)
        assert isinstance(term, ResidualJointPositionAction)
        return term.planner_action(offset)


class _TableTerm:
    """A row of the term table as an mjlab class term (params: ``row``, the entities, the row's own)."""

    def __init__(self, cfg: ManagerTermBaseCfg, env: ManagerBasedRlEnv):
        p = cfg.params
        self.row: ObservationTerm | RewardTerm = p["row"]
        self.view = MjlabView(env, p["joints"], p["drums"], p["tips"])

    def __call__(self, env: ManagerBasedRlEnv, row, joints, drums, tips, **params: Any) -> torch.Tensor:
        return self.row.fn(self.view, **params)

    def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
        del env_ids


class table_observation(_TableTerm):  # noqa: N801 -- mjlab names terms as functions
    """An observation row of the term table; ``noisy``: with each env's world's observation noise
    (domain randomization: the sensed rows only)."""

    def __call__(self, env: ManagerBasedRlEnv, row, joints, drums, tips, noisy: bool = False, **params: Any):
        x = self.row.fn(self.view, **params)
        if noisy:
            from robot_drummer.tasks.drumming.mdp.events import world_term

            sensed = cast("ObservationTerm", self.row)  # noisy: a sensed observation row
            noise = sensed.noise(tuple(x.shape), lambda s: torch.randn(s, device=x.device, dtype=x.dtype))
            x = x + world_term(env).noise_std[:, None] * noise
        return x


class table_reward(_TableTerm):  # noqa: N801 -- mjlab names terms as functions
    """A reward row of the term table."""


def term_params(row: ObservationTerm | RewardTerm, params: dict[str, Any]) -> dict[str, Any]:
    """A table term's mjlab params: the row, the scene entities it reads, and the row's own params."""
    return {"row": row, **entity_params(), **params}
