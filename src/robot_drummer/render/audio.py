"""Audio of a performance: FluidSynth with the General MIDI soundfont pretty_midi ships.

Drums play on channel 10 / bank 128 (pretty_midi selects the percussion bank
for ``is_drum`` instruments). ``with_band`` mixes in the original song's other
instruments so one hears the robot drumming along.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pretty_midi

SAMPLE_RATE = 44100


def synthesize(pm: pretty_midi.PrettyMIDI, fs: int = SAMPLE_RATE) -> np.ndarray:
    """Mono float waveform of a PrettyMIDI through FluidSynth (TimGM6mb.sf2)."""
    try:
        import fluidsynth  # noqa: F401  (pyfluidsynth; needs Debian libfluidsynth3)
    except ImportError as exc:
        raise RuntimeError(f"FluidSynth is not available ({exc}); install Debian libfluidsynth3 (make does)") from None
    if not any(inst.notes for inst in pm.instruments):
        return np.zeros(int(fs * max(pm.get_end_time(), 0.1)), dtype=np.float32)
    return pm.fluidsynth(fs=fs).astype(np.float32)


def band_of(pm: pretty_midi.PrettyMIDI) -> pretty_midi.PrettyMIDI:
    """A copy of the song with its drum instruments removed."""
    out = pretty_midi.PrettyMIDI(initial_tempo=120.0)
    out.instruments = [inst for inst in pm.instruments if not inst.is_drum and inst.notes]
    return out


def performance_audio(
    drums: pretty_midi.PrettyMIDI, band: pretty_midi.PrettyMIDI | None = None, fs: int = SAMPLE_RATE
) -> np.ndarray:
    """Robot drums (plus the band, quieter) mixed to a peak-normalized mono waveform."""
    wave = synthesize(drums, fs)
    if band is not None and any(i.notes for i in band.instruments):
        b = synthesize(band, fs) * 0.6
        n = max(len(wave), len(b))
        wave = np.pad(wave, (0, n - len(wave))) + np.pad(b, (0, n - len(b)))
    peak = float(np.abs(wave).max()) if wave.size else 0.0
    return wave / peak * 0.9 if peak > 0 else wave


def write_wav(wave: np.ndarray, path: str | Path, fs: int = SAMPLE_RATE) -> Path:
    """16-bit PCM WAV, written atomically."""
    from scipy.io import wavfile

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.wav")
    wavfile.write(tmp, fs, (np.clip(wave, -1, 1) * 32767).astype(np.int16))
    tmp.replace(path)
    return path


def shift(wave: np.ndarray, start_s: float, duration_s: float, fs: int = SAMPLE_RATE) -> np.ndarray:
    """The part of ``wave`` (time 0 = song start) from ``start_s`` lasting ``duration_s``, zero-padded."""
    n = int(round(duration_s * fs))
    off = int(round(start_s * fs))
    out = np.zeros(n, dtype=np.float32)
    src0, dst0 = max(off, 0), max(-off, 0)
    m = max(0, min(n - dst0, len(wave) - src0))
    if m:
        out[dst0 : dst0 + m] = wave[src0 : src0 + m]
    return out
