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
  are reported as skipped.

Steps asking for more than two drums keep the two that matter most (highest
MIDI velocity, ties in ``PRIORITY`` order) and report the rest as dropped. An
explicit S_i in the chain restricts the options. The Viterbi state also keeps
the step of each stick's last strike (forgotten after ``MEMORY`` steps), so
each stick's own time between strikes is known.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX, NUM_DRUMS

REST = NUM_DRUMS  # "no drum yet": the stick is at its rest position
PRIORITY = ("snare", "cymbal1", "tom1", "tom2", "cymbal2", "hihat")
MEMORY = 24  # control steps after which a stick's last strike no longer constrains the next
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
    skipped: list[tuple[int, int]] = field(default_factory=list)  # (step, drum) left out: no stick in time

    def for_stick(self, stick: int) -> list[Strike]:
        return [s for s in self.strikes if s.stick == stick]


@dataclass(frozen=True)
class AssignCosts:
    travel: float = 1.0
    hurry: float = 2.0  # per control step short of the stick's min_gap
    min_restrike_steps: int = 5  # the min_gap of a re-strike when none is given
    side: float = 2.0
    crossed: float = 3.0
    # Per drum of a step left unplayed (inf: every kept drum is struck). A strike a stick has no time
    # for mostly misses and throws the arm off the next ones. Measured (closed-loop F1 before the
    # repair pass, mean over 7 built-ins and the 4 files in ../shared/midi): inf 0.810, 4 0.870,
    # 2.5 0.877, 1.5 0.876 (GMD funk 0.361 → 0.769, five-four 0.459 → 0.776 at 2.5).
    skip: float = 2.5


def _keep_two(drums: np.ndarray, velocities: np.ndarray) -> tuple[list[int], list[int]]:
    ids = list(np.flatnonzero(drums))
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


def assign_sticks(
    chain: ContactChain,
    drum_pos: np.ndarray,
    rest_pos: np.ndarray,
    costs: AssignCosts = AssignCosts(),
    min_gap: np.ndarray | None = None,
) -> Assignment:
    """Minimum-cost stick assignment for a chain.

    Args:
        drum_pos: ``[6, 3]`` head centres; rest_pos: ``[2, 3]`` tip positions at rest.
        min_gap: ``[2, 7, 6]`` control steps stick s needs from a strike on drum a (index 6:
            rest) to a strike on drum b; default: ``min_restrike_steps`` for a re-strike, else 1.
    """
    if len(chain) == 0:
        return Assignment([], [], [])
    if min_gap is None:
        min_gap = np.ones((2, NUM_DRUMS + 1, NUM_DRUMS), dtype=int)
        for d in range(NUM_DRUMS):
            min_gap[:, d, d] = costs.min_restrike_steps
    pos = np.concatenate([drum_pos, np.zeros((1, 3))])  # REST filled per stick below
    dropped: list[tuple[int, int]] = []
    steps_opts = []
    steps_keep: list[list[int]] = []  # the drums of each step the assignment plays or skips
    skip = bool(np.isfinite(costs.skip))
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

    def where(stick: int, d: int) -> np.ndarray:
        return rest_pos[stick] if d == REST else pos[d]

    def side_cost(stick: int, d: int) -> float:
        y = drum_pos[d, 1]
        return costs.side * max(0.0, -y if stick == LEFT else y)

    # State: (posL, posR, lastL, lastR) -> (cost, backpointer, option); last = step of that stick's
    # last strike, or NEVER once MEMORY steps have passed (states that differ only there merge).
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
                    dt = min(age, MEMORY) / chain.fps
                    c += costs.travel * float(np.linalg.norm(where(stick, cur) - pos[d])) / dt * 0.02
                    c += costs.hurry * max(0, int(min_gap[stick, cur, d]) - age)
                    c += side_cost(stick, d)
                if dl >= 0 and dr >= 0 and drum_pos[dl, 1] < drum_pos[dr, 1] - 0.05:
                    c += costs.crossed
                nl = t if dl >= 0 else (tl if t - tl < MEMORY else never)
                nr = t if dr >= 0 else (tr if t - tr < MEMORY else never)
                nk = (dl if dl >= 0 else pl, dr if dr >= 0 else pr, nl, nr)
                if nk not in new or c < new[nk][0]:
                    new[nk] = (c, key, (dl, dr))
        history.append(new)
        states = new
    # Backtrack.
    key = min(states, key=lambda k: states[k][0])
    strikes: list[Strike] = []
    skipped: list[tuple[int, int]] = []
    for i in range(len(steps_opts) - 1, -1, -1):
        _, prev, (dl, dr) = history[i][key]
        for stick, d in ((LEFT, dl), (RIGHT, dr)):
            if d >= 0:
                strikes.append(Strike(i, int(chain.steps[i]), int(d), stick, float(chain.onset_times[i, d])))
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
