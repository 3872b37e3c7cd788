"""The full kit's music: kick and hi-hat pedal for the feet, open/closed hi-hat as articulations."""

import numpy as np
import pytest

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUMS, PEDALS
from robot_drummer.music.mapping import MappingError, auto_mapping
from robot_drummer.music.song import load_song, song_from_track, whole_kit_chain
from tests.helpers import SHARED_MIDI, make_midi


def _pitches(counts: dict[int, int]) -> np.ndarray:
    return np.array([n for n, c in counts.items() for _ in range(c)])


def test_full_mapping_keeps_kicks_pedal_and_every_hihat_articulation():
    counts = {42: 30, 46: 5, 44: 8, 38: 10, 37: 12, 36: 8, 35: 2, 56: 3}
    paper = auto_mapping(_pitches(counts))
    assert paper.notes == {37: "snare", 42: "hihat"}
    assert paper.dropped[36] == paper.dropped[35] == "kick"
    full = auto_mapping(_pitches(counts), kit="full")
    assert full.notes == {35: "kick", 36: "kick", 37: "snare", 42: "hihat", 44: "hihat_pedal", 46: "hihat"}
    assert full.dropped == {38: "articulation", 56: "unmapped"}
    assert "36→kick" in full.describe() and "44→hihat_pedal" in full.describe()


def test_full_song_splits_sticks_and_feet(tmp_path):
    # Kick on 0 and 1 s, pedal chick at 0.5 s, hi-hat closed at 0 s and open at 1 s, snare at 0.5 s.
    notes = [(36, 0.0, 100), (36, 1.0, 80), (44, 0.5, 60), (42, 0.0, 90), (46, 1.0, 110), (38, 0.5, 100)]
    song = load_song(make_midi(tmp_path / "s.mid", [notes]), kit="full")
    assert song.kit == "full" and song.feet is not None
    chain, feet = song.chain, song.feet.chain
    assert feet.drum_names == PEDALS and chain.drum_names == DRUMS
    assert chain.num_steps == feet.num_steps
    assert feet.hits_per_drum == {"kick": 2, "hihat_pedal": 1}
    assert feet.velocities[feet.drums[:, 0]][:, 0].tolist() == [100, 80]
    assert chain.hits_per_drum["hihat"] == 2 and chain.hits_per_drum["snare"] == 1
    hihat_steps = np.flatnonzero(chain.targets[:, DRUMS.index("hihat")])
    assert song.feet.hihat_open[hihat_steps].tolist() == [False, True]
    assert song.feet.hihat_open.sum() == 1
    assert song.dropped_notes["kick"] == 0
    whole = whole_kit_chain(chain, feet)
    assert whole.drum_names == DRUMS + PEDALS and whole.num_hits == 6
    assert song.features.hits == 6 and song.features.drums == 4
    paper = load_song(make_midi(tmp_path / "s.mid", [notes]))
    assert paper.feet is None and paper.dropped_notes["kick"] == 2
    assert paper.chain.hits_per_drum["hihat"] == 1  # one articulation per drum (42 and 46 are tied: the lower)


def test_pedal_notes_need_the_full_kit(tmp_path):
    path = make_midi(tmp_path / "s.mid", [[(38, 0.0, 100), (36, 0.5, 100)]])
    song = load_song(path)
    with pytest.raises(MappingError, match="--kit full"):
        song_from_track(song.track, str(path), user_mapping={36: "kick"})
    only_kicks = make_midi(tmp_path / "k.mid", [[(36, 0.0, 100), (36, 0.5, 100)]])
    with pytest.raises(Exception, match="only pedal notes"):
        load_song(only_kicks, kit="full")


def test_chain_over_pedals_round_trips(tmp_path):
    c = ContactChain.from_hits(np.array([0.0, 0.5]), np.array([0, 1]), np.array([90, 40]), drum_names=PEDALS)
    assert c.width == 2 and c.targets.shape[1] == 2
    for suffix in (".npz", ".json"):
        back = ContactChain.load(c.save(tmp_path / f"c{suffix}"), drum_names=PEDALS)
        assert back == c and back.drum_names == PEDALS
    with pytest.raises(ValueError, match="different kit"):
        ContactChain.load(tmp_path / "c.npz")  # read as a chain of the six stick drums


@pytest.mark.skipif(not SHARED_MIDI.is_dir(), reason="needs ../shared/midi")
def test_funk_groove_gives_its_pedal_hihat_and_kicks_to_the_feet():
    path = SHARED_MIDI / "gmd_drummer1_funk-groove1_138_beat_4-4.mid"
    paper, full = load_song(path), load_song(path, kit="full")
    assert paper.chain.hits_per_drum["hihat"] == 123 and paper.dropped_notes["kick"] == 54
    assert full.feet is not None and full.feet.chain.hits_per_drum == {"kick": 54, "hihat_pedal": 123}
    assert full.chain.hits_per_drum["hihat"] == 0
    assert full.features.hits == paper.chain.num_hits + 54
