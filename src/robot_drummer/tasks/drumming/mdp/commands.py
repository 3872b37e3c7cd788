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
after every env step (mjlab computes commands after rewards).

A multi-song env plays the songs laid end to end on one timeline
(:mod:`~robot_drummer.tasks.drumming.song_layout`); ``segment_song`` says which
song each segment belongs to, and the training score is counted per song.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from mjlab.managers.command_manager import CommandTerm, CommandTermCfg

from robot_drummer.functional import mdp as F
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import NUM_DRUMS
from robot_drummer.music.segments import Segment
from robot_drummer.sim.names import ROBOT

SONG_COMMAND = "song"  # the command's name in the env config


class SongCommand(CommandTerm):
    cfg: SongCommandCfg

    def __init__(self, cfg: SongCommandCfg, env):
        super().__init__(cfg, env)
        chain = ContactChain.from_dict(cfg.chain)
        segs = [Segment(**s) for s in cfg.segments]
        self.num_segments = len(segs)
        self.lookahead = cfg.lookahead_steps
        # Targets padded on both sides so any window lookup is in range.
        self.pad = cfg.lead_in_steps + 1
        targets = torch.tensor(chain.targets, dtype=torch.float32, device=self.device)
        pad_after = cfg.lookahead_steps + cfg.tail_steps + cfg.tolerance_steps + 2
        self.targets_padded = F.pad_targets(targets, self.pad, pad_after)
        self.song_steps = chain.num_steps
        self.contact_steps = torch.tensor(chain.steps, dtype=torch.long, device=self.device)
        self.seg_first = torch.tensor([s.first_contact for s in segs], dtype=torch.long, device=self.device)
        self.seg_last = torch.tensor([s.last_contact for s in segs], dtype=torch.long, device=self.device)
        self.seg_start_step = torch.tensor([s.first_step for s in segs], dtype=torch.long, device=self.device)
        self.seg_end_step = torch.tensor([s.last_step for s in segs], dtype=torch.long, device=self.device)
        # Songs on the timeline (one song: the whole chain, from step 0).
        self.song_names = list(cfg.song_names) or [chain.name or "song"]
        self.num_songs = len(self.song_names)
        self.seg_song = torch.tensor(cfg.segment_song or [0] * len(segs), dtype=torch.long, device=self.device)
        self.song_first = torch.tensor(cfg.song_first_step or [0], dtype=torch.long, device=self.device)
        self.song_end = self.song_first + torch.tensor(
            cfg.song_num_steps or [chain.num_steps], dtype=torch.long, device=self.device
        )
        n = self.num_envs
        self.segment = torch.arange(n, device=self.device) % self.num_segments
        self.step = torch.zeros(n, dtype=torch.long, device=self.device)
        self.start_step = torch.zeros(n, dtype=torch.long, device=self.device)
        self.end_step = torch.zeros(n, dtype=torch.long, device=self.device)
        # Recent hits [B, H, 6] (index 0 = previous step) for tolerance/re-strike terms.
        self.hit_history = torch.zeros(n, max(1, cfg.history_steps), NUM_DRUMS, dtype=torch.bool, device=self.device)
        self.start_qpos = self.start_qvel = None
        if cfg.start_qpos is not None and cfg.start_qvel is not None:
            self.robot = env.scene[cfg.entity_name]
            ids, _ = self.robot.find_joints(list(cfg.joint_names), preserve_order=True)
            self.joint_ids = torch.tensor(ids, dtype=torch.long, device=self.device)
            self.start_qpos = torch.tensor(np.asarray(cfg.start_qpos), dtype=torch.float32, device=self.device)
            self.start_qvel = torch.tensor(np.asarray(cfg.start_qvel), dtype=torch.float32, device=self.device)
        # Per song, (TP, FP, FN) of the paper's metric over the song steps played since
        # the last pop_counts(): the training F1, computed as evaluate computes it.
        self.counts = torch.zeros(self.num_songs, 3, device=self.device)

    # ---------------------------------------------------------------- views
    @property
    def command(self) -> torch.Tensor:
        """Contact goals ``[B, (L+1)·6]``: target rows for steps t … t+L."""
        return self.goals(self.lookahead).flatten(1)

    @property
    def segment_last_step(self) -> torch.Tensor:
        """``[B]`` last song step of each env's segment."""
        return self.seg_end_step[self.segment]

    def goals(self, lookahead: int) -> torch.Tensor:
        """``[B, L+1, 6]`` targets of steps t … t+L, zero past the episode's segment end."""
        return F.goal_window(self.targets_padded, self.pad, self.step, lookahead, self.segment_last_step)

    def past_targets(self, window: int) -> torch.Tensor:
        """``[B, 6]`` bool: targets in the steps [t−window, t) of the episode."""
        return F.past_targets(self.targets_padded, self.pad, self.step, self.start_step, window)

    def current_targets(self) -> torch.Tensor:
        """``[B, 6]`` targets D_t of the step being played."""
        return self.goals(0)[:, 0]

    @property
    def phase(self) -> torch.Tensor:
        """``[B]`` progress through the episode's segment in [0, 1]."""
        return F.segment_phase(self.step, self.start_step, self.end_step)

    # --------------------------------------------------------------- updates
    def _resample_command(self, env_ids: torch.Tensor) -> None:
        seg = self.segment[env_ids]
        first, last = self.seg_first[seg], self.seg_last[seg]
        if self.cfg.music_state_init:
            k = first + (torch.rand(len(env_ids), device=self.device) * (last - first + 1).float()).long().clamp(
                max=last - first
            )
        else:
            k = first
        start = self.contact_steps[k] - self.cfg.lead_in_steps
        self.step[env_ids] = start
        self.start_step[env_ids] = start
        self.end_step[env_ids] = self.seg_end_step[seg] + self.cfg.tail_steps
        self.hit_history[env_ids] = False
        if self.start_qpos is not None and self.start_qvel is not None:
            # Runs on the reset path after the reset events, before mjlab's forward().
            i = (start - self.cfg.start_states_step).clamp(0, len(self.start_qpos) - 1)
            self.robot.write_joint_state_to_sim(
                self.start_qpos[i], self.start_qvel[i], joint_ids=self.joint_ids, env_ids=env_ids
            )

    def record_hits(self, drum_hits: torch.Tensor) -> None:
        """Push this step's ``[B, 6]`` hits into the history and the score counts."""
        targets = self.current_targets() > 0
        song = self.seg_song[self.segment]
        # Inside the env's own song (evaluate scores the steps of the song only).
        inside = (self.step >= self.song_first[song]) & (self.step < self.song_end[song])
        self.counts.index_add_(0, song, F.strike_counts(drum_hits, targets, inside).float())
        self.hit_history = torch.roll(self.hit_history, 1, dims=1)
        self.hit_history[:, 0] = drum_hits

    def _update_command(self, env_ids: torch.Tensor | None) -> None:
        if env_ids is None:
            self.step += 1

    def _update_metrics(self) -> None:
        # Training F1 is pooled over all envs (see pop_counts), not a per-episode mean.
        pass

    def pop_counts(self) -> tuple[int, int, int]:
        """(TP, FP, FN) of the paper's metric over all songs since the last call, then reset."""
        tp, fp, fn = (sum(c) for c in zip(*self.pop_song_counts(), strict=True))
        return tp, fp, fn

    def pop_song_counts(self) -> list[tuple[int, int, int]]:
        """Per song, (TP, FP, FN) since the last call, then reset."""
        out = [(int(tp), int(fp), int(fn)) for tp, fp, fn in self.counts.tolist()]
        self.counts.zero_()
        return out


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
