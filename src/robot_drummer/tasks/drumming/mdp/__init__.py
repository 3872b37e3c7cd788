"""mjlab terms of the drumming task: the song command, the residual action, the term table's rows
(:mod:`.view`), the randomization event and the termination."""

from robot_drummer.tasks.drumming.mdp.actions import (
    DrummerJointPositionAction,
    DrummerJointPositionActionCfg,
    ResidualJointPositionAction,
    ResidualJointPositionActionCfg,
)
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND, SongCommand, SongCommandCfg
from robot_drummer.tasks.drumming.mdp.events import RANDOMIZE_EVENT, randomize_world, world_term
from robot_drummer.tasks.drumming.mdp.terminations import record_hits, segment_done
from robot_drummer.tasks.drumming.mdp.view import (
    ACTION_NAME,
    MjlabView,
    hit_sensor,
    song_command,
    table_observation,
    table_reward,
    term_params,
)

__all__ = [
    "ACTION_NAME",
    "RANDOMIZE_EVENT",
    "SONG_COMMAND",
    "MjlabView",
    "ResidualJointPositionAction",
    "ResidualJointPositionActionCfg",
    "DrummerJointPositionAction",
    "DrummerJointPositionActionCfg",
    "SongCommand",
    "SongCommandCfg",
    "hit_sensor",
    "randomize_world",
    "record_hits",
    "segment_done",
    "song_command",
    "table_observation",
    "table_reward",
    "term_params",
    "world_term",
]
