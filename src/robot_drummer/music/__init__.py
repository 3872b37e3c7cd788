"""Music side: MIDI → drum track → kit mapping → ContactChain, segments, features, built-in songs."""

from robot_drummer.music.chain import ContactChain, ContactStep
from robot_drummer.music.kit import DRUMS, NUM_DRUMS
from robot_drummer.music.midi import DrumTrack, MidiError
from robot_drummer.music.segments import Segment, segment_chain
from robot_drummer.music.song import Song, load_song

__all__ = [
    "ContactChain",
    "ContactStep",
    "DRUMS",
    "NUM_DRUMS",
    "DrumTrack",
    "MidiError",
    "Segment",
    "segment_chain",
    "Song",
    "load_song",
]
