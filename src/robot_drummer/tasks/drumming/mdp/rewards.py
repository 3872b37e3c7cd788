"""Reward terms of the paper's table (see :mod:`robot_drummer.functional.mdp`).

Each term reads this step's hits from the hit sensor and the targets from
the song command, then calls the pure function. Shapes: B = number of envs.
With ``tolerance`` τ > 0 a strike within ±τ steps of a target counts as
correct (a target is missed only when no strike came within ±τ, a verdict
given τ steps late); τ = 0 is the paper's exact-step reward.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.scene_entity_config import SceneEntityCfg

from robot_drummer.functional import mdp as F
from robot_drummer.sim.hits import DrumHitSensor
from robot_drummer.sim.names import HIT_SENSOR
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND
from robot_drummer.tasks.drumming.mdp.observations import DRUM_BODIES_CFG, TIP_SITES_CFG, song_command

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv


def drum_hits(env: ManagerBasedRlEnv, sensor_name: str = HIT_SENSOR) -> torch.Tensor:
    """``[B, 6]`` bool: drums struck (by either stick) in this step."""
    sensor = env.scene[sensor_name]
    assert isinstance(sensor, DrumHitSensor)
    return sensor.data.drum_hits


def _target_window(env: ManagerBasedRlEnv, command_name: str, tolerance: int) -> torch.Tensor:
    """``[B, 6]`` bool: targets of the steps [t−τ, t+τ]."""
    return song_command(env, command_name).targets_within(tolerance)


def correct_strikes(
    env: ManagerBasedRlEnv, tolerance: int = 0, command_name: str = SONG_COMMAND, sensor_name: str = HIT_SENSOR
) -> torch.Tensor:
    """Hit drums that are targets (within ±tolerance steps). Shape: [B]."""
    return F.correct_strikes(drum_hits(env, sensor_name), _target_window(env, command_name, tolerance))


def wrong_strikes(
    env: ManagerBasedRlEnv, tolerance: int = 0, command_name: str = SONG_COMMAND, sensor_name: str = HIT_SENSOR
) -> torch.Tensor:
    """Hit drums that are not targets (within ±tolerance steps). Shape: [B]."""
    return F.wrong_strikes(drum_hits(env, sensor_name), _target_window(env, command_name, tolerance))


def missed_strikes(
    env: ManagerBasedRlEnv, tolerance: int = 0, command_name: str = SONG_COMMAND, sensor_name: str = HIT_SENSOR
) -> torch.Tensor:
    """Targets not hit (for τ > 0: targets of step t−τ with no hit in [t−2τ, t]). Shape: [B]."""
    return song_command(env, command_name).missed(drum_hits(env, sensor_name), tolerance)


def proximity(
    env: ManagerBasedRlEnv,
    command_name: str = SONG_COMMAND,
    kit_cfg: SceneEntityCfg = DRUM_BODIES_CFG,
    tips_cfg: SceneEntityCfg = TIP_SITES_CFG,
) -> torch.Tensor:
    """Σ over sticks of the distance to the nearest target drum (0 if none). Shape: [B]."""
    drums = env.scene[kit_cfg.name].data.body_link_pos_w[:, kit_cfg.body_ids]
    tips = env.scene[tips_cfg.name].data.site_pos_w[:, tips_cfg.site_ids]
    return F.proximity(tips, drums, song_command(env, command_name).current_targets() > 0)


def velocity_error(
    env: ManagerBasedRlEnv, command_name: str = SONG_COMMAND, sensor_name: str = HIT_SENSOR
) -> torch.Tensor:
    """Σ over correct strikes of |played − target velocity| / 127 (functional.velocity). Shape: [B]."""
    sensor = env.scene[sensor_name]
    assert isinstance(sensor, DrumHitSensor)
    song = song_command(env, command_name)
    d = sensor.data
    return F.velocity_error(d.hits, d.peak_force, song.current_targets() > 0, song.current_velocities())


def restrikes(
    env: ManagerBasedRlEnv, window: int = 3, command_name: str = SONG_COMMAND, sensor_name: str = HIT_SENSOR
) -> torch.Tensor:
    """Drums hit again within ``window`` steps of their previous hit. Shape: [B]."""
    return F.restrikes(drum_hits(env, sensor_name), song_command(env, command_name).hit_history, window)
