"""Stroke speed, stroke-time-aware stick assignment and planner floors on hard songs.

The floors are recorded measurements less a stated margin (``tests/floors.json``, read by ``tests/floors.py``), so
that they catch a planner that plays worse by more than a strike or two.
"""

import numpy as np
import pytest

from robot_drummer.evaluate.report import score_rollouts
from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX, NUM_DRUMS
from robot_drummer.music.song import load_song
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.assign import LEFT, REST, RIGHT, AssignCosts, assign_sticks, reach_f1
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.poses import build_poses
from robot_drummer.planner.timing import min_gaps
from robot_drummer.scene_cfg import KitCfg
from tests.floors import at_least, at_most
from tests.helpers import excerpt

HEADS = KitCfg().heads()
DRUM_POS = np.stack([HEADS[d][0] for d in HEADS])
REST_TIPS = np.stack([HEADS["hihat"][0], HEADS["snare"][0]]) + [0, 0, 0.05]
HH, SN, C1, RIDE = (DRUM_INDEX[d] for d in ("hihat", "snare", "cymbal1", "cymbal2"))


@pytest.mark.slow
def test_one_stick_restrikes_the_hihat_every_four_control_steps():
    """80 ms between strokes of one stick (the first planner needed ≥ 7 steps: 16ths at 140 BPM are 5.4)."""
    n, gap = 12, 4
    steps = 40 + gap * np.arange(n)
    drums = np.zeros((n, NUM_DRUMS), bool)
    drums[:, HH] = True
    sticks = np.zeros((n, 2), bool)
    sticks[:, LEFT] = True
    chain = ContactChain(steps, drums, sticks=sticks)
    ro = rollout(
        chain, TaskOptions(planner=PlannerParams(timing="closed-loop")), "planner", num_rollouts=1, backend="native"
    )
    landed = ro.hits[0][np.searchsorted(ro.steps, steps), LEFT, HH]
    assert landed.sum() >= n - 1, landed
    assert ro.hits[0].sum() - landed.sum() <= 1  # no bounces or other heads on the way


def test_min_gaps_follow_the_travel():
    params = PlannerParams()
    gaps = min_gaps(build_poses(TaskOptions().planner_cfg()), params)
    assert gaps.shape == (2, NUM_DRUMS + 1, NUM_DRUMS) and np.all(gaps > params.stroke_steps)
    # Round the crash's rim takes longer than striking the hi-hat again, for either stick.
    for s in (LEFT, RIGHT):
        assert gaps[s, HH, HH] < gaps[s, HH, C1]
    assert gaps[RIGHT, SN, RIDE] > gaps[RIGHT, SN, SN]
    assert len(params.presses) > 1


def test_assignment_gives_a_stick_only_what_it_has_time_for():
    """Ride eighths with snare backbeats between them: the ride stick has no time to go round the ride's
    rim to the snare and back, so the snare goes to the other stick."""
    all_steps = np.arange(0, 96, 3)  # ride on 0, 6, 12, …; snare on 3, 15, 27, …
    drums = np.zeros((len(all_steps), NUM_DRUMS), bool)
    drums[all_steps % 6 == 0, RIDE] = True
    drums[all_steps % 12 == 3, SN] = True
    keep = drums.any(axis=1)
    chain = ContactChain(all_steps[keep], drums[keep])
    gaps = np.full((2, REST + 1, NUM_DRUMS), 4)  # row REST: from the rest pose
    gaps[:, RIDE, SN] = gaps[:, SN, RIDE] = 10  # hand-made: the way round the ride's rim
    a = assign_sticks(chain, DRUM_POS, REST_TIPS, min_gap=gaps)
    ride = {s.stick for s in a.strikes if s.drum == RIDE}
    snare = {s.stick for s in a.strikes if s.drum == SN}
    assert len(ride) == 1 and len(snare) == 1 and ride != snare
    # A stick's time is its own: with the ride on the right it is 6 steps between ride strikes.
    right = [s.step for s in a.for_stick(RIGHT)]
    assert np.diff(right).min() >= 4


def test_strikes_no_stick_has_time_for_are_skipped_and_reported():
    """Left-stick hi-hat every 2 steps where a re-strike needs 4: every other one is left out (and
    reported), the rest get the stick's full time; with an infinite skip cost all are attempted."""
    n = 16
    steps = 30 + 2 * np.arange(n)
    drums = np.zeros((n, NUM_DRUMS), bool)
    drums[:, HH] = True
    sticks = np.zeros((n, 2), bool)
    sticks[:, LEFT] = True
    chain = ContactChain(steps, drums, sticks=sticks)
    gaps = np.full((2, REST + 1, NUM_DRUMS), 4)
    a = assign_sticks(chain, DRUM_POS, REST_TIPS, min_gap=gaps)
    played = [s.step for s in a.strikes]
    assert len(played) + len(a.skipped) == n and not a.dropped
    assert n // 2 - 1 <= len(a.skipped) <= n // 2 + 1, a.skipped
    assert np.diff(played).min() >= 4 and {s.stick for s in a.strikes} == {LEFT}
    assert set(played).isdisjoint(t for t, _ in a.skipped)
    every = assign_sticks(chain, DRUM_POS, REST_TIPS, min_gap=gaps, costs=AssignCosts(skip=float("inf")))
    assert len(every.strikes) == n and not every.skipped


