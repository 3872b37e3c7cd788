"""Where each environment is in the score: the song state every training backend shares.

:class:`SongTimeline` holds, per env, the song step it is about to play, its
episode's segment, start and end, the recent hits and the per-song score
counts, and implements the episode logic of the paper: temporal decomposition
(envs spread evenly over the M segments), music state initialization (an
episode starts ``lead_in_steps`` before a random contact step of its segment,
or the segment's first one without it), planner state initialization (the
robot starts in the planner's state at that step) and the per-song training
score. mjlab's song command (:class:`~robot_drummer.tasks.drumming.mdp.commands.SongCommand`)
and the native env (:class:`~robot_drummer.native.env.NativeTrainEnv`, training and play)
are both a SongTimeline, set up from the same :class:`SongCfg` (built by
:func:`robot_drummer.mdp.episode.song_cfg`), so both backends sample, advance and
score episodes by this one code.

Advancing: every env step ends with :meth:`advance`, which moves each env one
song step on — except the envs whose episode began in this step (an auto-reset),
which start playing their first step next. This module imports no simulator.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from robot_drummer.functional import mdp as F
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import NUM_DRUMS
from robot_drummer.music.segments import Segment


@dataclass(kw_only=True)
class SongCfg:
    """The song state's configuration, as plain data (the chain and segments too).

    mjlab's song command config is this plus mjlab's own fields; the native env reads it as it is.
    """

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
    # Planner state initialization (None: the default pose): joint positions and velocities
    # [S, J] of timeline steps start_states_step … for the joints joint_names.
    start_qpos: np.ndarray | None = None
    start_qvel: np.ndarray | None = None
    start_states_step: int = 0
    joint_names: tuple[str, ...] = ()
    # The stick schedule (TaskOptions.observe_sticks; None: not shown): [T, 2·6] target rows per stick.
    stick_targets: np.ndarray | None = None
    # The planner's performance for the tracking observation (TaskOptions.observe_tracking; None: not
    # shown): joint positions [S, J] at the start of timeline steps track_step …
    track_qpos: np.ndarray | None = None
    track_step: int = 0

    def fields(self) -> dict[str, Any]:
        """The fields by name (no copies: the arrays are shared)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(SongCfg)}


