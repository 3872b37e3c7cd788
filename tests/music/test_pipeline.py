"""MIDI → DrumTrack → ContactChain round trip on files built in the test."""

import mido
import pytest

from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.music.midi import MidiError, load_drum_track
from robot_drummer.music.song import load_song
from robot_drummer.music.songs import BUILTIN_SONGS
from tests.helpers import make_midi

TPB = 480


def _write_tempo_metre_file(path):
    """Two drum tracks, a tempo change 120→60 BPM at beat 4, 4/4 → 3/4 at beat 4.

    Beats 0..3 last 0.5 s each, later beats 1 s each.
    """
    mid = mido.MidiFile(ticks_per_beat=TPB)
    meta = mido.MidiTrack()
    meta += [
        mido.MetaMessage("set_tempo", tempo=500000, time=0),
        mido.MetaMessage("time_signature", numerator=4, denominator=4, time=0),
        mido.MetaMessage("set_tempo", tempo=1000000, time=4 * TPB),
        mido.MetaMessage("time_signature", numerator=3, denominator=4, time=0),
    ]
    mid.tracks.append(meta)

    def track(events):  # events: (beat, note, velocity)
        t = mido.MidiTrack()
        msgs = []
        for beat, note, vel in events:
            msgs.append((int(beat * TPB), mido.Message("note_on", channel=9, note=note, velocity=vel)))
            msgs.append((int(beat * TPB) + 60, mido.Message("note_off", channel=9, note=note, velocity=0)))
        msgs.sort(key=lambda x: x[0])
        now = 0
        for tick, msg in msgs:
            t.append(msg.copy(time=tick - now))
            now = tick
        return t

    # Track A: hi-hat on every beat 0..6, kick on 0.
    mid.tracks.append(track([(b, 42, 80 + b) for b in range(7)] + [(0, 36, 100)]))
    # Track B: snare on beats 1, 3, 5 and a second snare 5 ms after beat 5 (merges).
    mid.tracks.append(track([(1, 38, 90), (3, 38, 91), (5, 38, 70), (5.01, 38, 120)]))
    mid.save(str(path))
    return path


def test_round_trip_tempo_and_metre_changes(tmp_path):
    path = _write_tempo_metre_file(tmp_path / "changes.mid")
    track = load_drum_track(path)
    assert track.drum_instruments == 2
    assert track.tempo_changes == 1 and track.time_signature_changes == 1
    assert track.bpm == pytest.approx(120)
    song = load_song(path)

    def beat_time(b):
        return 0.5 * b if b <= 4 else 2.0 + (b - 4)

    expected = {}
    for b in range(7):
        expected.setdefault(round(beat_time(b) * 50), set()).add("hihat")
    for b in (1, 3, 5):
        expected.setdefault(round(beat_time(b) * 50), set()).add("snare")
    chain = song.chain
    assert [int(s) for s in chain.steps] == sorted(expected)
    for c in chain:
        assert set(c.drums) == expected[c.step]
    # The two snare onsets of beat 5 (5 ms apart at 60 BPM = 10 ms) fall in one step: velocity max.
    step5 = round(beat_time(5) * 50)
    assert chain[[c.step for c in chain].index(step5)].velocities["snare"] == 120
    assert song.dropped_notes["kick"] == 1
    r = song.report()
    assert r["tempo_changes"] == 1 and r["time_signature_changes"] == 1 and r["hits"] == 10


def test_fps_changes_quantization(tmp_path):
    path = make_midi(tmp_path / "a.mid", [[(38, 0.0, 90), (38, 0.1, 90), (42, 0.33, 90)]])
    s100 = load_song(path, fps=100)
    s10 = load_song(path, fps=10)
    assert s100.chain.steps.tolist() == [0, 10, 33]
    assert s10.chain.steps.tolist() == [0, 1, 3]


