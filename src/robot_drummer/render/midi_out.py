"""Executed hits → ``performance.mid``: General MIDI drum notes on channel 10.

Each hit becomes a short note on the drum's GM note (snare 38, tom1 48, tom2
45, hi-hat 42, cymbal1 49 crash, cymbal2 51 ride — ``music.kit.DRUM_TO_GM_NOTE``),
the MIDI file an electronic kit would record from the robot. On the full kit the
kick is 36, the hi-hat pedal's chick 44, and a hi-hat strike with the pedal up
(``articulation`` "open") 46. The velocity is
the hit log's ``velocity``: the peak impact force through the calibrated curve
of :mod:`robot_drummer.functional.velocity`.
"""

from __future__ import annotations

from pathlib import Path

import pretty_midi

from robot_drummer.functional.velocity import PEDAL_CURVE, force_to_velocity
from robot_drummer.music.kit import DRUM_INDEX, DRUM_TO_GM_NOTE, OPEN_HIHAT_GM_NOTE, PEDAL_INDEX, PEDAL_TO_GM_NOTE

NOTE_LENGTH_S = 0.1


def hit_velocity(hit: dict) -> int:
    """A logged hit's MIDI velocity: its ``velocity``, or (older logs) its ``force_n`` through the curve."""
    if hit.get("velocity") is not None:
        return int(hit["velocity"])
    if hit["drum"] in PEDAL_INDEX:
        return int(force_to_velocity(float(hit["force_n"]), PEDAL_INDEX[hit["drum"]], PEDAL_CURVE))
    return int(force_to_velocity(float(hit["force_n"]), DRUM_INDEX[hit["drum"]]))


def gm_note(hit: dict) -> int:
    """The GM note of a logged hit: its drum's (a pedal's on the full kit), 46 for an open hi-hat."""
    if hit.get("articulation") == "open":
        return OPEN_HIHAT_GM_NOTE
    return DRUM_TO_GM_NOTE.get(hit["drum"]) or PEDAL_TO_GM_NOTE[hit["drum"]]


def hits_to_midi(hits: list[dict], tempo_bpm: float = 120.0, name: str = "Robot Drummer") -> pretty_midi.PrettyMIDI:
    """A PrettyMIDI with one drum instrument holding the executed hits of a hit log."""
    pm = pretty_midi.PrettyMIDI(initial_tempo=tempo_bpm)
    drums = pretty_midi.Instrument(program=0, is_drum=True, name=name)
    for h in hits:
        if h.get("result") == "missed":
            continue
        t = max(0.0, float(h["time_s"]))
        drums.notes.append(
            pretty_midi.Note(
                velocity=hit_velocity(h),
                pitch=gm_note(h),
                start=t,
                end=t + NOTE_LENGTH_S,
            )
        )
    drums.notes.sort(key=lambda n: (n.start, n.pitch))
    pm.instruments.append(drums)
    return pm


def write_performance_midi(hits: list[dict], path: str | Path, tempo_bpm: float = 120.0) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    hits_to_midi(hits, tempo_bpm).write(str(tmp))
    tmp.replace(path)
    return path