def test_reach_bound_counts_what_two_sticks_can_play():
    """A snare hit in each of 10 steps: with 2 steps a stick between strikes the two sticks alternate and
    play all; with 4, stick L plays 0, 4, 8 and R 1, 5, 9 — 6 of 10, F1 2·6/16; one stick allowed: 3."""
    n = 10
    drums = np.zeros((n, NUM_DRUMS), bool)
    drums[:, SN] = True
    chain = ContactChain(40 + np.arange(n), drums)
    gaps = np.full((2, REST + 1, NUM_DRUMS), 2)
    assert reach_f1(chain, DRUM_POS, REST_TIPS, gaps) == 1.0
    gaps[:] = 4
    assert reach_f1(chain, DRUM_POS, REST_TIPS, gaps) == pytest.approx(12 / 16)
    sticks = np.zeros((n, 2), bool)
    sticks[:, LEFT] = True
    left_only = ContactChain(chain.steps, drums, sticks=sticks)
    assert reach_f1(left_only, DRUM_POS, REST_TIPS, gaps) == pytest.approx(6 / 13)
    # Three drums in one step: the third is beyond two sticks whatever their speed.
    chord = np.zeros((1, NUM_DRUMS), bool)
    chord[0, [SN, HH, RIDE]] = True
    assert reach_f1(ContactChain(np.array([40]), chord), DRUM_POS, REST_TIPS, gaps) == pytest.approx(4 / 5)
    assert reach_f1(ContactChain(np.zeros(0, int), np.zeros((0, NUM_DRUMS), bool)), DRUM_POS, REST_TIPS, gaps) == 1.0


def test_strikes_with_time_are_never_skipped():
    a = assign_sticks(load_song("builtin:rock-beat").chain, DRUM_POS, REST_TIPS)
    assert not a.skipped


@pytest.mark.slow
@pytest.mark.parametrize("song", ["hihat-140", "tom-fills", "five-four", "funk-16ths"])
def test_planner_floor_on_hard_builtins(song):
    """The velocity-blind planner (its strokes time themselves to the MIDI onsets; with dynamics a
    louder stroke may land later in its step: BENCHMARKS.md, "Planner dynamics") on whole built-in songs:
    F1 and the mean timing error against the MIDI onsets, within their margins of the recorded ones."""
    task = TaskOptions(planner=PlannerParams(timing="best", dynamics=False))
    s = score_rollouts(rollout(load_song(f"builtin:{song}").chain, task, "planner", 1, backend="native"))
    at_least(f"planner/{song}/f1", s["f1"]["mean"])
    at_most(f"planner/{song}/timing-ms", abs(s["timing"]["mean_s"]) * 1000)


@pytest.mark.slow
def test_planner_floor_on_a_real_file(shared_midi):
    """GMD soul, its first 10 s (the whole file: bench/real_songs.py)."""
    chain = excerpt(load_song(shared_midi / "gmd_soul-groove10_102_beat_4-4.mid").chain, 10.0)
    s = score_rollouts(
        rollout(chain, TaskOptions(planner=PlannerParams(timing="best")), "planner", 1, backend="native")
    )
    at_least("planner/gmd-soul-10s/f1", s["f1"]["mean"])
    at_least("planner/gmd-soul-10s/onset-f1", s["onset_f1"]["mean"])


@pytest.mark.slow
def test_planner_skips_what_it_has_no_time_for_on_a_dense_real_groove(shared_midi):
    """GMD funk, its first 5 s: hi-hat, ride and snare one or two steps apart; skipping what no stick has time
    for keeps the precision (F1 0.617 and precision 0.853 with an infinite skip cost, velocity-blind)."""
    chain = excerpt(load_song(shared_midi / "gmd_drummer1_funk-groove1_138_beat_4-4.mid").chain, 5.0)
    s = score_rollouts(
        rollout(chain, TaskOptions(planner=PlannerParams(timing="best")), "planner", 1, backend="native")
    )
    at_least("planner/gmd-funk-5s/f1", s["f1"]["mean"])
    at_least("planner/gmd-funk-5s/precision", s["precision"]["mean"])
