"""Stick assignment: which stick strikes which drum at each contact step.

A Viterbi pass over the chain. The state after a contact step is where each
stick is (the drum it last struck, or "rest") and which sticks struck in
that step; the options of a step are the ways to give its drums to the two
sticks (one drum per stick). Costs:

* travel — distance a stick's tip must move, divided by the time available;
* hurry — per control step a stick has less than it needs from its last drum
  to this one (``min_gap``: the planner's stroke and travel times; without it,
  a re-strike within ``min_restrike_steps`` steps);
* side — a stick playing a drum on the other side of the body (crossing);
* crossed arms — left stick to the right of the right stick in one step;
* skip — per drum left unplayed: a step's drums may go unstruck where the sticks have no time
  for them (a hurried stroke mostly misses and throws the arm off the strikes after it); these
  are reported as skipped;
* rushed — per loud note (``loud``: its velocity and the gap its top lift needs) given to a stick
  without that gap since its last strike, so that a loud note goes to the stick that has time to lift.

Steps asking for more than two drums keep the two that matter most (highest
MIDI velocity, ties in ``PRIORITY`` order) and report the rest as dropped. An
explicit S_i in the chain restricts the options. The Viterbi state also keeps
the step of each stick's last strike (forgotten after ``AssignCosts.memory`` steps), so
each stick's own time between strikes is known.
The costs' values: :class:`~robot_drummer.planner.params.AssignCosts`.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX, NUM_DRUMS
from robot_drummer.planner.params import AssignCosts

REST = NUM_DRUMS  # "no drum yet": the stick is at its rest position
PRIORITY = ("snare", "cymbal1", "tom1", "tom2", "cymbal2", "hihat")
LEFT, RIGHT = 0, 1


@dataclass(frozen=True)
class Strike:
    contact: int  # index into the chain
    step: int
    drum: int
    stick: int  # LEFT / RIGHT
    onset: float = float("nan")  # MIDI onset time (s) of this drum in this contact step
    velocity: float = 0.0  # its target MIDI velocity (the chain's V_i)


@dataclass
class Assignment:
    strikes: list[Strike]
    dropped: list[tuple[int, int]]  # (step, drum) not played (polyphony > 2 or no option)
    skipped: list[tuple[int, int]] = field(default_factory=list)  # (step, drum) left out: no stick in time

    def for_stick(self, stick: int) -> list[Strike]:
        return [s for s in self.strikes if s.stick == stick]

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The assignment as arrays (a cache file's entries, names starting with ``prefix``)."""
        ints = np.array([(s.contact, s.step, s.drum, s.stick) for s in self.strikes], dtype=np.int64).reshape(-1, 4)
        return {
            f"{prefix}strikes": ints,
            f"{prefix}onsets": np.array([s.onset for s in self.strikes], dtype=np.float64),
            f"{prefix}velocities": np.array([s.velocity for s in self.strikes], dtype=np.float64),
            f"{prefix}dropped": np.array(self.dropped, dtype=np.int64).reshape(-1, 2),
            f"{prefix}skipped": np.array(self.skipped, dtype=np.int64).reshape(-1, 2),
        }

    @classmethod
    def from_arrays(cls, f: Mapping[str, np.ndarray], prefix: str) -> Assignment:
        """The inverse of :meth:`to_arrays`."""
        ints, onsets = f[f"{prefix}strikes"].tolist(), f[f"{prefix}onsets"].tolist()
        vel = f[f"{prefix}velocities"].tolist() if f"{prefix}velocities" in f else [0.0] * len(ints)
        strikes = [Strike(c, t, d, s, o, v) for (c, t, d, s), o, v in zip(ints, onsets, vel, strict=True)]
        pairs = [[tuple(x) for x in f[f"{prefix}{k}"].tolist()] for k in ("dropped", "skipped")]
        return cls(strikes, *pairs)


def _keep_two(drums: np.ndarray, velocities: np.ndarray) -> tuple[list[int], list[int]]:
    ids = [int(d) for d in np.flatnonzero(drums)]  # plain ints: reports and cached assignments compare equal
    rank = {DRUM_INDEX[d]: i for i, d in enumerate(PRIORITY)}
    ids.sort(key=lambda d: (-int(velocities[d]), rank[d]))
    return ids[:2], ids[2:]


