"""Termination and event terms of the drumming task."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from robot_drummer.sim.names import HIT_SENSOR
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND
from robot_drummer.tasks.drumming.mdp.view import hit_sensor, song_command

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv


def segment_done(env: ManagerBasedRlEnv, command_name: str = SONG_COMMAND) -> torch.Tensor:
    """The episode has played its segment and tail. Shape: [B] bool."""
    return song_command(env, command_name).done


def record_hits(
    env: ManagerBasedRlEnv,
    env_ids: torch.Tensor | None = None,
    command_name: str = SONG_COMMAND,
    sensor_name: str = HIT_SENSOR,
) -> None:
    """Step event: push this step's hits into the song's history and score counts."""
    del env_ids
    song_command(env, command_name).record_hits(hit_sensor(env, sensor_name).data.drum_hits)
