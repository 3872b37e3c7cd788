"""Temporal decomposition of a chain into M segments (paper, eq. 3).

Segment m holds contact steps ``C_i`` with ``(m-1)·P < i <= m·P``. With N not
divisible by M, the first ``N mod M`` segments get one contact step more, so
sizes differ by at most one.

Each segment also owns a control-step range ``[start_step, end_step)``; the
ranges tile the song: segment m starts right after the last contact step of
segment m-1 (segment 1 at step 0) and the last segment ends at the song end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robot_drummer.music.chain import ContactChain


@dataclass(frozen=True)
class Segment:
    """One training segment of a chain.

    Attributes:
        index: segment number m, from 0.
        first_contact, last_contact: contact-step indices (inclusive) in the chain.
        start_step, end_step: control-step range ``[start, end)`` it covers.
        first_step, last_step: control steps of its first and last contact step.
    """

    index: int
    first_contact: int
    last_contact: int
    start_step: int
    end_step: int
    first_step: int
    last_step: int

    @property
    def num_contacts(self) -> int:
        return self.last_contact - self.first_contact + 1


def num_segments_for(
    chain: ContactChain,
    num_segments: int | None = None,
    contacts_per_segment: int | None = None,
    segment_seconds: float | None = None,
) -> int:
    """M from exactly one of: M itself, P (contact steps per segment), or seconds."""
    given = [x is not None for x in (num_segments, contacts_per_segment, segment_seconds)]
    if sum(given) != 1:
        raise ValueError("give exactly one of num_segments, contacts_per_segment, segment_seconds")
    n = len(chain)
    if n == 0:
        raise ValueError("cannot segment an empty chain")
    if num_segments is not None:
        if num_segments < 1:
            raise ValueError("num_segments must be >= 1")
        m = num_segments
    elif contacts_per_segment is not None:
        if contacts_per_segment < 1:
            raise ValueError("contacts_per_segment must be >= 1")
        m = math.ceil(n / contacts_per_segment)
    else:
        if segment_seconds is None or segment_seconds <= 0:
            raise ValueError("segment_seconds must be positive")
        span = (chain.steps[-1] - chain.steps[0] + 1) / chain.fps
        m = max(1, round(span / segment_seconds))
    return max(1, min(m, n))


def segment_chain(
    chain: ContactChain,
    num_segments: int | None = None,
    contacts_per_segment: int | None = None,
    segment_seconds: float | None = None,
) -> list[Segment]:
    """Split ``chain`` into segments; see module docstring for the rule."""
    m = num_segments_for(chain, num_segments, contacts_per_segment, segment_seconds)
    n = len(chain)
    sizes = np.full(m, n // m)
    sizes[: n % m] += 1
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    segments = []
    for k in range(m):
        first, last = int(bounds[k]), int(bounds[k + 1] - 1)
        start = 0 if k == 0 else int(chain.steps[bounds[k] - 1]) + 1
        end = chain.num_steps if k == m - 1 else int(chain.steps[last]) + 1
        segments.append(
            Segment(
                index=k,
                first_contact=first,
                last_contact=last,
                start_step=start,
                end_step=end,
                first_step=int(chain.steps[first]),
                last_step=int(chain.steps[last]),
            )
        )
    return segments
