"""Robot Drummer: a simulated Unitree G1 learns to play drum tracks from MIDI."""

import os
import sys

# Headless EGL for MuJoCo's offscreen renderer (play --video) unless the user chose a backend: MuJoCo reads
# MUJOCO_GL once, when it is first imported, and the planner imports it before mjlab (which sets the same
# default) may be loaded. Linux only: MuJoCo refuses "egl" elsewhere.
if sys.platform.startswith("linux"):
    os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
