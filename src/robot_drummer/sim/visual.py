"""What the camera sees of the kit and nothing else: shells, hoops, cymbals, stands (no mass, no contacts).

Every geom here is in render group 2 with ``contype = conaffinity = 0`` and zero density, so the physics
(the heads' collision geoms, the pedals' bodies) is the same with or without it.
"""

from __future__ import annotations

import mujoco
import numpy as np

METAL = (0.72, 0.73, 0.76, 1)
BRONZE = (0.80, 0.62, 0.24, 1)
HEAD = (0.93, 0.92, 0.86, 1)  # coated drum heads
TRIPOD_SPREAD = 0.11  # m, how far a stand's legs reach from its pole
TRIPOD_HEIGHT = 0.09  # m, where they meet the pole


def add_visual(body: mujoco.MjsBody, **kw) -> None:
    """A geom that is only drawn."""
    body.add_geom(contype=0, conaffinity=0, group=2, density=0.0, **kw)


def add_shell(body: mujoco.MjsBody, radius: float, depth: float, wrap: tuple) -> None:
    """A drum's shell of ``depth`` below its head (the body's z = 0 plane), with a hoop at each end."""
    cyl = mujoco.mjtGeom.mjGEOM_CYLINDER
    add_visual(body, type=cyl, size=[radius * 1.01, depth / 2, 0], pos=[0, 0, -0.008 - depth / 2], rgba=list(wrap))
    for z in (-0.004, -0.012 - depth):
        add_visual(body, type=cyl, size=[radius * 1.05, 0.005, 0], pos=[0, 0, z], rgba=list(METAL))


def add_cymbal(body: mujoco.MjsBody, radius: float, hihat: bool) -> None:
    """A cymbal's bell on its bow (and a hi-hat's bottom cymbal under it)."""
    cyl = mujoco.mjtGeom.mjGEOM_CYLINDER
    add_visual(body, type=cyl, size=[radius * 0.22, 0.006, 0], pos=[0, 0, 0.002], rgba=list(BRONZE))
    if hihat:
        add_visual(body, type=cyl, size=[radius, 0.003, 0], pos=[0, 0, -0.03], rgba=list(BRONZE))


def add_stand(root: mujoco.MjsBody, top: np.ndarray) -> None:
    """A chrome pole from ``top`` to the floor on a tripod."""
    cap = mujoco.mjtGeom.mjGEOM_CAPSULE
    x, y, z = top
    add_visual(root, type=cap, fromto=[x, y, z, x, y, 0.0], size=[0.008, 0, 0], rgba=list(METAL))
    for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3):
        foot = [x + TRIPOD_SPREAD * np.cos(a), y + TRIPOD_SPREAD * np.sin(a), 0.004]
        add_visual(root, type=cap, fromto=[x, y, TRIPOD_HEIGHT, *foot], size=[0.005, 0, 0], rgba=list(METAL))
