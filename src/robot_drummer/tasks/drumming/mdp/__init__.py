"""mjlab terms of the drumming task (mjlab style: ``(env, ..., asset_cfg=SceneEntityCfg(...))``)."""

from robot_drummer.tasks.drumming.mdp.actions import (
    ACTION_NAME,
    ResidualJointPositionAction,
    ResidualJointPositionActionCfg,
    planner_targets,
)
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND, SongCommand, SongCommandCfg
from robot_drummer.tasks.drumming.mdp.events import RANDOMIZE_EVENT, randomize_world, with_world_noise, world_term
from robot_drummer.tasks.drumming.mdp.observations import (
    DRUM_BODIES_CFG,
    ROBOT_CFG,
    TIP_SITES_CFG,
    contact_goals,
    drum_positions,
    joint_pos_rel,
    joint_vel_rel,
    segment_phase,
    song_command,
    stick_tip_positions,
    velocity_goals,
)
from robot_drummer.tasks.drumming.mdp.rewards import (
    correct_strikes,
    drum_hits,
    missed_strikes,
    proximity,
    restrikes,
    velocity_error,
    wrong_strikes,
)
from robot_drummer.tasks.drumming.mdp.terminations import record_hits, segment_done

__all__ = [
    "ACTION_NAME",
    "RANDOMIZE_EVENT",
    "DRUM_BODIES_CFG",
    "ROBOT_CFG",
    "SONG_COMMAND",
    "TIP_SITES_CFG",
    "ResidualJointPositionAction",
    "ResidualJointPositionActionCfg",
    "SongCommand",
    "SongCommandCfg",
    "contact_goals",
    "correct_strikes",
    "drum_hits",
    "drum_positions",
    "joint_pos_rel",
    "joint_vel_rel",
    "missed_strikes",
    "planner_targets",
    "proximity",
    "randomize_world",
    "record_hits",
    "restrikes",
    "segment_done",
    "segment_phase",
    "song_command",
    "stick_tip_positions",
    "velocity_error",
    "velocity_goals",
    "with_world_noise",
    "world_term",
    "wrong_strikes",
]
