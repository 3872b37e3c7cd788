"""The six-piece kit and the General MIDI percussion notes that can land on it.

The kit is the paper's (Figure 2): snare, two toms, hi-hat and two cymbals.
The drum order below is the column order of every ``[T, 6]`` array in the
project (targets, velocities, hits).

Each GM percussion note is given a *class* (which kit drum it can become) and,
for toms and cymbals, a *voice* (which physical instrument it is) plus a height
rank for toms. Notes outside the table have no kit drum and are dropped as
"unmapped"; on the paper's kit kick notes are dropped as "kick".

The *full* kit (``--kit full``, :data:`KITS`) adds the two pedals the robot's
feet play (:data:`PEDALS`, the column order of every ``[T, 2]`` array of the
feet): the kick drum (notes 35/36, right foot) and the hi-hat pedal's
"chick" (note 44, left foot); the hi-hat's open notes (46, 26) and closed
notes (42, 22) stay one stick drum whose articulation is the pedal's state.
"""

from __future__ import annotations

DRUMS: tuple[str, ...] = ("snare", "tom1", "tom2", "hihat", "cymbal1", "cymbal2")
NUM_DRUMS = len(DRUMS)
DRUM_INDEX: dict[str, int] = {name: i for i, name in enumerate(DRUMS)}

# One GM note per kit drum, used when the robot's hits are written back as MIDI.
DRUM_TO_GM_NOTE: dict[str, int] = {
    "snare": 38,
    "tom1": 48,
    "tom2": 45,
    "hihat": 42,
    "cymbal1": 49,
    "cymbal2": 51,
}

KICK_NOTES = frozenset({35, 36})

# "paper": the six stick drums, kicks dropped (the paper); "full": + kick drum and hi-hat pedal.
KITS: tuple[str, ...] = ("paper", "full")
PEDALS: tuple[str, ...] = ("kick", "hihat_pedal")
PEDAL_INDEX: dict[str, int] = {name: i for i, name in enumerate(PEDALS)}
# The foot that plays each pedal (a right-handed drummer's): the robot's side of its leg joints.
PEDAL_FOOT: dict[str, str] = {"kick": "right", "hihat_pedal": "left"}
PEDAL_TO_GM_NOTE: dict[str, int] = {"kick": 36, "hihat_pedal": 44}
PEDAL_HIHAT_NOTE = 44
# Hi-hat articulations on the full kit: struck with the pedal up (open) or down (closed).
OPEN_HIHAT_NOTES = frozenset({26, 46})
OPEN_HIHAT_GM_NOTE = 46

GM_NOTE_NAMES: dict[int, str] = {
    22: "Hi-Hat Closed Edge (Roland)",
    26: "Hi-Hat Open Edge (Roland)",
    35: "Acoustic Bass Drum",
    36: "Bass Drum 1",
    37: "Side Stick",
    38: "Acoustic Snare",
    39: "Hand Clap",
    40: "Electric Snare",
    41: "Low Floor Tom",
    42: "Closed Hi-Hat",
    43: "High Floor Tom",
    44: "Pedal Hi-Hat",
    45: "Low Tom",
    46: "Open Hi-Hat",
    47: "Low-Mid Tom",
    48: "Hi-Mid Tom",
    49: "Crash Cymbal 1",
    50: "High Tom",
    51: "Ride Cymbal 1",
    52: "Chinese Cymbal",
    53: "Ride Bell",
    54: "Tambourine",
    55: "Splash Cymbal",
    56: "Cowbell",
    57: "Crash Cymbal 2",
    58: "Floor Tom Rim (Roland) / Vibraslap",
    59: "Ride Cymbal 2",
}

# Articulations of one drum: all of them go to the same kit drum.
SNARE_NOTES = frozenset({37, 38, 40})
# 22/26 are the hi-hat edge notes of Roland V-drum kits (Groove MIDI Dataset).
HIHAT_NOTES = frozenset({22, 26, 42, 44, 46})

# Toms: each note is its own drum. Rank 0 is the highest-pitched tom; GM note
# numbers are not monotone in pitch once 58 (Roland floor-tom rim) is included.
TOM_RANK: dict[int, int] = {50: 0, 48: 1, 47: 2, 45: 3, 43: 4, 41: 5, 58: 6}

# Cymbals: each voice is one physical cymbal; a voice may have several
# articulations (ride bow and ride bell). Crash-like voices prefer cymbal1
# (the crash), ride-like voices cymbal2 (the ride).
CYMBAL_VOICE: dict[int, str] = {
    49: "crash1",
    57: "crash2",
    52: "china",
    55: "splash",
    51: "ride1",
    53: "ride1",  # ride bell: an articulation of the ride
    59: "ride2",
}
CRASH_VOICES = ("crash1", "crash2", "china", "splash")
RIDE_VOICES = ("ride1", "ride2")


def note_class(note: int, kit: str = "paper") -> str:
    """Kit class of a GM percussion note: kick, snare, hihat, tom, cymbal or unmapped; on the full
    kit also hihat_pedal (note 44)."""
    if note in KICK_NOTES:
        return "kick"
    if kit == "full" and note == PEDAL_HIHAT_NOTE:
        return "hihat_pedal"
    if note in SNARE_NOTES:
        return "snare"
    if note in HIHAT_NOTES:
        return "hihat"
    if note in TOM_RANK:
        return "tom"
    if note in CYMBAL_VOICE:
        return "cymbal"
    return "unmapped"


def note_name(note: int) -> str:
    """Human-readable GM percussion name of a note number."""
    return GM_NOTE_NAMES.get(note, f"note {note}")
