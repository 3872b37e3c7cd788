"""Observation terms: thin mjlab adapters around :mod:`robot_drummer.functional.mdp`.

Shapes: B = number of envs; J = 15 actuated joints; L = lookahead steps.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.scene_entity_config import SceneEntityCfg

from robot_drummer.functional import mdp as F
from robot_drummer.music.kit import DRUMS
from robot_drummer.sim.names import KIT, ROBOT, TIP_SITES
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND, SongCommand

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv

ROBOT_CFG = SceneEntityCfg(ROBOT)
DRUM_BODIES_CFG = SceneEntityCfg(KIT, body_names=DRUMS, preserve_order=True)
TIP_SITES_CFG = SceneEntityCfg(ROBOT, site_names=TIP_SITES, preserve_order=True)


def song_command(env: ManagerBasedRlEnv, command_name: str = SONG_COMMAND) -> SongCommand:
    term = env.command_manager.get_term(command_name)
    assert isinstance(term, SongCommand)
    return term


def joint_pos_rel(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = ROBOT_CFG) -> torch.Tensor:
    """Joint positions relative to the rest pose (the initial state). Shape: [B, J]."""
    data = env.scene[asset_cfg.name].data
    ids = asset_cfg.joint_ids
    return F.joint_pos_rel(data.joint_pos[:, ids], data.default_joint_pos[:, ids])


def joint_vel_rel(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = ROBOT_CFG) -> torch.Tensor:
    """Joint velocities (relative to the initial, zero velocity). Shape: [B, J]."""
    data = env.scene[asset_cfg.name].data
    ids = asset_cfg.joint_ids
    return F.joint_pos_rel(data.joint_vel[:, ids], data.default_joint_vel[:, ids])


def drum_positions(
    env: ManagerBasedRlEnv, kit_cfg: SceneEntityCfg = DRUM_BODIES_CFG, robot_cfg: SceneEntityCfg = ROBOT_CFG
) -> torch.Tensor:
    """Drum head centres in the robot frame, kit order. Shape: [B, 18]."""
    drums = env.scene[kit_cfg.name].data.body_link_pos_w[:, kit_cfg.body_ids]
    return F.points_in_robot_frame(drums, env.scene[robot_cfg.name].data.root_link_pos_w)


def stick_tip_positions(env: ManagerBasedRlEnv, tips_cfg: SceneEntityCfg = TIP_SITES_CFG) -> torch.Tensor:
    """Both stick tips (left, right) in the robot frame. Shape: [B, 6]."""
    data = env.scene[tips_cfg.name].data
    return F.points_in_robot_frame(data.site_pos_w[:, tips_cfg.site_ids], data.root_link_pos_w)


def contact_goals(env: ManagerBasedRlEnv, command_name: str = SONG_COMMAND) -> torch.Tensor:
    """Target rows for steps t … t+L (zero past the segment). Shape: [B, (L+1)·6]."""
    return song_command(env, command_name).command


def velocity_goals(env: ManagerBasedRlEnv, command_name: str = SONG_COMMAND) -> torch.Tensor:
    """Target velocities / 127 of the contact goals (TaskOptions.observe_velocity). Shape: [B, (L+1)·6]."""
    return song_command(env, command_name).velocity_goals


def segment_phase(env: ManagerBasedRlEnv, command_name: str = SONG_COMMAND) -> torch.Tensor:
    """Progress through the episode's segment in [0, 1]. Shape: [B, 1]."""
    return song_command(env, command_name).phase[:, None]
