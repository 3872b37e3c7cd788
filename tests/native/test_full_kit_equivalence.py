"""Both backends play the full kit alike: the planner's sticks and feet on MuJoCo Warp (mjlab) and MuJoCo C."""

import numpy as np
import pytest

from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.song import load_song
from robot_drummer.options.evaluate import baseline_task
from tests.helpers import make_midi

# 1.6 s: kicks, a chick, closed and open hi-hat, a snare.
NOTES = [(36, 0.2, 100), (42, 0.2, 90), (38, 0.5, 100), (42, 0.5, 80), (44, 0.8, 70), (46, 1.1, 110),
         (36, 1.1, 90), (42, 1.4, 90), (38, 1.4, 100)]  # fmt: skip


@pytest.mark.slow
def test_mjlab_and_native_play_the_same_kicks_chicks_and_hihat_states(tmp_path):
    song = load_song(make_midi(tmp_path / "s.mid", [NOTES]), kit="full")
    task = baseline_task(kit="full")
    native, mjlab = (rollout(song.chain, task, "planner", 1, backend=b, feet=song.feet) for b in ("native", "mjlab"))
    assert native.pedals is not None and mjlab.pedals is not None
    assert np.array_equal(native.hits, mjlab.hits)
    assert np.array_equal(native.pedals.hits, mjlab.pedals.hits)
    # The last step ends mjlab's episode, which resets it: its state after that step is the next episode's.
    assert np.array_equal(native.pedals.hihat_closed[:, :-1], mjlab.pedals.hihat_closed[:, :-1])
    assert np.allclose(native.pedals.force, mjlab.pedals.force, atol=0.05)  # float32 vs float64 contact forces
    targets, played = native.whole_kit(0)
    assert targets.shape[1] == played.shape[1] == 8  # six heads, the kick and the hi-hat pedal
    assert (targets & played)[:, 6:].sum() == 3  # both kicks and the chick
    assert native.hihat_closed(0)[np.flatnonzero(song.feet.hihat_open)].tolist() == [False]