class SongTimeline:
    """The song state of ``num_envs`` envs (a mixin: :meth:`setup_song` initializes it).

    ``cfg`` is a :class:`SongCfg` (or mjlab's song command config, which has its fields).
    """

    def setup_song(self, cfg: Any, num_envs: int, device: str | torch.device) -> None:
        chain = ContactChain.from_dict(cfg.chain)
        segs = [Segment(**s) for s in cfg.segments]
        dev = self.song_device = torch.device(device)

        def longs(xs) -> torch.Tensor:
            return torch.tensor(list(xs), dtype=torch.long, device=dev)

        self.num_segments = len(segs)
        self.lookahead = cfg.lookahead_steps
        self.lead_in_steps = cfg.lead_in_steps
        self.tail_steps = cfg.tail_steps
        self.music_state_init = cfg.music_state_init
        # Targets padded on both sides so any window lookup is in range.
        self.pad = cfg.lead_in_steps + 1
        targets = torch.tensor(chain.targets, dtype=torch.float32, device=dev)
        pad_after = cfg.lookahead_steps + cfg.tail_steps + cfg.tolerance_steps + 2
        self.targets_padded = F.pad_targets(targets, self.pad, pad_after)
        # Target MIDI velocities / 127 on the same rows (TaskOptions.observe_velocity, the velocity reward).
        velocities = torch.tensor(chain.dense_velocities / 127.0, dtype=torch.float32, device=dev)
        self.velocities_padded = F.pad_targets(velocities, self.pad, pad_after)
        self.sticks_padded = None
        if cfg.stick_targets is not None:
            sticks = torch.tensor(np.asarray(cfg.stick_targets), dtype=torch.float32, device=dev)
            self.sticks_padded = F.pad_targets(sticks, self.pad, pad_after)
        self.song_steps = chain.num_steps
        self.contact_steps = longs(chain.steps)
        self.seg_first = longs(s.first_contact for s in segs)
        self.seg_last = longs(s.last_contact for s in segs)
        self.seg_start_step = longs(s.first_step for s in segs)
        self.seg_end_step = longs(s.last_step for s in segs)
        # Songs on the timeline (one song: the whole chain, from step 0).
        self.song_names = list(cfg.song_names) or [chain.name or "song"]
        self.num_songs = len(self.song_names)
        self.seg_song = longs(cfg.segment_song or [0] * len(segs))
        self.song_first = longs(cfg.song_first_step or [0])
        self.song_end = self.song_first + longs(cfg.song_num_steps or [chain.num_steps])
        n = num_envs
        self.segment = torch.arange(n, device=dev) % self.num_segments
        self.step = torch.zeros(n, dtype=torch.long, device=dev)
        self.start_step = torch.zeros(n, dtype=torch.long, device=dev)
        self.end_step = torch.zeros(n, dtype=torch.long, device=dev)
        self.fresh = torch.zeros(n, dtype=torch.bool, device=dev)  # episode began in this env step
        # Recent hits [B, H, 6] (index 0 = previous step) for tolerance/re-strike terms.
        self.hit_history = torch.zeros(n, max(1, cfg.history_steps), NUM_DRUMS, dtype=torch.bool, device=dev)
        self.start_qpos = self.start_qvel = None
        self.start_states_step = cfg.start_states_step
        if cfg.start_qpos is not None and cfg.start_qvel is not None:
            self.start_qpos = torch.tensor(np.asarray(cfg.start_qpos), dtype=torch.float32, device=dev)
            self.start_qvel = torch.tensor(np.asarray(cfg.start_qvel), dtype=torch.float32, device=dev)
        self.track_step = cfg.track_step
        self.track_qpos = None
        if cfg.track_qpos is not None:
            self.track_qpos = torch.tensor(np.asarray(cfg.track_qpos), dtype=torch.float32, device=dev)
        # Per song, (TP, FP, FN) of the paper's metric over the song steps played since
        # the last pop_counts(): the training F1, computed as evaluate computes it.
        self.counts = torch.zeros(self.num_songs, 3, device=dev)

    # ---------------------------------------------------------------- views
    @property
    def command(self) -> torch.Tensor:
        """Contact goals ``[B, (L+1)·6]``: target rows for steps t … t+L."""
        return self.goals(self.lookahead).flatten(1)

    @property
    def velocity_goals(self) -> torch.Tensor:
        """Target velocities / 127 of the contact goals ``[B, (L+1)·6]`` (0 where no strike)."""
        return F.goal_window(
            self.velocities_padded, self.pad, self.step, self.lookahead, self.segment_last_step
        ).flatten(1)

    @property
    def stick_goals(self) -> torch.Tensor:
        """The contact goals split by the stick the schedule gives them ``[B, (L+1)·2·6]``."""
        if self.sticks_padded is None:
            raise ValueError("the stick schedule is shown with TaskOptions.observe_sticks")
        return F.goal_window(self.sticks_padded, self.pad, self.step, self.lookahead, self.segment_last_step).flatten(1)

    def current_velocities(self) -> torch.Tensor:
        """``[B, 6]`` target velocities / 127 of the step being played."""
        return F.goal_window(self.velocities_padded, self.pad, self.step, 0, self.segment_last_step)[:, 0]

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

    def targets_within(self, tolerance: int) -> torch.Tensor:
        """``[B, 6]`` bool: targets of the steps [t−τ, t+τ] (inside the episode's segment)."""
        return F.targets_within(
            self.targets_padded, self.pad, self.step, self.start_step, self.segment_last_step, tolerance
        )

    def missed(self, hits: torch.Tensor, tolerance: int) -> torch.Tensor:
        """``[B]`` targets missed by this step's ``hits [B, 6]`` (τ > 0: judged τ steps late)."""
        if tolerance == 0:
            return F.missed_strikes(hits, self.current_targets() > 0)
        return F.missed_late(
            self.targets_padded, self.pad, self.step, self.start_step, hits, self.hit_history, tolerance
        )

    @property
    def phase(self) -> torch.Tensor:
        """``[B]`` progress through the episode's segment in [0, 1]."""
        return F.segment_phase(self.step, self.start_step, self.end_step)

    @property
    def done(self) -> torch.Tensor:
        """``[B]`` bool: the episode has played its segment and tail."""
        return self.step >= self.end_step

    # --------------------------------------------------------------- updates
    def sample_starts(self, env_ids: torch.Tensor) -> torch.Tensor:
        """``[len(env_ids)]`` first song step of a new episode of each env (music state initialization)."""
        seg = self.segment[env_ids]
        first, last = self.seg_first[seg], self.seg_last[seg]
        if self.music_state_init:
            u = torch.rand(len(env_ids), device=self.song_device)
            k = first + (u * (last - first + 1).float()).long().clamp(max=last - first)
        else:
            k = first
        return self.contact_steps[k] - self.lead_in_steps

    def begin_episodes(self, env_ids: torch.Tensor, start: torch.Tensor) -> None:
        """The envs ``env_ids`` start a new episode at song step ``start``."""
        self.step[env_ids] = start
        self.start_step[env_ids] = start
        self.end_step[env_ids] = self.seg_end_step[self.segment[env_ids]] + self.tail_steps
        self.hit_history[env_ids] = False
        self.fresh[env_ids] = True

    def tracking(self, joint_pos: torch.Tensor, frames: int) -> torch.Tensor:
        """``[B, frames·J]``: q − q_plan(t − j) for j = frames − 1 … 0 (oldest first), q_plan(s) the planner's
        performance at the start of step s (held at its ends). On time the last frame is near 0; a world k
        steps late is nearest the plan k frames back."""
        if self.track_qpos is None:
            raise ValueError("this song state has no planner performance (SongCfg.track_qpos)")
        last = len(self.track_qpos) - 1
        rows = [self.track_qpos[(self.step - j - self.track_step).clamp(0, last)] for j in range(frames - 1, -1, -1)]
        return torch.cat([joint_pos - r for r in rows], dim=-1)

    def start_state(self, start: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor] | None:
        """Planner state initialization: (qpos, qvel) ``[n, J]`` of the planner's performance at ``start``."""
        if self.start_qpos is None or self.start_qvel is None:
            return None
        i = (start - self.start_states_step).clamp(0, len(self.start_qpos) - 1)
        return self.start_qpos[i], self.start_qvel[i]

    def advance(self, env_ids: torch.Tensor | None = None) -> None:
        """End of an env step: every env moves on one song step but those whose episode began in it.

        ``env_ids`` (a reset outside stepping): those envs start at their first step; nothing moves.
        """
        if env_ids is None:
            self.step += (~self.fresh).long()
            self.fresh.zero_()
        else:
            self.fresh[env_ids] = False

    def record_hits(self, drum_hits: torch.Tensor) -> None:
        """Push this step's ``[B, 6]`` hits into the history and the score counts."""
        targets = self.current_targets() > 0
        song = self.seg_song[self.segment]
        # Inside the env's own song (evaluate scores the steps of the song only).
        inside = (self.step >= self.song_first[song]) & (self.step < self.song_end[song])
        self.counts.index_add_(0, song, F.strike_counts(drum_hits, targets, inside).float())
        self.hit_history = torch.roll(self.hit_history, 1, dims=1)
        self.hit_history[:, 0] = drum_hits

    def pop_counts(self) -> tuple[int, int, int]:
        """(TP, FP, FN) of the paper's metric over all songs since the last call, then reset."""
        tp, fp, fn = (sum(c) for c in zip(*self.pop_song_counts(), strict=True))
        return tp, fp, fn

    def pop_song_counts(self) -> list[tuple[int, int, int]]:
        """Per song, (TP, FP, FN) since the last call, then reset."""
        out = [(int(tp), int(fp), int(fn)) for tp, fp, fn in self.counts.tolist()]
        self.counts.zero_()
        return out
