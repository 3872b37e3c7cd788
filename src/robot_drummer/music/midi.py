"""MIDI file → :class:`DrumTrack`: every drum note of the file, merged.

Real files split drums over several tracks (kick/snare/cymbals as separate
instruments), so the notes of every drum instrument (channel 10, which
pretty_midi reports as ``is_drum``) are merged into one time-sorted list.
Times are in seconds, so tempo and time-signature changes are already
honoured by pretty_midi; their counts are kept for the song report.

Errors in the input are raised as :class:`MidiError` with a message meant for
a user (it names the file and the problem), never as a library traceback.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import mido
import numpy as np
import pretty_midi

from robot_drummer.errors import UsageError


class MidiError(UsageError, ValueError):
    """An input MIDI file that cannot be used (missing, corrupt, without drums)."""


@dataclass(frozen=True)
class DrumTrack:
    """All drum notes of a song, sorted by onset.

    Attributes:
        name: song name (file stem or built-in name).
        pitch, onset, offset, velocity: per-note arrays of shape ``[K]``
            (MIDI note number, start and end time in seconds, MIDI velocity).
        tempi: tempo events ``[(time_s, bpm), ...]`` (at least one).
        time_signatures: ``[(time_s, numerator, denominator), ...]``.
        end_time: end of the song in seconds (last event of any track).
        drum_instruments: how many drum instruments were merged.
        source_instruments: names of those instruments, for the report.
    """

    name: str
    pitch: np.ndarray
    onset: np.ndarray
    offset: np.ndarray
    velocity: np.ndarray
    tempi: list[tuple[float, float]]
    time_signatures: list[tuple[float, int, int]] = field(default_factory=list)
    end_time: float = 0.0
    drum_instruments: int = 1
    source_instruments: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.pitch.shape[0])

    @property
    def bpm(self) -> float:
        """The file's first tempo."""
        return self.tempi[0][1]

    @property
    def tempo_changes(self) -> int:
        """Number of tempo events that change the tempo (the first one excluded)."""
        return _count_changes([round(b, 3) for _, b in self.tempi])

    @property
    def time_signature_changes(self) -> int:
        """Number of time-signature events that change the metre (first excluded)."""
        return _count_changes([(n, d) for _, n, d in self.time_signatures])

    def stretched(self, tempo: float) -> DrumTrack:
        """The same notes played at ``tempo`` × the tempo (1.1: 10 % faster; every time divided by it)."""
        if not tempo > 0:
            raise ValueError("tempo must be positive")
        return replace(
            self,
            onset=self.onset / tempo,
            offset=self.offset / tempo,
            tempi=[(t / tempo, bpm * tempo) for t, bpm in self.tempi],
            time_signatures=[(t / tempo, n, d) for t, n, d in self.time_signatures],
            end_time=self.end_time / tempo,
        )


def _count_changes(values: list) -> int:
    return sum(1 for a, b in zip(values, values[1:], strict=False) if a != b)


