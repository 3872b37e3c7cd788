"""Test helpers: MIDI files built in code, the ../shared data folder."""

from __future__ import annotations

from pathlib import Path

import pretty_midi

SHARED = Path(__file__).resolve().parents[2] / "shared"
SHARED_MIDI = SHARED / "midi"


def make_midi(path: Path, tracks: list[list[tuple[int, float, int]]], tempo: float = 120.0, drum: bool = True) -> Path:
    """Write a MIDI file with one instrument per entry of ``tracks`` ((note, onset_s, velocity) lists)."""
    pm = pretty_midi.PrettyMIDI(initial_tempo=tempo)
    for notes in tracks:
        inst = pretty_midi.Instrument(program=0, is_drum=drum, name="Drums" if drum else "Piano")
        for note, t, v in notes:
            inst.notes.append(pretty_midi.Note(velocity=v, pitch=note, start=t, end=t + 0.05))
        pm.instruments.append(inst)
    pm.write(str(path))
    return path
