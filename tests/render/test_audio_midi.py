"""Performance MIDI round trip and FluidSynth audio of a known hit list."""

import json

import numpy as np
import pretty_midi
import pytest
from scipy.io import wavfile

from robot_drummer.functional.velocity import force_to_velocity
from robot_drummer.music.kit import DRUM_INDEX, DRUM_TO_GM_NOTE
from robot_drummer.render.audio import SAMPLE_RATE, performance_audio, shift, write_wav
from robot_drummer.render.midi_out import hits_to_midi, write_performance_midi
from tests.floors import at_least

HITS = [
    {"time_s": 0.25, "drum": "snare", "stick": "right", "force_n": 80.0, "result": "correct"},
    {"time_s": 0.75, "drum": "hihat", "stick": "left", "force_n": 20.0, "result": "wrong"},
    {"time_s": 1.25, "drum": "tom2", "stick": "right", "force_n": 150.0, "result": "correct"},
    {"time_s": 1.50, "drum": "cymbal1", "stick": None, "force_n": 0.0, "result": "missed"},
    {"time_s": 1.75, "drum": "cymbal1", "stick": "left", "force_n": 300.0, "result": "correct"},
]


def test_performance_midi_round_trip(tmp_path):
    path = write_performance_midi(HITS, tmp_path / "performance.mid")
    pm = pretty_midi.PrettyMIDI(str(path))
    (inst,) = pm.instruments
    assert inst.is_drum
    got = [(round(n.start, 3), n.pitch, n.velocity) for n in inst.notes]
    played = [h for h in HITS if h["result"] != "missed"]
    # A log without velocities (an older hits.json): the curve of functional.velocity on the force.
    want = [force_to_velocity(h["force_n"], DRUM_INDEX[h["drum"]]) for h in played]
    assert got == [(h["time_s"], DRUM_TO_GM_NOTE[h["drum"]], v) for h, v in zip(played, want, strict=True)]
    # A log with velocities: those.
    logged = [dict(h, velocity=10 + 20 * k) for k, h in enumerate(HITS)]
    pm = pretty_midi.PrettyMIDI(str(write_performance_midi(logged, tmp_path / "logged.mid")))
    assert [n.velocity for n in pm.instruments[0].notes] == [10 + 20 * k for k, h in enumerate(HITS) if k != 3]


def _energy_onsets(wave, fs, frame=0.005):
    """Frames where the RMS energy jumps well above the previous 30 ms (attacks, not decays)."""
    n = int(frame * fs)
    env = np.array([np.sqrt(np.mean(wave[i : i + n] ** 2)) for i in range(0, len(wave) - n, n)])
    floor = 0.02 * env.max()
    out = []
    for i in range(6, len(env)):
        if env[i] > floor and env[i] > 3 * env[i - 6 : i].mean() + 1e-9:
            t = i * frame
            if not out or t - out[-1] > 0.1:
                out.append(t)
    return np.array(out)


def test_audio_not_silent_and_onsets_on_time(tmp_path):
    even = [dict(h, force_n=100.0) for h in HITS]  # equal loudness: this test is about timing
    wave = performance_audio(hits_to_midi(even))
    assert np.abs(wave).max() > 0.5  # normalized, not silent
    path = write_wav(wave, tmp_path / "performance.wav")
    fs, data = wavfile.read(path)
    assert fs == SAMPLE_RATE and data.dtype == np.int16
    onsets = _energy_onsets(data.astype(float) / 32767, fs)
    expected = [h["time_s"] for h in HITS if h["result"] != "missed"]
    # A frame of 5 ms marks the attack; the start of that frame may be up to 5 ms early.
    assert len(onsets) == len(expected), onsets
    assert np.all(np.abs(onsets - expected) < 0.02), onsets


def test_shift_pads_and_trims():
    wave = np.arange(10, dtype=np.float32)
    fs = 10
    assert shift(wave, -0.2, 0.5, fs).tolist() == [0, 0, 0, 1, 2]
    assert shift(wave, 0.8, 0.5, fs).tolist() == [8, 9, 0, 0, 0]


def _window_rms(wave: np.ndarray, fs: int, t: float, length_s: float = 0.05) -> float:
    a = int(t * fs)
    return float(np.sqrt(np.mean(wave[a : a + int(length_s * fs)] ** 2)))


@pytest.mark.slow
def test_played_ghost_notes_are_quieter_in_the_wav_than_the_backbeats(tmp_path, capsys):
    """``play --audio`` of the ghost-note groove: the WAV's loudness in each snare hit's window follows
    the targets' order (rank correlation; backbeats share their window with a hi-hat, ghost notes do
    not, so the test compares loudness, not velocity); the velocity-blind planner's runs against it."""
    from scipy.stats import spearmanr

    from robot_drummer.cli import main

    rho, ratio = {}, {}
    for name, extra in (("dynamics", []), ("blind", ["--no-planner-dynamics"])):
        out = tmp_path / name
        argv = ["play", "--policy", "planner", "--song", "builtin:ghost-notes", "--audio", "--out", str(out)]
        assert main([*argv, "--no-progress", *extra]) == 0
        hits = json.loads((out / "hits.json").read_text())["hits"]
        fs, data = wavfile.read(out / "performance.wav")
        wave = data.astype(float) / 32767
        snare = [h for h in hits if h["drum"] == "snare" and h["result"] == "correct"]
        assert len(snare) == 20  # 4 bars of 3 ghost notes and 2 backbeats, all played
        loud = [_window_rms(wave, fs, h["time_s"]) for h in snare]
        target = [h["target_velocity"] for h in snare]
        rho[name] = spearmanr(target, loud).statistic
        ghost = np.mean([x for x, v in zip(loud, target, strict=True) if v < 64])
        ratio[name] = np.mean([x for x, v in zip(loud, target, strict=True) if v >= 64]) / ghost
    at_least("play/ghost-notes/wav-loudness-spearman", rho["dynamics"])
    at_least("play/ghost-notes/backbeat-over-ghost-loudness", ratio["dynamics"])
    assert rho["blind"] < 0.0 and ratio["blind"] < 1.0, (rho, ratio)
    assert "velocity MAE" in capsys.readouterr().out