def read_midi(path: str | Path) -> pretty_midi.PrettyMIDI:
    """Parse a MIDI file with pretty_midi, turning every failure into MidiError."""
    path = Path(path)
    if not path.exists():
        raise MidiError(f"{path}: no such file")
    if path.is_dir():
        raise MidiError(f"{path}: is a directory, not a MIDI file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MidiError(f"{path}: cannot read file ({exc.strerror or exc})") from None
    if not data:
        raise MidiError(f"{path}: file is empty")
    if data.startswith(b"RIFF") and data[8:12] == b"RMID" and b"MThd" in data:
        data = data[data.index(b"MThd") :]  # RIFF-wrapped MIDI (.rmi): the SMF is inside
    if not data.startswith(b"MThd"):
        raise MidiError(f"{path}: not a MIDI file (no MThd header)")
    try:
        with warnings.catch_warnings():
            # pretty_midi warns about meta events on non-zero tracks, which is
            # normal in real files and not actionable by the user.
            warnings.simplefilter("ignore")
            mid = mido.MidiFile(file=io.BytesIO(data))
            _lengthen_zero_length_notes(mid)
            return pretty_midi.PrettyMIDI(mido_object=mid)
    except Exception as exc:  # mido/pretty_midi raise many types on bad bytes
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MidiError(f"{path}: corrupt or truncated MIDI file ({reason})") from None


def _lengthen_zero_length_notes(mid: mido.MidiFile) -> int:
    """Move note-offs that share the tick of their note-on one tick later, in place.

    Drum files often close a hit in the same tick it starts; pretty_midi
    treats such a note-off as belonging to a later note and drops the hit.
    Returns how many notes were lengthened.
    """
    fixed = 0
    for track in mid.tracks:
        abs_t, now = [], 0
        for msg in track:
            now += msg.time
            abs_t.append(now)
        open_at: dict[tuple[int, int], int] = {}
        shift = [0] * len(track)
        for i, msg in enumerate(track):
            if msg.type == "note_on" and msg.velocity > 0:
                open_at[(msg.channel, msg.note)] = abs_t[i]
            elif msg.type in ("note_off", "note_on"):
                key = (msg.channel, msg.note)
                if open_at.get(key) == abs_t[i]:
                    shift[i] = 1
                    fixed += 1
                open_at.pop(key, None)
        if any(shift):
            events = sorted(
                ((t + sh, i, m) for i, (t, sh, m) in enumerate(zip(abs_t, shift, track, strict=False))),
                key=lambda e: (e[0], e[1]),
            )
            prev = 0
            for k, (t, _, m) in enumerate(events):
                track[k] = m.copy(time=t - prev)
                prev = t
    return fixed


def drum_track_from_midi(pm: pretty_midi.PrettyMIDI, name: str, source: str | None = None) -> DrumTrack:
    """Merge the notes of every drum instrument of ``pm`` into one DrumTrack.

    Falls back to instruments whose name says "drum"/"perc" when no instrument
    is on channel 10 (some fan transcriptions put drums on another channel).
    Raises MidiError when the file has no drum notes at all.
    """
    label = source or name
    drums = [inst for inst in pm.instruments if inst.is_drum and inst.notes]
    if not drums:
        drums = [
            inst
            for inst in pm.instruments
            if inst.notes and any(k in (inst.name or "").lower() for k in ("drum", "perc"))
        ]
    if not drums:
        raise MidiError(f"{label}: no drum notes (no instrument on MIDI channel 10)")
    notes = [n for inst in drums for n in inst.notes]
    notes.sort(key=lambda n: (n.start, n.pitch))
    pitch = np.array([n.pitch for n in notes], dtype=np.int64)
    onset = np.array([n.start for n in notes], dtype=np.float64)
    offset = np.array([n.end for n in notes], dtype=np.float64)
    velocity = np.array([n.velocity for n in notes], dtype=np.int64)
    times, bpms = pm.get_tempo_changes()
    tempi = [(float(t), float(b)) for t, b in zip(times, bpms, strict=False)] or [(0.0, 120.0)]
    sigs = [(float(ts.time), int(ts.numerator), int(ts.denominator)) for ts in pm.time_signature_changes]
    end_time = max(float(pm.get_end_time()), float(offset.max()))
    return DrumTrack(
        name=name,
        pitch=pitch,
        onset=onset,
        offset=offset,
        velocity=velocity,
        tempi=tempi,
        time_signatures=sigs,
        end_time=end_time,
        drum_instruments=len(drums),
        source_instruments=tuple(inst.name or f"program {inst.program}" for inst in drums),
    )


def load_drum_track(path: str | Path) -> DrumTrack:
    """Read a MIDI file and return its merged drum notes."""
    path = Path(path)
    return drum_track_from_midi(read_midi(path), name=path.stem, source=str(path))
