"""Metric functions against hand-made cases and known values."""

import itertools

import numpy as np
import pytest

from robot_drummer.metrics import (
    match_onsets,
    matched_velocities,
    mean_std,
    onset_prf,
    onsets_from_matrix,
    per_drum_timestep_prf,
    prf_from_counts,
    timestep_prf,
    timing_stats,
    velocity_onset_prf,
    velocity_stats,
)

T = 20


def grid(*cells):
    m = np.zeros((T, 6), dtype=bool)
    for s, d in cells:
        m[s, d] = True
    return m


TARGETS = grid((2, 0), (2, 3), (6, 3), (10, 0), (10, 1), (10, 4), (14, 3))  # 7 hits, one 3-drum step


def test_perfect_play():
    r = timestep_prf(TARGETS, TARGETS)
    assert (r.precision, r.recall, r.f1, r.tp, r.fp, r.fn) == (1, 1, 1, 7, 0, 0)


def test_all_misses():
    r = timestep_prf(TARGETS, np.zeros_like(TARGETS))
    assert (r.precision, r.recall, r.f1, r.tp, r.fn) == (1.0, 0.0, 0.0, 0, 7)


def test_extra_hits_on_empty_steps():
    hits = TARGETS | grid((0, 5), (4, 2), (18, 0))
    r = timestep_prf(TARGETS, hits)
    assert r.tp == 7 and r.fp == 3 and r.fn == 0
    assert r.precision == pytest.approx(0.7) and r.recall == 1
    assert r.f1 == pytest.approx(2 * 0.7 / 1.7)


def test_polyphonic_step_partially_hit():
    hits = grid((2, 0), (2, 3), (6, 3), (10, 0), (14, 3))  # two of the three drums of step 10 missed
    r = timestep_prf(TARGETS, hits)
    assert (r.tp, r.fp, r.fn) == (5, 0, 2)
    per = per_drum_timestep_prf(TARGETS, hits)
    assert per["tom1"].recall == 0 and per["snare"].f1 == 1 and per["cymbal1"].fn == 1


def test_one_step_early_is_wrong_for_the_paper_but_right_for_onset_f1():
    early = np.roll(TARGETS, -1, axis=0)
    step = timestep_prf(TARGETS, early)
    assert step.f1 == 0
    fps = 50.0  # one step = 20 ms < 50 ms window
    onset, per = onset_prf(onsets_from_matrix(TARGETS, fps), onsets_from_matrix(early, fps))
    assert onset.f1 == 1 and per["hihat"].tp == 3
    t = timing_stats(onsets_from_matrix(TARGETS, fps), onsets_from_matrix(early, fps))
    assert t["mean_s"] == pytest.approx(-0.02) and t["std_s"] == pytest.approx(0, abs=1e-12) and t["matched"] == 7


def test_empty_inputs_are_defined():
    z = np.zeros((0, 6))
    r = timestep_prf(z, z)
    assert (r.precision, r.recall, r.f1) == (1, 1, 1)
    onset, _ = onset_prf({}, {})
    assert onset.f1 == 1
    assert np.isnan(timing_stats({}, {})["mean_s"])
    assert np.isnan(mean_std([])["mean"])
    assert prf_from_counts(0, 3, 0).f1 == 0


def test_inputs_validated():
    with pytest.raises(ValueError):
        timestep_prf(np.zeros((5, 6)), np.zeros((6, 6)))
    with pytest.raises(ValueError):  # any number of drums (the full kit: 8), but the same on both sides
        timestep_prf(np.zeros((5, 5)), np.zeros((5, 6)))
    with pytest.raises(ValueError):
        timestep_prf(np.zeros(5), np.zeros(5))
    with pytest.raises(ValueError):
        timestep_prf(np.full((2, 6), 2), np.zeros((2, 6)))
    with pytest.raises(ValueError):
        onset_prf({"cowbell": [1.0]}, {})
    with pytest.raises(ValueError):
        match_onsets([0.0], [np.nan])


def _brute_force_max_matching(t, e, w):
    best = 0
    for k in range(min(len(t), len(e)), 0, -1):
        for ts in itertools.combinations(range(len(t)), k):
            for es in itertools.permutations(range(len(e)), k):
                if all(abs(t[i] - e[j]) <= w for i, j in zip(ts, es, strict=False)):
                    return k
    return best


def test_greedy_matching_is_maximum():
    rng = np.random.default_rng(3)
    for _ in range(150):
        t = np.sort(rng.uniform(0, 0.5, rng.integers(0, 5)))
        e = np.sort(rng.uniform(0, 0.5, rng.integers(0, 5)))
        assert len(match_onsets(t, e, 0.05)) == _brute_force_max_matching(t, e, 0.05)


