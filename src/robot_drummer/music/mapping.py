"""Song-specific mapping of GM percussion notes onto the six kit drums.

The automatic mapping (``auto_mapping``) follows the paper's rules, made exact:

1. Kick notes (35, 36) are dropped ("kick"); notes with no kit class
   (cowbell, tambourine, ...) are dropped ("unmapped").
2. Snare family (37/38/40) → snare; hi-hat family (22/26/42/44/46) → hihat.
3. Toms: the song's two most used tom notes become tom1 (the higher) and
   tom2 (the lower). Further tom notes fold onto the nearer of the two by
   pitch rank, so fills are not lost when ``merge_articulations`` is on.
4. Cymbals: the most used crash-like voice → cymbal1, the most used ride-like
   voice → cymbal2; when a song has only one kind, its two most used voices
   fill both slots. Further voices fold onto the slot of their kind.
5. Articulations: when several notes end up on one drum, only the most
   frequent one is kept (ties: the lower note) and the others are dropped
   ("articulation"), as in the paper; ``merge_articulations=True`` keeps them
   all on that drum instead.

On the full kit (``kit="full"``) kick notes go to the kick pedal and note 44
to the hi-hat pedal (both played by the feet), and every other hi-hat note
stays on the hi-hat: open and closed are its articulations, played by the
pedal's state, so they are never dropped.

A user mapping (``load_mapping_file``, TOML ``note = "drum"``) overrides the
automatic result note by note; ``"none"`` drops a note.
"""

from __future__ import annotations

import tomllib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robot_drummer.errors import UsageError
from robot_drummer.music.kit import (
    CRASH_VOICES,
    CYMBAL_VOICE,
    DRUMS,
    PEDALS,
    RIDE_VOICES,
    TOM_RANK,
    note_class,
)

DROP = "none"
# Every drum a note can be mapped to, in display order: the stick drums, then the pedals (full kit).
KIT_ORDER: dict[str, int] = {d: i for i, d in enumerate((*DRUMS, *PEDALS))}
DROP_REASONS = ("kick", "unmapped", "articulation", "user")


class MappingError(UsageError, ValueError):
    """A note → drum mapping file that cannot be used (one line)."""


@dataclass(frozen=True)
class DrumMapping:
    """The note → kit-drum mapping of one song.

    Attributes:
        notes: kept notes, ``{midi_note: drum_name}``.
        dropped: ``{midi_note: reason}`` for every note of the song not kept;
            reason is one of ``DROP_REASONS``.
        source: "auto", or "auto+user" when a mapping file was applied.
    """

    notes: dict[int, str]
    dropped: dict[int, str] = field(default_factory=dict)
    source: str = "auto"

    def drum_of(self, note: int) -> str | None:
        return self.notes.get(int(note))

    def as_json(self) -> dict[str, str]:
        """JSON-friendly view: ``{"38": "snare", ...}`` sorted by note."""
        return {str(n): d for n, d in sorted(self.notes.items())}

    def describe(self) -> str:
        """One-line summary, e.g. ``38→snare 42→hihat | dropped: 36 kick``."""
        kept = " ".join(f"{n}→{d}" for n, d in sorted(self.notes.items(), key=lambda x: (KIT_ORDER[x[1]], x[0])))
        text = kept or "(nothing)"
        if self.dropped:
            text += " | dropped: " + ", ".join(f"{n} {r}" for n, r in sorted(self.dropped.items()))
        return text


def _assign_toms(counts: Counter) -> dict[int, str]:
    toms = [n for n in counts if note_class(n) == "tom"]
    if not toms:
        return {}
    top = sorted(toms, key=lambda n: (-counts[n], TOM_RANK[n]))[:2]
    top.sort(key=lambda n: TOM_RANK[n])  # higher-pitched first
    out = {top[0]: "tom1"}
    if len(top) == 2:
        out[top[1]] = "tom2"
    for n in toms:
        if n in out:
            continue
        if len(top) == 1:
            out[n] = "tom1"
        else:
            # Nearer tom by rank; ties go to the lower drum (tom2).
            d1 = abs(TOM_RANK[n] - TOM_RANK[top[0]])
            d2 = abs(TOM_RANK[n] - TOM_RANK[top[1]])
            out[n] = "tom1" if d1 < d2 else "tom2"
    return out


