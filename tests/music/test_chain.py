import numpy as np
import pytest

from robot_drummer.music.chain import ContactChain, quantize
from robot_drummer.music.kit import DRUM_INDEX


def test_quantize_nearest_step_halves_up():
    assert quantize([0.0, 0.009, 0.01, 0.0101, 0.029, 1.0], 50).tolist() == [0, 0, 1, 1, 1, 50]


def test_from_hits_merges_same_drum_and_keeps_max_velocity():
    sn, hh = DRUM_INDEX["snare"], DRUM_INDEX["hihat"]
    chain = ContactChain.from_hits([0.0, 0.004, 0.0, 0.5], [sn, sn, hh, sn], [60, 90, 70, 100], fps=50, duration_s=1.0)
    assert chain.steps.tolist() == [0, 25]
    assert chain[0].drums == ("snare", "hihat")
    assert chain[0].velocities == {"snare": 90, "hihat": 70}
    assert chain[1].time == pytest.approx(0.5)
    assert chain.num_steps == 50
    assert chain.num_hits == 3
    t = chain.targets
    assert t.shape == (50, 6) and t.sum() == 3 and t[25, sn] == 1
    assert chain.dense_velocities[0, sn] == 90


def test_sticks_default_to_either():
    chain = ContactChain([3], np.eye(6, dtype=bool)[[0]])
    assert chain[0].sticks == ()
    chain = ContactChain([3], np.eye(6, dtype=bool)[[0]], sticks=[[True, False]])
    assert chain[0].sticks == ("left",)


def test_invalid_chains_rejected():
    with pytest.raises(ValueError):
        ContactChain([5, 5], np.ones((2, 6), dtype=bool))
    with pytest.raises(ValueError):
        ContactChain([1], np.zeros((1, 6), dtype=bool))
    with pytest.raises(ValueError):
        ContactChain.from_hits([0.1], [7])


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_save_load_round_trip(tmp_path, suffix):
    rng = np.random.default_rng(0)
    drums = rng.random((20, 6)) < 0.3
    drums[:, 0] |= ~drums.any(axis=1)
    vel = rng.integers(1, 128, size=(20, 6))
    sticks = rng.random((20, 2)) < 0.2
    steps = np.arange(20) * 7 + 3
    onsets = steps[:, None] / 60 + rng.uniform(-0.008, 0.008, (20, 6))  # humanized: off the grid
    chain = ContactChain(steps, drums, vel, sticks, fps=60, num_steps=200, name="x", onset_times=onsets)
    path = chain.save(tmp_path / f"chain{suffix}")
    back = ContactChain.load(path)
    assert back == chain and back.name == "x"
    # The MIDI onsets are part of a chain: the same grid with on-grid onsets is another chain.
    on_grid = ContactChain(steps, drums, vel, sticks, fps=60, num_steps=200)
    assert on_grid != chain and on_grid.same_targets(chain)
    assert not list(tmp_path.glob("*.tmp"))


def test_chain_keeps_the_midi_onsets_behind_its_targets(tmp_path):
    """Two snare notes 6 ms apart merge into one step; the earlier onset is kept, and survives save/load."""
    chain = ContactChain.from_hits(np.array([0.508, 0.502, 1.0]), np.array([0, 0, 3]), fps=50.0)
    assert chain.steps.tolist() == [25, 50]
    assert chain.onset_times[0, 0] == pytest.approx(0.502)
    assert np.isnan(chain.onset_times[0, 3])  # no target there
    dense = chain.dense_onset_times
    assert dense.shape == (chain.num_steps, 6) and np.isnan(dense).sum() == dense.size - chain.num_hits
    for name in ("c.npz", "c.json"):
        back = ContactChain.load(chain.save(tmp_path / name))
        np.testing.assert_array_equal(np.isnan(back.onset_times), np.isnan(chain.onset_times))
        np.testing.assert_allclose(back.onset_times[chain.drums], chain.onset_times[chain.drums])
    # A chain made from steps alone (or saved before onsets were kept) times its targets at the steps.
    plain = ContactChain(np.array([5]), np.eye(6, dtype=bool)[[2]])
    assert plain.onset_times[0, 2] == pytest.approx(0.1)
