"""Song complexity features (paper, Sec. "Quantifying Rhythmic and Spatial Complexity").

Each feature is a pure function with the definition made exact:

* ``npvi(intervals)`` — nPVI = 100/(m−1) · Σ_k |d_k − d_{k+1}| / ((d_k + d_{k+1})/2)
  over the m inter-onset intervals d_k; 0 when m < 2.
* ``normalized_entropy(counts)`` — Shannon entropy of the hit distribution over
  the drums that are used, divided by log(#used) so it lies in [0, 1]
  (0 for one drum or none).
* ``polyphony_percent(chain)`` — % of contact steps that ask for more than two drums.

Inter-onset intervals are taken between successive *contact steps* of the
chain (simultaneous hits are one step), in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_drummer.music.chain import ContactChain


def npvi(intervals) -> float:
    """Normalized pairwise variability index of a sequence of positive intervals."""
    d = np.asarray(intervals, dtype=np.float64).reshape(-1)
    if np.any(d <= 0) or not np.all(np.isfinite(d)):
        raise ValueError("intervals must be positive and finite")
    if d.shape[0] < 2:
        return 0.0
    pair = np.abs(d[:-1] - d[1:]) / ((d[:-1] + d[1:]) / 2.0)
    return float(100.0 * pair.mean())


def normalized_entropy(counts) -> float:
    """Shannon entropy of ``counts`` over its non-zero entries, in [0, 1]."""
    c = np.asarray(counts, dtype=np.float64).reshape(-1)
    if np.any(c < 0):
        raise ValueError("counts must be non-negative")
    c = c[c > 0]
    if c.shape[0] <= 1:
        return 0.0
    p = c / c.sum()
    return float(-(p * np.log(p)).sum() / np.log(c.shape[0]))


def polyphony_percent(chain: ContactChain) -> float:
    """Percentage of contact steps that request more than two drums at once."""
    if len(chain) == 0:
        return 0.0
    return float(100.0 * np.mean(chain.drums.sum(axis=1) > 2))


def inter_onset_intervals(chain: ContactChain) -> np.ndarray:
    """Seconds between successive contact steps, ``[N-1]``."""
    return np.diff(chain.steps) / chain.fps


@dataclass(frozen=True)
class ChainFeatures:
    drums: int
    entropy: float
    npvi: float
    polyphony: float
    hits: int
    contact_steps: int
    hits_per_drum: dict[str, int]


def chain_features(chain: ContactChain) -> ChainFeatures:
    """All chain-level features of the paper's Table I (BPM comes from the MIDI file)."""
    per_drum = chain.hits_per_drum
    counts = np.array(list(per_drum.values()))
    ioi = inter_onset_intervals(chain)
    return ChainFeatures(
        drums=int((counts > 0).sum()),
        entropy=normalized_entropy(counts),
        npvi=npvi(ioi) if ioi.size else 0.0,
        polyphony=polyphony_percent(chain),
        hits=chain.num_hits,
        contact_steps=len(chain),
        hits_per_drum=per_drum,
    )
