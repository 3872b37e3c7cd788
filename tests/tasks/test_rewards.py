"""Reward math of the paper's table on hand-made hit/target arrays (the pure functions, no simulation)."""

import pytest
import torch

from robot_drummer.functional import mdp as F


def row(*drums):
    r = [0.0] * 6
    for d in drums:
        r[d] = 1.0
    return r


TARGETS = torch.tensor([row(), row(0, 3), row(), row(0, 1, 4), row()])  # step 1: snare+hihat, step 3: polyphonic
PAD = 0


def window(step, tolerance, last=4):
    step = torch.tensor(step)
    return F.targets_within(TARGETS, PAD, step, torch.zeros_like(step), torch.full_like(step, last), tolerance)


def hits(*rows):
    return torch.tensor(rows) > 0


def test_correct_wrong_missed_exact_step():
    t = window([1, 1, 3, 0], 0)
    h = hits(row(0, 3), row(0, 2), row(1), row(5))  # perfect, half + wrong, 1 of 3, hit on an empty step
    assert F.correct_strikes(h, t).tolist() == [2, 1, 1, 0]
    assert F.wrong_strikes(h, t).tolist() == [0, 1, 0, 1]
    assert F.missed_strikes(h, t).tolist() == [0, 1, 2, 0]


def test_tolerance_credits_one_step_early_and_late_hits():
    h = hits(row(0), row(0))  # snare one step before step 1 / one step after
    assert F.correct_strikes(h, window([0, 2], 0)).tolist() == [0, 0]
    assert F.correct_strikes(h, window([0, 2], 1)).tolist() == [1, 1]
    assert F.wrong_strikes(h, window([0, 2], 1)).tolist() == [0, 0]


def test_targets_past_the_segment_end_are_not_goals():
    assert window([2], 1, last=2).tolist() == [row(0, 3)]  # step 3 is outside the segment: only step 1 counts
    assert window([2], 1, last=4)[0, 4]  # inside it, the cymbal of step 3 does


def test_missed_with_tolerance_is_judged_late():
    hist = torch.zeros(1, 8, 6, dtype=torch.bool)
    hist[0, 0, 0] = True  # snare hit in the previous step (step 1)
    step = torch.tensor([2])
    # Step 1 asked for snare + hihat; the snare came, the hihat did not.
    assert F.missed_late(TARGETS, PAD, step, torch.zeros_like(step), hits(row()), hist, 1).tolist() == [1]


def test_proximity_only_when_targets_and_nearest_drum():
    drums = torch.tensor([[[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [2.0, 0, 0], [0, 2.0, 0], [0, 0, 2.0]]] * 2)
    tips = torch.tensor([[[0.0, 0, 0], [1.0, 0, 0]]] * 2)
    # Step 1 targets snare (1,0,0) and hihat (2,0,0): left tip 1.0 from snare, right tip on the snare.
    assert F.proximity(tips, drums, window([1, 0], 0)).tolist() == pytest.approx([1.0, 0.0])


def test_restrike_counts_repeat_within_window():
    hist = torch.zeros(2, 8, 6, dtype=torch.bool)
    hist[0, 1, 3] = True  # hihat two steps ago
    hist[1, 5, 3] = True  # hihat six steps ago
    assert F.restrikes(hits(row(3), row(3)), hist, window=3).tolist() == [1, 0]


def test_strike_counts_ignore_steps_outside_the_song():
    h = hits(row(0, 1), row(0))
    t = hits(row(0, 3), row(0))
    counts = F.strike_counts(h, t, torch.tensor([True, False]))
    assert counts.tolist() == [[1, 1, 1], [0, 0, 0]]