def test_onset_matching_known_values():
    # Targets at 0, 0.1, 0.2; strikes at 0.04 (ok), 0.16 (ok for 0.2 or 0.1, not both), 0.5 (no).
    pairs = match_onsets([0.0, 0.1, 0.2], [0.04, 0.16, 0.5], 0.05)
    assert len(pairs) == 2
    onset, _ = onset_prf({"snare": [0.0, 0.1, 0.2]}, {"snare": [0.04, 0.16, 0.5]})
    assert onset.precision == pytest.approx(2 / 3) and onset.recall == pytest.approx(2 / 3)


def test_two_stick_ceiling_counts_only_drums_beyond_two_per_step():
    from robot_drummer.metrics import two_stick_ceiling

    t = np.zeros((5, 6), dtype=bool)
    t[0, [0, 3]] = True  # two drums: playable
    t[1, [0, 3, 4]] = True  # three: one must be missed
    t[2, :] = True  # six: four must be missed
    t[3, 0] = True  # a 20-ms double on one drum is not counted (two sticks can alternate)
    t[4, 0] = True
    c = two_stick_ceiling(t)
    assert (c.tp, c.fp, c.fn) == (2 + 2 + 2 + 1 + 1, 0, 1 + 4)
    assert c.precision == 1.0 and c.recall == pytest.approx(8 / 13) and c.f1 == pytest.approx(16 / 21)
    assert two_stick_ceiling(np.zeros((3, 6), bool)).f1 == 1.0  # nothing asked: nothing to miss
    assert two_stick_ceiling(t, sticks=6).f1 == 1.0
    with pytest.raises(ValueError):
        two_stick_ceiling(np.zeros((3, 5), bool))


def test_timing_error_is_measured_against_the_midi_onsets():
    """A hit exactly at the start of its step is 8 ms late against a MIDI onset 8 ms before the step."""
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import Rollouts
    from robot_drummer.music.chain import ContactChain

    chain = ContactChain.from_hits(np.array([0.492]), np.array([0]), fps=50.0, duration_s=1.0)  # → step 25
    s = chain.num_steps
    hits = np.zeros((1, s, 2, 6), bool)
    hits[0, 25, 1, 0] = True
    sub = np.full((1, s, 2, 6), -1)
    sub[0, 25, 1, 0] = 0
    ro = Rollouts(chain, np.arange(s), hits, np.where(hits, 20.0, 0.0), sub, np.zeros((s, 1)), 4, "test")
    score = score_rollouts(ro)
    assert score["f1"]["mean"] == 1.0
    assert score["timing"]["mean_s"] == pytest.approx(0.008)


def test_timing_floor_is_the_lateness_of_onsets_quantized_up():
    """Hand-worked at 50 fps (steps of 20 ms): an onset on its step's start or inside the step costs
    nothing; one 10 ms before its step (quantized up) can be struck no earlier than the step: +10 ms;
    one past its step's end (a chain that quantized down) at best at the step's last instant."""
    from robot_drummer.metrics import timing_floor

    fps = 50.0
    assert timing_floor([10, 11], [0.200, 0.225], fps) == pytest.approx(0.0)
    assert timing_floor([13], [0.250], fps) == pytest.approx(0.010)
    assert timing_floor([10, 13], [0.200, 0.250], fps) == pytest.approx(0.005)
    assert timing_floor([10], [0.230], fps) == pytest.approx(-0.010, abs=1e-6)
    assert timing_floor([10], [np.nan], fps) == 0.0  # no MIDI time: on the step
    assert np.isnan(timing_floor([], [], fps))
    with pytest.raises(ValueError):
        timing_floor([1, 2], [0.0], fps)
    with pytest.raises(ValueError):
        timing_floor([1], [0.0], 0.0)


def test_timing_floor_of_a_song_with_half_step_onsets():
    """tom-fills (120 BPM 16ths = 6.25 steps): every other hi-hat onset falls half a step before its
    step, so even a perfect performance is late on average — the report says by how much."""
    from robot_drummer.metrics import timing_floor
    from robot_drummer.music.song import load_song

    chain = load_song("builtin:tom-fills").chain
    steps, drums = np.nonzero(chain.targets > 0)
    floor = timing_floor(steps, chain.dense_onset_times[steps, drums], chain.fps)
    assert 0.002 < floor < 0.010, floor


