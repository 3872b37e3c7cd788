"""The real MIDI files in ../shared/midi parse, map and give plausible features."""

from robot_drummer.music.song import load_song


def test_all_shared_files(shared_midi):
    files = sorted(shared_midi.glob("*.mid"))
    assert len(files) >= 4
    for f in files:
        song = load_song(f)
        r = song.report()
        assert 2 <= r["drums"] <= 6, f
        assert 0 < r["entropy"] <= 1, f
        assert 0 <= r["npvi"] < 200, f
        assert 40 <= r["bpm"] <= 250, f
        assert 0 <= r["polyphony"] < 20, f
        assert r["hits"] > 100 and r["contact_steps"] > 50, f
        assert r["duration_s"] > 20, f
        assert r["dropped_notes"]["kick"] > 0, f  # real grooves have kick drums
        assert set(r["mapping"].values()) <= {"snare", "tom1", "tom2", "hihat", "cymbal1", "cymbal2"}


def test_multi_instrument_file_picks_the_drums(shared_midi):
    song = load_song(shared_midi / "slakh_Track00001_all_src.mid")
    assert len(song.track.source_instruments) >= 1
    assert song.report()["mapping"]  # something landed on the kit


def test_tempo_events_of_slakh_stem(shared_midi):
    song = load_song(shared_midi / "slakh_Track00007_S00_drums.mid")
    assert len(song.track.tempi) == 4
    assert song.report()["tempo_changes"] == 3


def test_humanized_groove_is_off_grid(shared_midi):
    song = load_song(shared_midi / "gmd_soul-groove10_102_beat_4-4.mid")
    assert song.report()["npvi"] > 10  # humanized timing is far from a perfect grid
