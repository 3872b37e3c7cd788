"""Reward terms on hand-made hit/target tensors (no simulation)."""

from types import SimpleNamespace

import pytest
import torch

from robot_drummer.task import mdp


class FakeSong:
    """Just what the reward terms read from the song command."""

    def __init__(self, targets, step, history=None):
        self.targets_padded = torch.tensor(targets, dtype=torch.float32)  # [T, 6], pad = 0
        self.pad = 0
        self.step = torch.tensor(step)
        self.start_step = torch.zeros_like(self.step)
        self.hit_history = history if history is not None else torch.zeros(len(step), 8, 6, dtype=torch.bool)

    def goals(self, lookahead):
        idx = self.step[:, None] + torch.arange(lookahead + 1)[None]
        return self.targets_padded[idx.clamp(0, len(self.targets_padded) - 1)]

    def current_targets(self):
        return self.goals(0)[:, 0]


def fake_env(song, hits, tips=None, drums=None):
    hit_data = SimpleNamespace(drum_hits=torch.tensor(hits, dtype=torch.bool))
    scene = {"drum_hits": SimpleNamespace(data=hit_data)}
    if tips is not None:
        scene["robot"] = SimpleNamespace(data=SimpleNamespace(site_pos_w=torch.tensor(tips, dtype=torch.float32)))
        scene["kit"] = SimpleNamespace(data=SimpleNamespace(body_link_pos_w=torch.tensor(drums, dtype=torch.float32)))
    env = SimpleNamespace(scene=scene, command_manager=SimpleNamespace(get_term=lambda name: song))
    env.tip_site_ids = [0, 1]
    env.drum_body_ids = [0, 1, 2, 3, 4, 5]
    return env


def row(*drums):
    r = [0.0] * 6
    for d in drums:
        r[d] = 1.0
    return r


TARGETS = [row(), row(0, 3), row(), row(0, 1, 4), row()]  # step 1: snare+hihat, step 3: polyphonic


def test_correct_wrong_missed_exact_step():
    song = FakeSong(TARGETS, step=[1, 1, 3, 0])
    hits = [row(0, 3), row(0, 2), row(1), row(5)]  # perfect, half + wrong, 1 of 3, hit on an empty step
    env = fake_env(song, hits)
    assert mdp.correct_strikes(env).tolist() == [2, 1, 1, 0]
    assert mdp.wrong_strikes(env).tolist() == [0, 1, 0, 1]
    assert mdp.missed_strikes(env).tolist() == [0, 1, 2, 0]


def test_tolerance_credits_one_step_early_hit():
    song = FakeSong(TARGETS, step=[0, 2])  # one step before step 1 / one after
    env = fake_env(song, [row(0), row(0)])
    assert mdp.correct_strikes(env).tolist() == [0, 0]
    assert mdp.correct_strikes(env, tolerance=1).tolist() == [1, 1]
    assert mdp.wrong_strikes(env, tolerance=1).tolist() == [0, 0]


def test_missed_with_tolerance_is_judged_late():
    hist = torch.zeros(1, 8, 6, dtype=torch.bool)
    hist[0, 0, 0] = True  # snare hit in the previous step (step 1)
    song = FakeSong(TARGETS, step=[2], history=hist)
    env = fake_env(song, [row()])
    # Step 1 asked for snare + hihat; the snare came, the hihat did not.
    assert mdp.missed_strikes(env, tolerance=1).tolist() == [1]


def test_proximity_only_when_targets_and_nearest_drum():
    drums = [[[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [2.0, 0, 0], [0, 2.0, 0], [0, 0, 2.0]]] * 2
    tips = [[[0.0, 0, 0], [1.0, 0, 0]]] * 2
    song = FakeSong(TARGETS, step=[1, 0])
    env = fake_env(song, [row(), row()], tips=tips, drums=drums)
    # Step 1 targets snare (1,0,0) and hihat (2,0,0): left tip 1.0 from snare, right tip on the snare.
    assert mdp.proximity(env).tolist() == pytest.approx([1.0, 0.0])


def test_restrike_counts_repeat_within_window():
    hist = torch.zeros(2, 8, 6, dtype=torch.bool)
    hist[0, 1, 3] = True  # hihat two steps ago
    hist[1, 5, 3] = True  # hihat six steps ago
    env = fake_env(FakeSong(TARGETS, step=[1, 1], history=hist), [row(3), row(3)])
    assert mdp.restrikes(env, window=3).tolist() == [1, 0]