def test_no_drums_and_kick_only_raise(tmp_path):
    with pytest.raises(MidiError, match="no drum notes"):
        load_song(make_midi(tmp_path / "piano.mid", [[(60, 0.0, 90)]], drum=False))
    with pytest.raises(MidiError, match="only kick"):
        load_song(make_midi(tmp_path / "kick.mid", [[(36, 0.0, 90), (35, 0.5, 90)]]))
    with pytest.raises(MidiError, match="map onto the kit"):
        load_song(make_midi(tmp_path / "cowbell.mid", [[(56, 0.0, 90)]]))


def test_drums_on_named_track_without_channel_10(tmp_path):
    pm_path = make_midi(tmp_path / "x.mid", [[(38, 0.0, 90), (42, 0.5, 90)]], drum=False)
    import pretty_midi

    pm = pretty_midi.PrettyMIDI(str(pm_path))
    pm.instruments[0].name = "Drum Kit"
    pm.write(str(pm_path))
    assert load_song(pm_path).chain.num_hits == 2


@pytest.mark.parametrize("name", list(BUILTIN_SONGS))
def test_builtin_songs(name, tmp_path):
    song = load_song(f"builtin:{name}")
    spec = BUILTIN_SONGS[name]
    assert song.track.bpm == pytest.approx(spec.bpm, abs=0.01)
    assert len(song.chain) > 10
    # Written to disk and read back, the song gives the same chain.
    path = spec.write(tmp_path / f"{name}.mid")
    assert load_song(path).chain == song.chain


def test_builtin_songs_cover_the_kit_and_a_5_4_metre():
    used = set()
    for name in BUILTIN_SONGS:
        used |= {d for d, n in load_song(f"builtin:{name}").chain.hits_per_drum.items() if n}
    assert used == set(DRUM_INDEX)
    five = load_song("builtin:five-four").track
    assert five.time_signatures[0][1:] == (5, 4)
    assert load_song("builtin:fill-groove").features.polyphony > 0


def test_riff_wrapped_midi(tmp_path):
    smf = BUILTIN_SONGS["rock-beat"].write(tmp_path / "a.mid").read_bytes()
    body = b"RMID" + b"data" + len(smf).to_bytes(4, "little") + smf
    rmi = tmp_path / "a.rmi.mid"
    rmi.write_bytes(b"RIFF" + len(body).to_bytes(4, "little") + body)
    assert load_song(rmi).chain == load_song(tmp_path / "a.mid").chain


def test_format0_file_with_mixed_channels_and_zero_length_notes(tmp_path):
    """Type-0 files (one track, all channels) are common in the wild; zero-length notes too."""
    mid = mido.MidiFile(type=0, ticks_per_beat=TPB)
    tr = mido.MidiTrack()
    tr.append(mido.MetaMessage("set_tempo", tempo=600000, time=0))  # 100 BPM
    events = []
    for b in range(8):
        events.append((b * TPB, mido.Message("note_on", channel=9, note=42, velocity=90)))
        events.append((b * TPB, mido.Message("note_off", channel=9, note=42, velocity=0)))  # zero length
        events.append((b * TPB, mido.Message("note_on", channel=0, note=60, velocity=70)))
        events.append((b * TPB + 200, mido.Message("note_off", channel=0, note=60, velocity=0)))
    events.append((2 * TPB, mido.Message("note_on", channel=9, note=38, velocity=110)))
    events.append((2 * TPB + 30, mido.Message("note_off", channel=9, note=38, velocity=0)))
    events.sort(key=lambda e: e[0])
    now = 0
    for t, msg in events:
        tr.append(msg.copy(time=t - now))
        now = t
    mid.tracks.append(tr)
    path = tmp_path / "type0.mid"
    mid.save(str(path))
    song = load_song(path)
    assert song.features.hits_per_drum["hihat"] == 8 and song.features.hits_per_drum["snare"] == 1
    assert song.chain.steps.tolist()[:3] == [0, 30, 60]  # 0.6 s per beat at 100 BPM