# ----------------------------------------------------------------------------- dynamics
def test_matched_velocities_follow_the_onset_matching():
    t = {"snare": [1.0, 0.0, 2.0], "hihat": [0.5]}
    tv = {"snare": [30, 100, 60], "hihat": [80]}  # in the targets' own (unsorted) order
    e = {"snare": [0.02, 1.03, 3.0], "hihat": [0.52]}
    ev = {"snare": [90, 40, 127], "hihat": [70]}
    target, played = matched_velocities(t, tv, e, ev, window_s=0.05)
    # snare 0.0↔0.02 (100/90), 1.0↔1.03 (30/40); 2.0 and 3.0 unmatched; hihat 0.5↔0.52 (80/70).
    assert target.tolist() == [100, 30, 80] and played.tolist() == [90, 40, 70]


def test_velocity_stats_known_values():
    s = velocity_stats([20, 60, 100], [30, 60, 90])
    assert s["mae"] == pytest.approx(20 / 3) and s["matched"] == 3
    assert s["pearson"] == pytest.approx(1.0) and s["spearman"] == pytest.approx(1.0)
    s = velocity_stats([20, 60, 100], [90, 60, 30])
    assert s["pearson"] == pytest.approx(-1.0) and s["spearman"] == pytest.approx(-1.0)
    s = velocity_stats([20, 60, 100, 40], [10, 80, 70, 50])
    assert s["spearman"] == pytest.approx(0.8)  # ranks (1,3,4,2) vs (1,4,3,2): 1 − 6·2/(4·15)
    flat = velocity_stats([80, 80], [70, 90])
    assert np.isnan(flat["pearson"]) and flat["mae"] == 10
    empty = velocity_stats([], [])
    assert empty["matched"] == 0 and np.isnan(empty["mae"])


def test_velocity_onset_f1_rescales_globally():
    t = {"snare": [0.0, 0.5, 1.0, 1.5], "hihat": [0.25, 0.75]}
    tv = {"snare": [30, 120, 30, 120], "hihat": [75, 75]}
    # Played at half the loudness plus 20: an affine map of the targets, so every velocity is right.
    e = t
    ev = {k: [0.5 * v + 20 for v in vs] for k, vs in tv.items()}
    assert velocity_onset_prf(t, tv, e, ev).f1 == pytest.approx(1.0)
    assert onset_prf(t, e)[0].f1 == pytest.approx(1.0)
    # One ghost note played as loud as a backbeat: that onset is matched but wrong in velocity.
    ev2 = {"snare": [35, 80, 80, 80], "hihat": [57.5, 57.5]}
    prf = velocity_onset_prf(t, tv, e, ev2)
    assert prf.tp < 6 and prf.fp == 6 - prf.tp and prf.fn == 6 - prf.tp
    assert velocity_onset_prf(t, tv, {}, {}).f1 == 0.0


def test_velocity_onset_f1_is_mir_evals():
    import mir_eval

    rng = np.random.default_rng(3)
    # Onsets 0.2 s apart, played within ±30 ms or 80 ms off: one maximum matching (no ties to break).
    t = {"snare": 0.2 * np.arange(40), "tom1": 0.1 + 0.2 * np.arange(15)}
    tv = {k: rng.integers(10, 128, len(v)) for k, v in t.items()}
    e = {k: v + rng.choice([-0.03, 0.0, 0.03, 0.08], len(v)) for k, v in t.items()}
    ev = {k: np.clip(v + rng.normal(0, 12, len(v)), 1, 127) for k, v in tv.items()}
    ours = velocity_onset_prf(t, tv, e, ev)

    def notes(on, vel, pitch):
        times = np.concatenate([on["snare"], on["tom1"]])
        return (np.stack([times, times + 0.05], 1),
                np.array([pitch[0]] * len(on["snare"]) + [pitch[1]] * len(on["tom1"])),
                np.concatenate([vel["snare"], vel["tom1"]]))  # fmt: skip

    hz = (440.0 * 2 ** ((36 - 69) / 12), 440.0 * 2 ** ((38 - 69) / 12))
    p, r, f, _ = mir_eval.transcription_velocity.precision_recall_f1_overlap(
        *notes(t, tv, hz), *notes(e, ev, hz), offset_ratio=None
    )
    assert (ours.precision, ours.recall, ours.f1) == pytest.approx((p, r, f))
    assert 0.1 < ours.f1 < 0.95  # neither trivial end: the test can tell


def test_velocity_inputs_validated():
    with pytest.raises(ValueError, match="velocities"):
        matched_velocities({"snare": [0.0, 1.0]}, {"snare": [10]}, {}, {})
    with pytest.raises(ValueError, match="MIDI"):
        velocity_onset_prf({"snare": [0.0]}, {"snare": [300]}, {}, {})
    with pytest.raises(ValueError, match="unknown drums"):
        velocity_onset_prf({"cowbell": [0.0]}, {"cowbell": [30]}, {}, {})
