"""Built-in debug songs, generated in code so tests and the demo need no data files.

Each song is a few bars of a common drum pattern written on a beat grid and
rendered to a ``pretty_midi.PrettyMIDI`` with GM percussion notes on channel 10
(plus kick notes, which the kit mapping drops, as in real files).
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pretty_midi

from robot_drummer.music.arguments import BUILTIN_PREFIX

# GM notes used below.
KICK, SNARE, CLOSED_HH, PEDAL_HH, CRASH, RIDE, HIGH_TOM, LOW_TOM = 36, 38, 42, 44, 49, 51, 48, 45
OPEN_HH = 46

Hit = tuple[float, int, int]  # (beat from song start, GM note, velocity)


@dataclass(frozen=True)
class BuiltinSong:
    name: str
    bpm: float
    beats_per_bar: int
    bars: int
    description: str
    pattern: Callable[[], list[Hit]]

    def to_pretty_midi(self) -> pretty_midi.PrettyMIDI:
        """The song as a MIDI file would give it (so file and memory agree to the tick)."""
        buf = io.BytesIO()
        self._build().write(buf)
        buf.seek(0)
        return pretty_midi.PrettyMIDI(buf)

    def _build(self) -> pretty_midi.PrettyMIDI:
        pm = pretty_midi.PrettyMIDI(initial_tempo=self.bpm)
        pm.time_signature_changes.append(pretty_midi.TimeSignature(self.beats_per_bar, 4, 0.0))
        drums = pretty_midi.Instrument(program=0, is_drum=True, name="Drums")
        beat_s = 60.0 / self.bpm
        for beat, note, vel in sorted(self.pattern()):
            start = beat * beat_s
            drums.notes.append(pretty_midi.Note(velocity=vel, pitch=note, start=start, end=start + 0.1))
        pm.instruments.append(drums)
        return pm

    def write(self, path: str | Path) -> Path:
        path = Path(path)
        self._build().write(str(path))
        return path


def _rock_beat(bars: int = 4, offset_bars: int = 0) -> list[Hit]:
    hits: list[Hit] = []
    for bar in range(offset_bars, offset_bars + bars):
        b0 = 4 * bar
        for k in range(8):
            hits.append((b0 + 0.5 * k, CLOSED_HH, 90 if k % 2 == 0 else 70))
        hits += [(b0 + 1, SNARE, 100), (b0 + 3, SNARE, 100)]
        hits += [(b0 + 0, KICK, 100), (b0 + 2, KICK, 100), (b0 + 2.5, KICK, 80)]
    return hits


def _fill_groove() -> list[Hit]:
    hits: list[Hit] = [(0.0, CRASH, 110), (0.0, KICK, 110)]
    hits += [h for h in _rock_beat(bars=2) if not (h[0] == 0.0 and h[1] == CLOSED_HH)]
    # Bar 3 on the ride.
    for k in range(8):
        hits.append((8 + 0.5 * k, RIDE, 90))
    hits += [(9, SNARE, 100), (11, SNARE, 100), (8, KICK, 100), (10, KICK, 100)]
    # Bar 4: half a bar of groove, then a tom fill in 8ths.
    hits += [(12, CLOSED_HH, 90), (12.5, CLOSED_HH, 70), (13, SNARE, 100), (13.5, CLOSED_HH, 70), (12, KICK, 100)]
    hits += [(14, HIGH_TOM, 100), (14.5, HIGH_TOM, 95), (15, LOW_TOM, 105), (15.5, LOW_TOM, 110)]
    # Downbeat accent: crash + snare + low tom together (a 3-drum step).
    hits += [(16, CRASH, 120), (16, SNARE, 110), (16, LOW_TOM, 110), (16, KICK, 120)]
    return hits


def _funk_16ths() -> list[Hit]:
    hits: list[Hit] = []
    for bar in range(2):
        b0 = 4 * bar
        for k in range(16):
            hits.append((b0 + 0.25 * k, CLOSED_HH, 100 if k % 2 == 0 else 55))
        hits += [(b0 + 1, SNARE, 110), (b0 + 3, SNARE, 110)]
        hits += [(b0 + 1.75, SNARE, 40), (b0 + 2.25, SNARE, 40), (b0 + 3.75, SNARE, 45)]
        hits += [(b0 + 0, KICK, 110), (b0 + 0.75, KICK, 90), (b0 + 2.5, KICK, 100)]
    hits.append((8.0, CRASH, 110))
    return hits


def _five_four() -> list[Hit]:
    hits: list[Hit] = []
    for bar in range(4):
        b0 = 5 * bar
        for beat in range(5):
            hits.append((b0 + beat, RIDE, 95 if beat in (0, 3) else 80))
        hits += [(b0 + 1 + 2 / 3, RIDE, 70), (b0 + 3 + 2 / 3, RIDE, 70)]
        hits += [(b0 + 1, PEDAL_HH, 70), (b0 + 3, PEDAL_HH, 70)]
        hits += [(b0 + 2 + 2 / 3, SNARE, 90), (b0 + 4, SNARE, 95)]
        hits += [(b0 + 0, KICK, 100), (b0 + 3, KICK, 100)]
    return hits


def _hihat_16ths(bars: int = 4, offset_bars: int = 0) -> list[Hit]:
    """Fast rock: 16th-note hi-hat with the snare on 2 and 4 (the hi-hat keeps going under it)."""
    hits: list[Hit] = []
    for bar in range(offset_bars, offset_bars + bars):
        b0 = 4 * bar
        for k in range(16):
            hits.append((b0 + 0.25 * k, CLOSED_HH, 100 if k % 4 == 0 else 75 if k % 2 == 0 else 55))
        hits += [(b0 + 1, SNARE, 110), (b0 + 3, SNARE, 110)]
        hits += [(b0 + 0, KICK, 110), (b0 + 1.5, KICK, 90), (b0 + 2, KICK, 100)]
    return hits


def _open_hihat() -> list[Hit]:
    """The rock beat with an open hi-hat on the "and" of 2 and of 4, closed again on the next beat (the full
    kit's articulations: the left foot lifts the pedal for the open notes)."""
    hits: list[Hit] = []
    for bar in range(4):
        b0 = 4 * bar
        for k in range(8):
            note = OPEN_HH if k in (3, 7) else CLOSED_HH
            hits.append((b0 + 0.5 * k, note, 100 if note == OPEN_HH else 90 if k % 2 == 0 else 70))
        hits += [(b0 + 1, SNARE, 100), (b0 + 3, SNARE, 100)]
        hits += [(b0 + 0, KICK, 100), (b0 + 2, KICK, 100), (b0 + 2.5, KICK, 80)]
    return hits


def _tom_fill(b0: float, long: bool = False) -> list[Hit]:
    """One bar ending in a 16th-note fill down the toms (snare → tom1 → tom2), two bars' worth if long."""
    hits: list[Hit] = []
    if long:
        for k in range(8):
            hits.append((b0 + 0.5 * k, SNARE if k % 2 else HIGH_TOM, 100))
        b0 += 4
    hits += [(b0 + 0.5 * k, CLOSED_HH, 85) for k in range(4)] + [(b0 + 1, SNARE, 105)]
    for k, note in enumerate([SNARE, SNARE, HIGH_TOM, HIGH_TOM, HIGH_TOM, LOW_TOM, LOW_TOM, LOW_TOM]):
        hits.append((b0 + 2 + 0.25 * k, note, 95 + 2 * k))
    return hits


def _tom_fills() -> list[Hit]:
    hits: list[Hit] = []
    for phrase in range(2):
        b0 = 8 * phrase
        hits += _rock_beat(bars=1, offset_bars=2 * phrase) + _tom_fill(b0 + 4)
    hits.append((16.0, CRASH, 120))
    return hits


def _crash_accents() -> list[Hit]:
    """Accents: crash + snare on downbeats (with the hi-hat: three drums at once), 8th hi-hat between."""
    hits: list[Hit] = []
    for bar in range(4):
        b0 = 4 * bar
        hits += [(b0, CRASH, 120), (b0, SNARE, 115), (b0, CLOSED_HH, 90), (b0, KICK, 120)]
        for k in range(1, 8):
            hits.append((b0 + 0.5 * k, CLOSED_HH, 85))
        hits += [(b0 + 1, SNARE, 100), (b0 + 3, SNARE, 100), (b0 + 2.5, CRASH, 110), (b0 + 2.5, SNARE, 105)]
    return hits


def _humanize(hits: list[Hit], bpm: float, seed: int, jitter_ms: float = 8.0, velocity_sd: float = 9.0) -> list[Hit]:
    """Timing jitter (uniform ± jitter_ms) and velocity variation as played by a person (seeded): a
    Gaussian spread of ``velocity_sd`` MIDI units around each written velocity, on top of the
    pattern's own accents (no two strokes alike, as a drummer plays them)."""
    import random

    rng = random.Random(seed)
    beat_per_ms = bpm / 60_000.0
    out = []
    for beat, note, vel in hits:
        b = max(0.0, beat + rng.uniform(-jitter_ms, jitter_ms) * beat_per_ms)
        out.append((b, note, max(1, min(127, round(vel + rng.gauss(0.0, velocity_sd))))))
    return out


def _ghost_groove() -> list[Hit]:
    """Dynamics: accented quarter-note hi-hats over soft off-beats, loud backbeats, ghost snares between."""
    hits: list[Hit] = [(0.0, CRASH, 115)]
    for bar in range(4):
        b0 = 4 * bar
        hits += [(b0 + 0.5 * k, CLOSED_HH, 105 if k % 2 == 0 else 55) for k in range(8) if bar or k]
        hits += [(b0 + 1, SNARE, 122), (b0 + 3, SNARE, 122)]
        hits += [(b0 + 0.75, SNARE, 28), (b0 + 2.25, SNARE, 32), (b0 + 2.75, SNARE, 25)]
        hits += [(b0, KICK, 110), (b0 + 1.5, KICK, 90), (b0 + 2.5, KICK, 100)]
    hits.append((16.0, CRASH, 120))
    return hits


def _full_song() -> list[Hit]:
    """A 3½-minute rock song at 124 BPM: intro, verses, choruses on the ride with crashes, fills, bridge, outro."""
    hits: list[Hit] = []
    bar = 0

    def groove(n: int, ride: bool = False, sixteenths: bool = False) -> None:
        nonlocal bar
        for _ in range(n):
            b0 = 4 * bar
            if sixteenths:
                hits.extend(h for h in _hihat_16ths(1, bar))
            else:
                cymbal = RIDE if ride else CLOSED_HH
                hits.extend((b0 + 0.5 * k, cymbal, 95 if k % 2 == 0 else 75) for k in range(8))
                hits.extend([(b0 + 1, SNARE, 105), (b0 + 3, SNARE, 105), (b0, KICK, 110), (b0 + 2, KICK, 105)])
            bar += 1

    def fill(long: bool = False) -> None:
        nonlocal bar
        hits.extend(_tom_fill(4 * bar, long))
        bar += 2 if long else 1
        hits.append((4 * bar, CRASH, 120))  # the next section starts on a crash

    hits.append((0.0, CRASH, 115))
    groove(3)
    fill()  # intro: 4 bars
    for verse in range(3):
        groove(15, sixteenths=verse == 2)
        fill()
        groove(15, ride=True)  # chorus
        for k in range(0, 15, 4):
            hits.append((4 * (bar - 15 + k), CRASH, 118))
        fill(long=verse == 1)
    groove(7, ride=True)  # outro
    hits += [(4 * bar, CRASH, 125), (4 * bar, SNARE, 120), (4 * bar, LOW_TOM, 120)]
    return hits


BUILTIN_SONGS: dict[str, BuiltinSong] = {
    s.name: s
    for s in (
        BuiltinSong(
            "rock-beat", 100.0, 4, 4, "straight rock beat: hi-hat 8ths, snare on 2 and 4", lambda: _rock_beat(4)
        ),
        BuiltinSong("fill-groove", 110.0, 4, 4, "rock groove with ride bar, tom fill and crash accents", _fill_groove),
        BuiltinSong("funk-16ths", 96.0, 4, 2, "16th-note funk hi-hat with ghost snares", _funk_16ths),
        BuiltinSong("five-four", 160.0, 5, 4, "5/4 jazz pattern on the ride with hi-hat foot", _five_four),
        # Harder songs that look like real music (planner and guided-RL benchmarks).
        BuiltinSong("hihat-140", 144.0, 4, 4, "fast rock: 16th-note hi-hat at 144 BPM, snare backbeats", _hihat_16ths),
        BuiltinSong("tom-fills", 120.0, 4, 4, "rock groove with 16th-note fills across snare, tom1, tom2", _tom_fills),
        BuiltinSong("crash-accents", 112.0, 4, 4, "crash + snare + hi-hat accents (3-drum chords)", _crash_accents),
        BuiltinSong(
            "ghost-notes",
            92.0,
            4,
            4,
            "dynamics: hi-hat accents (105 / 55), backbeats at 122, ghost snares at 25–32",
            _ghost_groove,
        ),
        BuiltinSong(
            "humanized",
            100.0,
            4,
            4,
            "the rock beat with a drummer's ±8 ms timing and velocity spread (σ 9)",
            lambda: _humanize(_rock_beat(4), 100.0, seed=7),
        ),
        BuiltinSong(
            "open-hihat", 100.0, 4, 4, "the rock beat with open hi-hats on the and of 2 and 4 (--kit full)", _open_hihat
        ),
        BuiltinSong(
            "full-song", 124.0, 4, 109, "3½ min: intro, verses, ride choruses with crashes, fills, outro", _full_song
        ),
    )
}
DEFAULT_SONG = "rock-beat"


def get_builtin(name: str) -> BuiltinSong:
    if name.startswith(BUILTIN_PREFIX):
        name = name[len(BUILTIN_PREFIX) :]
    try:
        return BUILTIN_SONGS[name]
    except KeyError:
        raise KeyError(f"unknown built-in song {name!r} (available: {', '.join(BUILTIN_SONGS)})") from None
