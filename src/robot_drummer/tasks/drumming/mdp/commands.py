"""The song command: where each environment is in the score.

Each env plays one segment of the ContactChain (temporal decomposition; envs
are spread evenly over the M segments). An episode starts ``lead_in_steps``
before a contact step of its segment — a random one with *music state
initialization*, the segment's first one without — with the robot in its
default pose, and ends ``tail_steps`` after the segment's last contact step.
With *planner state initialization* (``start_qpos``/``start_qvel`` given) the
robot starts instead in the state the planner drummer's performance has at
that song step (reference state initialization): an episode starting in the
middle of the song then starts where a good performance would be, and the
planner's own actions, which are timed along that performance, fit it.

``step`` is the song control step the env is about to play. Rewards and
observations read the targets of that step; the command advances it by one
after every env step (mjlab computes commands after rewards), except in an
env whose episode began in that step (an auto-reset): it plays its first step
next. The episode logic is :class:`~robot_drummer.tasks.drumming.song_timeline.SongTimeline`'s,
which the native training env shares.

A multi-song env plays the songs laid end to end on one timeline
(:mod:`~robot_drummer.tasks.drumming.song_layout`); ``segment_song`` says which
song each segment belongs to, and the training score is counted per song.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from mjlab.managers.command_manager import CommandTerm, CommandTermCfg

from robot_drummer.sim.names import ROBOT
from robot_drummer.tasks.drumming.song_timeline import SongTimeline

SONG_COMMAND = "song"  # the command's name in the env config


class SongCommand(SongTimeline, CommandTerm):
    """mjlab's command term around the shared :class:`SongTimeline` (the episode logic lives there)."""

    cfg: SongCommandCfg

    def __init__(self, cfg: SongCommandCfg, env):
        super().__init__(cfg, env)
        self.setup_song(cfg, self.num_envs, self.device)
        if self.start_qpos is not None:
            self.robot = env.scene[cfg.entity_name]
            ids, _ = self.robot.find_joints(list(cfg.joint_names), preserve_order=True)
            self.joint_ids = torch.tensor(ids, dtype=torch.long, device=self.device)

    def _resample_command(self, env_ids: torch.Tensor) -> None:
        start = self.sample_starts(env_ids)
        self.begin_episodes(env_ids, start)
        if (state := self.start_state(start)) is not None:
            # Runs on the reset path after the reset events, before mjlab's forward().
            self.robot.write_joint_state_to_sim(*state, joint_ids=self.joint_ids, env_ids=env_ids)

    def _update_command(self, env_ids: torch.Tensor | None) -> None:
        self.advance(env_ids)

    def _update_metrics(self) -> None:
        # Training F1 is pooled over all envs (see pop_counts), not a per-episode mean.
        pass


@dataclass(kw_only=True)
class SongCommandCfg(CommandTermCfg):
    """Config of the song command (the chain and segments are stored as plain data)."""

    chain: dict = field(default_factory=dict)  # ContactChain.to_dict()
    segments: list[dict] = field(default_factory=list)  # Segment fields
    lookahead_steps: int = 25  # L: 0.5 s at 50 Hz
    lead_in_steps: int = 10
    tail_steps: int = 10
    music_state_init: bool = True
    tolerance_steps: int = 0
    history_steps: int = 8
    # Multi-song envs (empty: one song, the whole chain): song of each segment, and each
    # song's name, first timeline step and length in steps.
    segment_song: list[int] = field(default_factory=list)
    song_names: list[str] = field(default_factory=list)
    song_first_step: list[int] = field(default_factory=list)
    song_num_steps: list[int] = field(default_factory=list)
    resampling_time_range: tuple[float, float] = (1.0e9, 1.0e9)  # never: episodes end by termination
    # Planner state initialization (None: the default pose): joint positions and velocities
    # [S, J] of timeline steps start_states_step … for the joints joint_names of entity_name.
    start_qpos: np.ndarray | None = None
    start_qvel: np.ndarray | None = None
    start_states_step: int = 0
    entity_name: str = ROBOT
    joint_names: tuple[str, ...] = ()

    def build(self, env) -> SongCommand:
        return SongCommand(self, env)
