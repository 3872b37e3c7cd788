"""Stick assignment: which stick strikes which drum at each contact step.

A Viterbi pass over the chain. The state after a contact step is where each
stick is (the drum it last struck, or "rest") and which sticks struck in
that step; the options of a step are the ways to give its drums to the two
sticks (one drum per stick). Costs:

* travel — distance a stick's tip must move, divided by the time available;
* re-strike — a stick striking again within ``min_restrike_steps`` steps;
* side — a stick playing a drum on the other side of the body (crossing);
* crossed arms — left stick to the right of the right stick in one step.

Steps asking for more than two drums keep the two that matter most (highest
MIDI velocity, ties in ``PRIORITY`` order) and report the rest as dropped. An
explicit S_i in the chain restricts the options.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX, NUM_DRUMS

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


@dataclass
class Assignment:
    strikes: list[Strike]
    dropped: list[tuple[int, int]]  # (step, drum) not played (polyphony > 2 or no option)

    def for_stick(self, stick: int) -> list[Strike]:
        return [s for s in self.strikes if s.stick == stick]


@dataclass(frozen=True)
class AssignCosts:
    travel: float = 1.0
    restrike: float = 5.0
    min_restrike_steps: int = 5
    side: float = 2.0
    crossed: float = 3.0


def _keep_two(drums: np.ndarray, velocities: np.ndarray) -> tuple[list[int], list[int]]:
    ids = list(np.flatnonzero(drums))
    rank = {DRUM_INDEX[d]: i for i, d in enumerate(PRIORITY)}
    ids.sort(key=lambda d: (-int(velocities[d]), rank[d]))
    return ids[:2], ids[2:]


def _options(drums: list[int], allowed: np.ndarray) -> list[tuple[int, int]]:
    """(left drum, right drum) pairs, -1 = that stick does not strike."""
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
    return opts


def assign_sticks(
    chain: ContactChain,
    drum_pos: np.ndarray,
    rest_pos: np.ndarray,
    costs: AssignCosts = AssignCosts(),
) -> Assignment:
    """Minimum-cost stick assignment for a chain.

    Args:
        drum_pos: ``[6, 3]`` head centres; rest_pos: ``[2, 3]`` tip positions at rest.
    """
    if len(chain) == 0:
        return Assignment([], [])
    pos = np.concatenate([drum_pos, np.zeros((1, 3))])  # REST filled per stick below
    dropped: list[tuple[int, int]] = []
    steps_opts = []
    for i in range(len(chain)):
        keep, drop = _keep_two(chain.drums[i], chain.velocities[i])
        dropped += [(int(chain.steps[i]), d) for d in drop]
        opts = _options(keep, chain.sticks[i])
        if not opts:  # S_i allows one stick but two drums remain: play the first only
            opts = _options(keep[:1], chain.sticks[i])
            dropped += [(int(chain.steps[i]), d) for d in keep[1:]]
        steps_opts.append(opts)

    def where(stick: int, d: int) -> np.ndarray:
        return rest_pos[stick] if d == REST else pos[d]

    def side_cost(stick: int, d: int) -> float:
        y = drum_pos[d, 1]
        return costs.side * max(0.0, -y if stick == LEFT else y)

    # State: (posL, posR, usedL, usedR) -> (cost, backpointer)
    # A read-only Mapping, so that each step's `new` table (backpointers never None) can be assigned to it.
    states: Mapping[tuple, tuple[float, tuple | None, tuple[int, int] | None]] = {(REST, REST, 0, 0): (0.0, None, None)}
    history: list[dict[tuple, tuple[float, tuple, tuple[int, int]]]] = []
    prev_step = None
    for i, opts in enumerate(steps_opts):
        gap = 1e9 if prev_step is None else int(chain.steps[i]) - prev_step
        new: dict[tuple, tuple[float, tuple, tuple[int, int]]] = {}
        for key, (c0, _, _) in states.items():
            pl, pr, ul, ur = key
            for dl, dr in opts:
                c = c0
                for stick, d, cur, used in ((LEFT, dl, pl, ul), (RIGHT, dr, pr, ur)):
                    if d < 0:
                        continue
                    dt = max(gap, 1) / chain.fps
                    c += costs.travel * float(np.linalg.norm(where(stick, cur) - pos[d])) / max(dt, 0.02) * 0.02
                    if used and gap < costs.min_restrike_steps:
                        c += costs.restrike
                    c += side_cost(stick, d)
                if dl >= 0 and dr >= 0 and drum_pos[dl, 1] < drum_pos[dr, 1] - 0.05:
                    c += costs.crossed
                nk = (dl if dl >= 0 else pl, dr if dr >= 0 else pr, int(dl >= 0), int(dr >= 0))
                if nk not in new or c < new[nk][0]:
                    new[nk] = (c, key, (dl, dr))
        history.append(new)
        states = new
        prev_step = int(chain.steps[i])
    # Backtrack.
    key = min(states, key=lambda k: states[k][0])
    strikes: list[Strike] = []
    for i in range(len(steps_opts) - 1, -1, -1):
        _, prev, (dl, dr) = history[i][key]
        for stick, d in ((LEFT, dl), (RIGHT, dr)):
            if d >= 0:
                strikes.append(Strike(i, int(chain.steps[i]), int(d), stick, float(chain.onset_times[i, d])))
        key = prev
    strikes.sort(key=lambda s: (s.step, s.stick))
    return Assignment(strikes, sorted(dropped))
