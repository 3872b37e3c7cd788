"""The six-piece drum kit as an mjlab entity: collision heads, visual shells, stands.

The arrangement is the paper's, from Barsky et al. 2019 (positions in metres
before a Baxter robot, +y to the robot's left). It is scaled uniformly
(positions and radii, so the figure stays similar) and translated so it
stands around the G1: with the default pose both stick tips hover a few
centimetres above snare (right stick) and hi-hat (left stick), and every head
is reachable by either tip with the waist straight, from 2 cm into the head
to 7 cm above it (``tests/sim/test_robot_kit.py`` proves it by IK).

Each head is a collision cylinder whose *top face* is the drum head. It is
``HEAD_THICKNESS`` thick so that a tip moving at 8 m/s (4 cm per 5 ms physics
step) cannot pass through it between two physics steps unseen.
Toms are tilted towards the player, cymbals slightly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robot_drummer.scene_cfg import KitCfg
from robot_drummer.sim.names import head_geom_name, skin_geom_name
from robot_drummer.sim.pedals import add_pedals
from robot_drummer.sim.robot import DRUM_CONAFFINITY
from robot_drummer.sim.visual import BRONZE, HEAD, add_cymbal, add_shell, add_stand

if TYPE_CHECKING:
    from mjlab.entity import EntityCfg

# The shells' wraps (the drum roll's colours); heads are coated white, cymbals bronze (sim/visual.py).
COLORS: dict[str, tuple[float, float, float, float]] = {
    "snare": (0.18, 0.55, 0.34, 1),
    "tom1": (0.63, 0.32, 0.18, 1),
    "tom2": (0.55, 0.0, 0.0, 1),
    "hihat": (1.0, 0.55, 0.0, 1),
    "cymbal1": (0.42, 0.26, 0.15, 1),
    "cymbal2": (0.70, 0.13, 0.13, 1),
}
HEAD_THICKNESS = 0.05


def head_normal(tilt: float) -> np.ndarray:
    """Upward unit normal of a head tilted by ``tilt`` towards the player (-x)."""
    return np.array([-np.sin(tilt), 0.0, np.cos(tilt)])


def kit_spec(cfg: KitCfg | None = None, pedals: bool = False) -> mujoco.MjSpec:
    """The kit's MjSpec: the six stick drums (``pedals``: + bass drum, kick and hi-hat pedals, sim/pedals.py)."""
    cfg = cfg or KitCfg()
    spec = mujoco.MjSpec()
    spec.compiler.degree = False  # the pedals' hinge ranges and spring references are in radians
    root = spec.worldbody.add_body(name="kit")
    # A visual floor and a light for rendering (no collisions).
    root.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3, 3, 0.1],
        rgba=[0.32, 0.34, 0.38, 1],
        contype=0,
        conaffinity=0,
        group=2,
    )
    root.add_light(pos=[1.5, 0.0, 3.0], dir=[-0.4, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    for drum, (centre, radius, tilt) in cfg.heads().items():
        quat = np.array([np.cos(-tilt / 2), 0.0, np.sin(-tilt / 2), 0.0])
        body = root.add_body(name=drum, pos=centre, quat=quat)
        cymbal = drum.startswith("cymbal") or drum == "hihat"
        # Collision: the top face of this cylinder is the head surface.
        body.add_geom(
            name=head_geom_name(drum),
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[radius, HEAD_THICKNESS / 2, 0],
            pos=[0, 0, -HEAD_THICKNESS / 2],
            contype=0,
            conaffinity=DRUM_CONAFFINITY,
            condim=1,
            rgba=[0.5, 0.5, 0.5, 0.3],
            group=3,  # collision only: not drawn by the renderer
        )
        # What the camera sees: a thin skin at the head surface (the video flashes it), shells, cymbals, stands.
        body.add_geom(
            name=skin_geom_name(drum),
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[radius, 0.003 if cymbal else 0.004, 0],
            pos=[0, 0, -0.003 if cymbal else -0.004],
            contype=0,
            conaffinity=0,
            rgba=list(BRONZE if cymbal else HEAD),
            group=2,
        )
        if cymbal:
            add_cymbal(body, radius, hihat=drum == "hihat")
        else:
            add_shell(body, radius, (0.5 if drum == "snare" else 0.8) * radius, COLORS[drum])
        add_stand(root, centre - [0.0, 0.0, 0.04 if cymbal else HEAD_THICKNESS + 0.02])
    if pedals:
        add_pedals(root)
    return spec


def kit_entity_cfg(cfg: KitCfg | None = None, pedals: bool = False) -> EntityCfg:
    """mjlab EntityCfg of the kit (``pedals``: + the bass drum and the pedals)."""
    from mjlab.entity import EntityCfg

    cfg = cfg or KitCfg()
    return EntityCfg(spec_fn=lambda: kit_spec(cfg, pedals))
