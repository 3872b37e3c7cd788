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
next. The episode logic is :class:`~robot_drummer.mdp.song.SongTimeline`'s,
which the native training env shares.

A multi-song env plays the songs laid end to end on one timeline
(:mod:`~robot_drummer.mdp.layout`); ``segment_song`` says which
song each segment belongs to, and the training score is counted per song.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from mjlab.managers.command_manager import CommandTerm, CommandTermCfg

from robot_drummer.mdp.song import SongCfg, SongTimeline
from robot_drummer.sim.names import ROBOT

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
class SongCommandCfg(SongCfg, CommandTermCfg):
    """Config of the song command: the shared :class:`SongCfg` plus mjlab's command fields."""

    resampling_time_range: tuple[float, float] = (1.0e9, 1.0e9)  # never: episodes end by termination
    entity_name: str = ROBOT  # whose joints planner state initialization sets

    def build(self, env) -> SongCommand:
        return SongCommand(self, env)