def _options(drums: list[int], allowed: np.ndarray, skip: bool = False) -> list[tuple[int, int]]:
    """(left drum, right drum) pairs, -1 = that stick does not strike; with ``skip`` also the
    options that leave drums unplayed."""
    any_stick = not allowed.any()

    def ok(stick: int) -> bool:
        return any_stick or bool(allowed[stick])

    opts = []
    if len(drums) == 1:
        d = drums[0]
        if ok(LEFT):
            opts.append((d, -1))
        if ok(RIGHT):
            opts.append((-1, d))
    else:
        for a, b in itertools.permutations(drums, 2):
            opts.append((a, b))
        if skip:
            opts += [o for d in drums for o in _options([d], allowed)]
    if skip:
        opts.append((-1, -1))
    return opts


def _step_options(chain: ContactChain, skip: bool) -> tuple[list, list[list[int]], list[tuple[int, int]]]:
    """Per contact step: its (left, right) options, the drums it plays or skips, and the drops."""
    dropped: list[tuple[int, int]] = []
    steps_opts = []
    steps_keep: list[list[int]] = []  # the drums of each step the assignment plays or skips
    for i in range(len(chain)):
        keep, drop = _keep_two(chain.drums[i], chain.velocities[i])
        dropped += [(int(chain.steps[i]), d) for d in drop]
        opts = _options(keep, chain.sticks[i], skip=skip)
        if not opts:  # S_i allows one stick but two drums remain: play the first only
            dropped += [(int(chain.steps[i]), d) for d in keep[1:]]
            keep = keep[:1]
            opts = _options(keep, chain.sticks[i])
        steps_opts.append(opts)
        steps_keep.append(keep)
    return steps_opts, steps_keep, dropped


@dataclass(frozen=True)
class _Strokes:
    """The per-stroke cost terms that depend only on where a stick is and where it goes."""

    travel: np.ndarray  # [2, 7, 6] costs.travel × tip distance from drum a (6: rest) to drum b
    side: np.ndarray  # [2, 6] costs.side × how far drum b lies across the body's midline
    min_gap: np.ndarray  # [2, 7, 6]

    @classmethod
    def of(cls, costs: AssignCosts, drum_pos: np.ndarray, rest_pos: np.ndarray, min_gap: np.ndarray) -> _Strokes:
        travel = np.zeros((2, NUM_DRUMS + 1, NUM_DRUMS))
        side = np.zeros((2, NUM_DRUMS))
        for stick in (LEFT, RIGHT):
            for cur in range(NUM_DRUMS + 1):
                at = rest_pos[stick] if cur == REST else drum_pos[cur]
                for d in range(NUM_DRUMS):
                    travel[stick, cur, d] = costs.travel * float(np.linalg.norm(at - drum_pos[d]))
            for d in range(NUM_DRUMS):
                y = drum_pos[d, 1]
                side[stick, d] = costs.side * max(0.0, -y if stick == LEFT else y)
        return cls(travel, side, min_gap)


def _viterbi(
    chain, costs: AssignCosts, strokes: _Strokes, drum_y: list[float], steps_opts, steps_keep, loud: tuple[float, int]
) -> list:
    """The Viterbi tables of every contact step: state → (cost, previous state, option)."""
    skip = bool(np.isfinite(costs.skip))
    travel, side, min_gap = strokes.travel.tolist(), strokes.side.tolist(), strokes.min_gap.tolist()
    velocities, (loud_velocity, lift_gap) = chain.velocities.tolist(), loud
    # State: (posL, posR, lastL, lastR) -> (cost, backpointer, option); last = step of that stick's
    # last strike, or NEVER once costs.memory steps have passed (states that differ only there merge).
    never = -(10**9)
    # A read-only Mapping, so that each step's `new` table (backpointers never None) can be assigned to it.
    states: Mapping[tuple, tuple[float, tuple | None, tuple[int, int] | None]] = {
        (REST, REST, never, never): (0.0, None, None)
    }
    history: list[dict[tuple, tuple[float, tuple, tuple[int, int]]]] = []
    for i, opts in enumerate(steps_opts):
        t = int(chain.steps[i])
        new: dict[tuple, tuple[float, tuple, tuple[int, int]]] = {}
        for key, (c0, _, _) in states.items():
            pl, pr, tl, tr = key
            for dl, dr in opts:
                c = c0 + costs.skip * (len(steps_keep[i]) - (dl >= 0) - (dr >= 0)) if skip else c0
                for stick, d, cur, last in ((LEFT, dl, pl, tl), (RIGHT, dr, pr, tr)):
                    if d < 0:
                        continue
                    age = t - last
                    dt = min(age, costs.memory) / chain.fps
                    c += travel[stick][cur][d] / dt * costs.travel_period
                    c += costs.hurry * max(0, min_gap[stick][cur][d] - age)
                    c += side[stick][d]
                    if costs.rushed and age < lift_gap and velocities[i][d] >= loud_velocity:
                        c += costs.rushed
                if dl >= 0 and dr >= 0 and drum_y[dl] < drum_y[dr] - costs.crossed_margin:
                    c += costs.crossed
                nl = t if dl >= 0 else (tl if t - tl < costs.memory else never)
                nr = t if dr >= 0 else (tr if t - tr < costs.memory else never)
                nk = (dl if dl >= 0 else pl, dr if dr >= 0 else pr, nl, nr)
                if nk not in new or c < new[nk][0]:
                    new[nk] = (c, key, (dl, dr))
        history.append(new)
        states = new
    return history


