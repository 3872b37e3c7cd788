"""Several songs in one training env: the songs laid end to end on one timeline.

A multi-song policy trains on the segments of every song at once. The song
command plays a single chain, so :class:`SongLayout` concatenates the songs'
chains into one, each song after a silent gap long enough that no episode of
one song can see a target of another: an episode starts ``lead_in_steps``
before a contact step of its own song, its contact goals stop at its segment's
end, and its past-target window starts at its own start step. The segments
are cut per song (as for a single song) and shifted onto the timeline, so
music state initialization picks contact steps within the env's own song.

With one song the layout is that song itself (offset 0, no gap): a one-song
env config is exactly what it was before multi-song training existed.

:func:`plan_layout` runs the planner drummer of every song and places its
tables on the timeline as a :class:`LayoutPlan` of plain arrays: the data
residual guidance and planner state initialization read, computed once by the
caller and handed to the env cfg factory.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.segments import Segment
from robot_drummer.planner.cfg import PlannerCfg


@dataclass(frozen=True)
class SongLayout:
    """The songs of one env on one timeline.

    Attributes:
        chains: the songs' own chains.
        offsets: song step 0 of song i is timeline step ``offsets[i]``.
        chain: the concatenated chain the song command plays.
    """

    chains: tuple[ContactChain, ...]
    offsets: tuple[int, ...]
    chain: ContactChain

    @classmethod
    def of(cls, chains: ContactChain | Sequence[ContactChain], gap_steps: int) -> SongLayout:
        chains = (chains,) if isinstance(chains, ContactChain) else tuple(chains)
        if not chains:
            raise ValueError("a song layout needs at least one song")
        if len(chains) == 1:
            return cls(chains, (0,), chains[0])
        fps = chains[0].fps
        if any(c.fps != fps for c in chains):
            raise ValueError("all songs of a multi-song run must have the same control rate")
        offsets, t = [], 0
        for c in chains:
            offsets.append(t)
            t += c.num_steps + gap_steps
        combined = ContactChain(
            np.concatenate([c.steps + o for c, o in zip(chains, offsets, strict=True)]),
            np.concatenate([c.drums for c in chains]),
            np.concatenate([c.velocities for c in chains]),
            np.concatenate([c.sticks for c in chains]),
            fps=fps,
            num_steps=t - gap_steps,
            name="+".join(c.name for c in chains),
            onset_times=np.concatenate([c.onset_times + o / fps for c, o in zip(chains, offsets, strict=True)]),
        )
        return cls(chains, tuple(offsets), combined)

    @property
    def num_songs(self) -> int:
        return len(self.chains)

    def contact_offsets(self) -> list[int]:
        """Index of each song's first contact step in the concatenated chain."""
        return [int(x) for x in np.cumsum([0] + [len(c) for c in self.chains[:-1]])]

    def segments(self, split) -> tuple[list[Segment], list[int]]:
        """(segments on the timeline, song index of each); ``split(chain)`` cuts one song into segments."""
        out, song_of = [], []
        for i, (c, step0, contact0) in enumerate(zip(self.chains, self.offsets, self.contact_offsets(), strict=True)):
            for s in split(c):
                out.append(
                    dataclasses.replace(
                        s,
                        index=len(out),
                        first_contact=s.first_contact + contact0,
                        last_contact=s.last_contact + contact0,
                        start_step=s.start_step + step0,
                        end_step=s.end_step + step0,
                        first_step=s.first_step + step0,
                        last_step=s.last_step + step0,
                    )
                )
                song_of.append(i)
        return out, song_of


@dataclass(frozen=True, eq=False)
class LayoutPlan:
    """The planner drummer's tables on a layout's timeline, as plain arrays (what the env config reads).

    Built by :func:`plan_layout` (which runs the planners); reading it simulates nothing.

    Attributes:
        start_step: the timeline step of row 0.
        table: ``[S, 15]`` actions of timeline steps ``start_step …`` (the gaps: a = 0, the default pose).
        qpos, qvel: ``[S, 15]`` joint positions and velocities of the planners' performances on the
            timeline (the gaps: at rest); None when :func:`plan_layout` was asked for no states.
    """

    start_step: int
    table: np.ndarray
    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = None

    def actions(self) -> np.ndarray:
        """``[S, 15]`` actions of timeline steps ``start_step …``."""
        return self.table

    def action_at(self, steps: np.ndarray) -> np.ndarray:
        """Actions for timeline steps (clamped to the table), ``[B, 15]``."""
        i = np.clip(np.asarray(steps) - self.start_step, 0, len(self.table) - 1)
        return self.table[i]

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """``[S, 15]`` joint positions and velocities of the performances on the timeline."""
        if self.qpos is None or self.qvel is None:
            raise ValueError("this plan has no states: compute it with plan_layout(..., states=True)")
        return self.qpos, self.qvel


def plan_layout(layout: SongLayout, cfg: PlannerCfg, states: bool = False, progress: bool = False) -> LayoutPlan:
    """The planner drummer of every song (one plan per song, on its default window), placed on the timeline.

    This is where the planner runs (its set-up can take minutes on a long song); ``states``: also
    replay each table from rest for the performance's states (planner state initialization).
    ``progress``: the planners' set-up bars.
    """
    # Imported here: planner.plan imports the simulator (mjlab), whose entry point imports this module.
    from robot_drummer.planner.plan import Planner

    plans = [Planner(c, cfg, progress=progress) for c in layout.chains]
    starts = [p.start_step + o for p, o in zip(plans, layout.offsets, strict=True)]
    start = min(starts)
    table = _place([p.actions() for p in plans], starts, start, np.zeros(plans[0].actions().shape[1]))
    if not states:
        return LayoutPlan(start, table)
    performances = [p.states() for p in plans]
    rest = performances[0][0][0]  # every performance starts at rest
    qpos = _place([q for q, _ in performances], starts, start, rest)
    qvel = _place([v for _, v in performances], starts, start, np.zeros_like(rest))
    return LayoutPlan(start, table, qpos, qvel)


def _place(tables: list[np.ndarray], starts: list[int], start_step: int, fill: np.ndarray) -> np.ndarray:
    """One ``[S, …]`` table of timeline steps ``start_step …`` from per-song tables whose row 0 is
    timeline step ``starts[i]``; steps no song covers hold ``fill``."""
    if len(tables) == 1:
        return tables[0]
    ends = [s + len(t) for s, t in zip(starts, tables, strict=True)]
    out = np.tile(fill, (max(ends) - start_step, 1)).astype(np.float64)
    for s, t in zip(starts, tables, strict=True):
        out[s - start_step : s - start_step + len(t)] = t
    return out


def song_gap_steps(lead_in: int, tail: int, lookahead: int, tolerance: int, history: int) -> int:
    """Silent steps between two songs: more than any window an episode looks back or ahead through."""
    return lead_in + tail + lookahead + tolerance + history + 1
