"""The music pipeline in one call: song argument → DrumTrack → mapping → ContactChain.

A *song argument* (everywhere in the CLI) is a MIDI file path or
``builtin:NAME``. :func:`load_song` returns a :class:`Song` holding every
intermediate result, so reports and training runs can record exactly what
the robot was asked to play.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot_drummer.music.arguments import is_builtin
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.features import ChainFeatures, chain_features
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.music.mapping import DrumMapping, apply_user_mapping, auto_mapping
from robot_drummer.music.midi import DrumTrack, MidiError, drum_track_from_midi, load_drum_track
from robot_drummer.music.songs import get_builtin

DEFAULT_FPS = 50.0


@dataclass(frozen=True)
class Song:
    """A song as the robot sees it."""

    name: str
    source: str
    track: DrumTrack
    mapping: DrumMapping
    chain: ContactChain
    dropped_notes: dict[str, int]

    @property
    def features(self) -> ChainFeatures:
        return chain_features(self.chain)

    def report(self) -> dict:
        """The song report (the keys of ``robot-drummer analyze --json``)."""
        f = self.features
        return {
            "path": self.source,
            "drums": f.drums,
            "entropy": round(f.entropy, 4),
            "npvi": round(f.npvi, 4),
            "bpm": round(self.track.bpm, 3),
            "polyphony": round(f.polyphony, 4),
            "hits": f.hits,
            "contact_steps": f.contact_steps,
            "duration_s": round(self.chain.duration_s, 3),
            "dropped_notes": dict(self.dropped_notes),
            "tempo_changes": self.track.tempo_changes,
            "time_signature_changes": self.track.time_signature_changes,
            "mapping": self.mapping.as_json(),
        }

    def details(self) -> dict:
        """Extra detail for the text report (not part of the JSON schema)."""
        bpms = [b for _, b in self.track.tempi]
        return {
            "hits_per_drum": self.features.hits_per_drum,
            "bpm_min": round(min(bpms), 3),
            "bpm_max": round(max(bpms), 3),
            "fps": self.chain.fps,
            "drum_instruments": self.track.drum_instruments,
        }


def load_track(spec: str | Path) -> tuple[DrumTrack, str]:
    """Drum track and display source of a song argument (path or builtin:NAME)."""
    spec = str(spec)
    if is_builtin(spec):
        try:
            song = get_builtin(spec)
        except KeyError as exc:
            raise MidiError(exc.args[0]) from None
        return drum_track_from_midi(song.to_pretty_midi(), name=song.name, source=spec), spec
    return load_drum_track(spec), spec


def song_from_track(
    track: DrumTrack,
    source: str,
    fps: float = DEFAULT_FPS,
    user_mapping: dict[int, str] | None = None,
    merge_articulations: bool = False,
) -> Song:
    """Map a drum track onto the kit and build its contact chain."""
    mapping = auto_mapping(track.pitch, merge_articulations=merge_articulations)
    if user_mapping:
        mapping = apply_user_mapping(mapping, user_mapping, set(int(p) for p in track.pitch))
    drum_of = np.array([DRUM_INDEX.get(mapping.drum_of(p) or "", -1) for p in track.pitch], dtype=np.int64)
    keep = drum_of >= 0
    dropped: Counter = Counter()
    for p in track.pitch[~keep]:
        dropped[mapping.dropped.get(int(p), "unmapped")] += 1
    if not keep.any():
        if set(int(p) for p in track.pitch) <= {35, 36}:
            raise MidiError(f"{source}: only kick-drum notes; nothing to play on the kit (the robot has no pedals)")
        raise MidiError(f"{source}: none of the drum notes map onto the kit ({mapping.describe()})")
    chain = ContactChain.from_hits(
        track.onset[keep],
        drum_of[keep],
        track.velocity[keep],
        fps=fps,
        duration_s=track.end_time,
        name=track.name,
    )
    dropped_notes = {r: int(dropped.get(r, 0)) for r in ("kick", "unmapped", "articulation", "user")}
    return Song(track.name, source, track, mapping, chain, dropped_notes)


def load_song(
    spec: str | Path,
    fps: float = DEFAULT_FPS,
    user_mapping: dict[int, str] | None = None,
    merge_articulations: bool = False,
) -> Song:
    """Load a song argument all the way to its ContactChain. Raises MidiError."""
    if fps <= 0:
        raise ValueError("fps must be positive")
    track, source = load_track(spec)
    return song_from_track(track, source, fps, user_mapping, merge_articulations)
