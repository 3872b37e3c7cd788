"""Robot Drummer: a simulated Unitree G1 learns to play drum tracks from MIDI."""

__version__ = "0.1.0"