def _assign_cymbals(counts: Counter) -> dict[int, str]:
    voice_counts: Counter = Counter()
    for n in counts:
        if note_class(n) == "cymbal":
            voice_counts[CYMBAL_VOICE[n]] += counts[n]
    if not voice_counts:
        return {}

    def ranked(kinds: tuple[str, ...]) -> list[str]:
        return sorted((v for v in voice_counts if v in kinds), key=lambda v: (-voice_counts[v], v))

    crashes, rides = ranked(CRASH_VOICES), ranked(RIDE_VOICES)
    slot_of: dict[str, str] = {}
    if crashes and rides:
        slot_of[crashes[0]] = "cymbal1"
        slot_of[rides[0]] = "cymbal2"
    elif crashes:
        slot_of[crashes[0]] = "cymbal1"
        if len(crashes) > 1:
            slot_of[crashes[1]] = "cymbal2"
    else:
        slot_of[rides[0]] = "cymbal2"
        if len(rides) > 1:
            slot_of[rides[1]] = "cymbal1"
    for v in voice_counts:
        if v not in slot_of:
            kind_slot = "cymbal1" if v in CRASH_VOICES else "cymbal2"
            slot_of[v] = kind_slot if kind_slot in slot_of.values() else next(iter(slot_of.values()))
    return {n: slot_of[CYMBAL_VOICE[n]] for n in counts if note_class(n) == "cymbal"}


def auto_mapping(pitches: np.ndarray, merge_articulations: bool = False, kit: str = "paper") -> DrumMapping:
    """Automatic mapping for a song with the given note numbers (one per note) onto ``kit`` (KITS)."""
    counts = Counter(int(p) for p in np.asarray(pitches).ravel())
    candidates: dict[int, str] = {}
    dropped: dict[int, str] = {}
    for n in counts:
        cls = note_class(n, kit)
        if cls == "kick" and kit == "full":
            candidates[n] = "kick"
        elif cls == "hihat_pedal":
            candidates[n] = cls
        elif cls == "kick":
            dropped[n] = "kick"
        elif cls == "unmapped":
            dropped[n] = "unmapped"
        elif cls in ("snare", "hihat"):
            candidates[n] = cls
    candidates.update(_assign_toms(counts))
    candidates.update(_assign_cymbals(counts))
    if not merge_articulations:
        # The full kit keeps every hi-hat note: open and closed are the pedal's to play.
        for drum in DRUMS if kit == "paper" else tuple(d for d in DRUMS if d != "hihat"):
            on_drum = [n for n, d in candidates.items() if d == drum]
            if len(on_drum) > 1:
                keep = min(on_drum, key=lambda n: (-counts[n], n))
                for n in on_drum:
                    if n != keep:
                        del candidates[n]
                        dropped[n] = "articulation"
    return DrumMapping(notes=dict(sorted(candidates.items())), dropped=dict(sorted(dropped.items())))


def load_mapping_file(path: str | Path) -> dict[int, str]:
    """Read a user mapping: TOML with note numbers as keys, drum names as values.

    Either top-level keys or a ``[mapping]`` table::

        [mapping]
        38 = "snare"
        37 = "snare"
        52 = "cymbal1"
        54 = "none"   # drop tambourine

    Raises ValueError with a user-facing message on any problem.
    """
    path = Path(path)
    if not path.is_file():
        raise MappingError(f"{path}: no such mapping file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise MappingError(f"{path}: not a valid TOML mapping file ({exc})") from None
    table = data.get("mapping", data)
    if not isinstance(table, dict) or not table:
        raise MappingError(f"{path}: mapping file has no 'note = \"drum\"' entries")
    out: dict[int, str] = {}
    for key, value in table.items():
        try:
            note = int(key)
        except ValueError:
            raise MappingError(f"{path}: key {key!r} is not a MIDI note number") from None
        if not 0 <= note <= 127:
            raise MappingError(f"{path}: note {note} is outside 0..127")
        if not isinstance(value, str) or (value not in KIT_ORDER and value != DROP):
            raise MappingError(
                f"{path}: note {note}: unknown drum {value!r} (use one of {', '.join(KIT_ORDER)}, or 'none')"
            )
        out[note] = value
    return out


def apply_user_mapping(auto: DrumMapping, user: dict[int, str], song_notes: set[int]) -> DrumMapping:
    """Override ``auto`` note by note with ``user`` (only notes the song contains matter)."""
    notes = dict(auto.notes)
    dropped = dict(auto.dropped)
    for note, drum in user.items():
        if note not in song_notes:
            continue
        if drum == DROP:
            notes.pop(note, None)
            dropped[note] = "user"
        else:
            notes[note] = drum
            dropped.pop(note, None)
    return DrumMapping(notes=dict(sorted(notes.items())), dropped=dict(sorted(dropped.items())), source="auto+user")
