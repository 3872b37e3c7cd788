"""The music pipeline in one call: song argument → DrumTrack → mapping → ContactChain.

A *song argument* (everywhere in the CLI) is a MIDI file path or
``builtin:NAME``. :func:`load_song` returns a :class:`Song` holding every
intermediate result, so reports and training runs can record exactly what
the robot was asked to play.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot_drummer.music.arguments import is_builtin
from robot_drummer.music.chain import ContactChain, quantize
from robot_drummer.music.features import ChainFeatures, chain_features, polyphony_percent
from robot_drummer.music.feet import FeetPart
from robot_drummer.music.kit import DRUM_INDEX, KITS, OPEN_HIHAT_NOTES, PEDAL_INDEX, PEDALS
from robot_drummer.music.mapping import DrumMapping, MappingError, apply_user_mapping, auto_mapping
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
    kit: str = "paper"
    feet: FeetPart | None = None  # the full kit's; None on the paper's

    @property
    def features(self) -> ChainFeatures:
        """The paper's features of what the kit plays (on the full kit: sticks and pedals); polyphony is
        the sticks' (steps asking more than two stick drums)."""
        if self.feet is None:
            return chain_features(self.chain)
        whole = chain_features(whole_kit_chain(self.chain, self.feet.chain))
        return dataclasses.replace(whole, polyphony=polyphony_percent(self.chain))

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
            "kit": self.kit,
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


def whole_kit_chain(chain: ContactChain, feet: ContactChain) -> ContactChain:
    """One chain over the stick drums and the pedals (DRUMS + PEDALS): what the full kit is asked to play."""
    steps = np.union1d(chain.steps, feet.steps)
    width = chain.width + feet.width
    drums = np.zeros((steps.size, width), bool)
    vel = np.zeros((steps.size, width), np.int64)
    onsets = np.full((steps.size, width), np.nan)
    for part, cols in ((chain, slice(0, chain.width)), (feet, slice(chain.width, width))):
        rows = np.searchsorted(steps, part.steps)
        drums[rows, cols], vel[rows, cols], onsets[rows, cols] = part.drums, part.velocities, part.onset_times
    return ContactChain(
        steps,
        drums,
        vel,
        fps=chain.fps,
        num_steps=max(chain.num_steps, feet.num_steps),
        name=chain.name,
        onset_times=onsets,
        drum_names=chain.drum_names + feet.drum_names,
    )


def _feet_part(track: DrumTrack, mapping: DrumMapping, fps: float) -> tuple[ContactChain, np.ndarray]:
    """The feet's chain (PEDALS) of a full-kit song, and the notes that reach the pedals."""
    pedal_of = np.array([PEDAL_INDEX.get(mapping.drum_of(p) or "", -1) for p in track.pitch], dtype=np.int64)
    on = pedal_of >= 0
    feet = ContactChain.from_hits(
        track.onset[on],
        pedal_of[on],
        track.velocity[on],
        fps=fps,
        duration_s=track.end_time,
        name=track.name,
        drum_names=PEDALS,
    )
    return feet, on


def _hihat_open(track: DrumTrack, keep: np.ndarray, drum_of: np.ndarray, chain: ContactChain) -> np.ndarray:
    """``[T]`` bool: the chain's hi-hat targets whose notes are open (46, 26) — any of those merged into the step."""
    out = np.zeros(chain.num_steps, bool)
    hihat = keep & (drum_of == DRUM_INDEX["hihat"]) & np.isin(track.pitch, list(OPEN_HIHAT_NOTES))
    steps = np.minimum(np.maximum(quantize(track.onset[hihat], fps=chain.fps), 0), chain.num_steps - 1)
    out[steps] = True
    return out


def _check_kit(mapping: DrumMapping, kit: str) -> None:
    if kit == "paper" and (pedal := next((n for n, d in mapping.notes.items() if d in PEDALS), None)) is not None:
        raise MappingError(
            f"note {pedal} → {mapping.notes[pedal]}: a pedal of the full kit (play/evaluate/view --kit full)"
        )


def song_from_track(
    track: DrumTrack,
    source: str,
    fps: float = DEFAULT_FPS,
    user_mapping: dict[int, str] | None = None,
    merge_articulations: bool = False,
    kit: str = "paper",
) -> Song:
    """Map a drum track onto ``kit`` (KITS) and build its contact chain (and the feet's, on the full kit)."""
    if kit not in KITS:
        raise ValueError(f"kit must be one of {KITS}, got {kit!r}")
    mapping = auto_mapping(track.pitch, merge_articulations=merge_articulations, kit=kit)
    if user_mapping:
        mapping = apply_user_mapping(mapping, user_mapping, set(int(p) for p in track.pitch))
    _check_kit(mapping, kit)
    drum_of = np.array([DRUM_INDEX.get(mapping.drum_of(p) or "", -1) for p in track.pitch], dtype=np.int64)
    keep = drum_of >= 0
    feet, on_feet = _feet_part(track, mapping, fps) if kit == "full" else (None, np.zeros_like(keep))
    dropped: Counter = Counter()
    for p in track.pitch[~keep & ~on_feet]:
        dropped[mapping.dropped.get(int(p), "unmapped")] += 1
    if not keep.any() and kit == "full" and on_feet.any():
        raise MidiError(f"{source}: only pedal notes; the sticks would have nothing to play")
    if not keep.any():
        if set(int(p) for p in track.pitch) <= {35, 36}:
            raise MidiError(
                f"{source}: only kick-drum notes; nothing to play on the paper's kit (--kit full has the kick)"
            )
        raise MidiError(f"{source}: none of the drum notes map onto the kit ({mapping.describe()})")
    chain = ContactChain.from_hits(
        track.onset[keep],
        drum_of[keep],
        track.velocity[keep],
        fps=fps,
        duration_s=track.end_time,
        name=track.name,
    )
    if feet is not None:  # one length: every per-step view of the song has one T
        n = max(chain.num_steps, feet.num_steps)
        chain, feet = chain.with_num_steps(n), feet.with_num_steps(n)
    dropped_notes = {r: int(dropped.get(r, 0)) for r in ("kick", "unmapped", "articulation", "user")}
    part = None if feet is None else FeetPart(feet, _hihat_open(track, keep, drum_of, chain))
    return Song(track.name, source, track, mapping, chain, dropped_notes, kit, part)


def load_song(
    spec: str | Path,
    fps: float = DEFAULT_FPS,
    user_mapping: dict[int, str] | None = None,
    merge_articulations: bool = False,
    kit: str = "paper",
) -> Song:
    """Load a song argument all the way to its ContactChain (on ``kit``, KITS). Raises MidiError."""
    if fps <= 0:
        raise ValueError("fps must be positive")
    track, source = load_track(spec)
    return song_from_track(track, source, fps, user_mapping, merge_articulations, kit)