def assign_sticks(
    chain: ContactChain,
    drum_pos: np.ndarray,
    rest_pos: np.ndarray,
    costs: AssignCosts | None = None,
    min_gap: np.ndarray | None = None,
    loud: tuple[float, int] = (128.0, 0),
) -> Assignment:
    """Minimum-cost stick assignment for a chain.

    Args:
        drum_pos: ``[6, 3]`` head centres; rest_pos: ``[2, 3]`` tip positions at rest.
        min_gap: ``[2, 7, 6]`` control steps stick s needs from a strike on drum a (index 6:
            rest) to a strike on drum b; default: ``min_restrike_steps`` for a re-strike, else 1.
        loud: (velocity from which a note is loud, control steps a stick needs since its last strike to
            land one) for ``costs.rushed``; default: no note is loud.
    """
    costs = AssignCosts() if costs is None else costs
    if len(chain) == 0:
        return Assignment([], [], [])
    if min_gap is None:
        min_gap = np.ones((2, NUM_DRUMS + 1, NUM_DRUMS), dtype=int)
        for d in range(NUM_DRUMS):
            min_gap[:, d, d] = costs.min_restrike_steps
    steps_opts, steps_keep, dropped = _step_options(chain, bool(np.isfinite(costs.skip)))
    strokes = _Strokes.of(costs, drum_pos, rest_pos, np.asarray(min_gap, dtype=int))
    history = _viterbi(chain, costs, strokes, drum_pos[:, 1].tolist(), steps_opts, steps_keep, loud)
    # Backtrack.
    last = history[-1]
    key = min(last, key=lambda k: last[k][0])
    strikes: list[Strike] = []
    skipped: list[tuple[int, int]] = []
    for i in range(len(steps_opts) - 1, -1, -1):
        _, prev, (dl, dr) = history[i][key]
        for stick, d in ((LEFT, dl), (RIGHT, dr)):
            if d >= 0:
                strikes.append(
                    Strike(
                        i,
                        int(chain.steps[i]),
                        int(d),
                        stick,
                        float(chain.onset_times[i, d]),
                        float(chain.velocities[i, d]),
                    )
                )
        skipped += [(int(chain.steps[i]), d) for d in steps_keep[i] if d not in (dl, dr)]
        key = prev
    strikes.sort(key=lambda s: (s.step, s.stick))
    return Assignment(strikes, sorted(dropped), sorted(skipped))


# Costs under which the assignment plays as many strikes as the strokes allow: a stroke shorter than
# the stick's min_gap is never tried (it costs more than any number of skips), all else is free.
REACH_COSTS = AssignCosts(travel=0.0, hurry=1e6, side=0.0, crossed=0.0, skip=1.0)


def reach_f1(chain: ContactChain, drum_pos: np.ndarray, rest_pos: np.ndarray, min_gap: np.ndarray) -> float:
    """The best paper-metric F1 two sticks can get on a chain when stick s needs ``min_gap[s, a, b]``
    control steps from a strike on drum a to one on drum b (arguments as :func:`assign_sticks`).

    Every strike played lands in its step and nothing else is struck, so F1 = 2·played / (played +
    targets). Below the two-stick ceiling where a song's strikes follow one another faster than the
    sticks can move between them; as good as ``min_gap`` (the planner's stroke model) is.
    """
    targets = chain.num_hits
    if targets == 0:
        return 1.0
    played = len(assign_sticks(chain, drum_pos, rest_pos, REACH_COSTS, min_gap).strikes)
    return 2 * played / (played + targets)
