"""The full kit's pedals: a bass drum with its kick pedal, and the hi-hat pedal.

Both pedals are one rigid body on a hinge at the heel end of the footboard
(axis y, angle 0 = up, positive = pressed), held up against the upper limit
by a preloaded return spring (joint ``stiffness`` and ``springref``). The
ball of the robot's foot rests on the footboard (``sim/robot.py``); pressing
the ankle pushes the footboard's front down.

* **Kick**: a beater stands on the footboard's front end. Pressing the
  footboard swings the beater's head forward onto the bass drum's head, a
  vertical face towards the robot: a lever, not a real pedal's chain and cam,
  with the same motion at the beater. A kick is the onset of the beater-head /
  drum-head contact, detected like a stick hit.
* **Hi-hat**: pressed, the footboard's front meets a stop (the closed hi-hat);
  that contact's onset is the pedal "chick". The hi-hat is *closed* while the
  pedal is within :data:`CLOSED_ANGLE` of the stop: a stick strike on the
  hi-hat then plays closed, else open.

The posture is standing, as in the paper (pelvis fixed at standing height),
with the knees slightly bent so the footboards clear the floor; the arms, the
six stick drums and the paper's kit are exactly the paper kit's (a fixed
pelvis decouples legs and arms: the stick planner's predictions hold).
"""

from __future__ import annotations

import mujoco
import numpy as np

from robot_drummer.music.kit import PEDAL_FOOT, PEDALS
from robot_drummer.sim.names import skin_geom_name
from robot_drummer.sim.robot import PEDAL_CONAFFINITY
from robot_drummer.sim.visual import HEAD, METAL, add_shell, add_visual

# Contact bits of the pedals' own strikes (the stick tips use 2, the feet 4).
BEATER_CONTYPE = 8
STOP_CONTYPE = 16
FOOT_Y = 0.1185  # the feet's distance from the robot's midline (left +y)
PEDAL_Y = {p: FOOT_Y if side == "left" else -FOOT_Y for p, side in PEDAL_FOOT.items()}  # under its foot
HINGE = (-0.04, 0.02)  # (x, z) of the heel hinge
FOOTBOARD_LENGTH = 0.19
FOOTBOARD_HALF = (0.095, 0.03, 0.005)
# Angle of the footboard at rest (front up): its top touches the ball of the foot in the default leg pose.
REST_TILT = 0.217
TRAVEL = 0.26  # the hinge's range (rad)
SPRING = {"kick": (2.0, -0.2), "hihat_pedal": (3.0, -0.2)}  # (N·m/rad, spring reference angle)
PEDAL_DAMPING = 0.02
BEATER_HEAD = 0.15  # height (m) of the beater's head at rest
BEATER_RADIUS = 0.02
BASS_RADIUS = 0.13
BASS_DEPTH = 0.2
BASS_GAP = 0.014  # between the beater's head and the drum head at rest
HEAD_THICKNESS = 0.05
STOP_ANGLE = 0.17  # the hi-hat pedal meets its stop here
CLOSED_ANGLE = 0.03  # within this of the stop, the hi-hat is closed
STRIKER_RADIUS = 0.006
COLOR_BOARD = (0.15, 0.15, 0.17, 1)
COLOR_BASS = (0.55, 0.0, 0.0, 1)


def striker_geom_name(pedal: str) -> str:
    """What strikes: the beater's head (kick), the footboard's striker under its front (hi-hat chick)."""
    return f"{pedal}_striker"


def target_geom_name(pedal: str) -> str:
    """What is struck: the bass drum's head, the hi-hat pedal's stop."""
    return f"{pedal}_target"


def joint_name(pedal: str) -> str:
    return f"{pedal}_hinge"


def hihat_closed(angle):
    """Whether the hi-hat is closed at hi-hat pedal angle(s) ``angle`` (rad): within CLOSED_ANGLE of the stop."""
    return np.asarray(angle) >= STOP_ANGLE - CLOSED_ANGLE


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _quat_y(angle: float) -> list[float]:
    return [float(np.cos(angle / 2)), 0.0, float(np.sin(angle / 2)), 0.0]


def front_end(tilt: float = REST_TILT) -> np.ndarray:
    """(x, z) of the footboard's front end (top surface) at footboard angle ``tilt`` above level."""
    return np.array(HINGE) + FOOTBOARD_LENGTH * np.array([np.cos(tilt), np.sin(tilt)])


def _add_footboard(root: mujoco.MjsBody, pedal: str) -> mujoco.MjsBody:
    y = PEDAL_Y[pedal]
    body = root.add_body(name=pedal, pos=[HINGE[0], y, HINGE[1]], quat=_quat_y(-REST_TILT))
    k, ref = SPRING[pedal]
    body.add_joint(
        name=joint_name(pedal),
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 1, 0],
        range=[0.0, TRAVEL],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        stiffness=k,
        springref=ref,
        damping=PEDAL_DAMPING,
        armature=1e-3,
    )
    body.add_geom(  # the footboard: its top face is where the foot presses
        name=f"{pedal}_footboard",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(FOOTBOARD_HALF),
        pos=[FOOTBOARD_HALF[0], 0, -FOOTBOARD_HALF[2]],
        mass=0.15,
        contype=0,
        conaffinity=PEDAL_CONAFFINITY,
        condim=1,
        rgba=list(COLOR_BOARD),
        group=2,
    )
    return body


def _add_kick(root: mujoco.MjsBody) -> None:
    body = _add_footboard(root, "kick")
    y = PEDAL_Y["kick"]
    fx, fz = front_end()
    head_world = np.array([fx, 0.0, BEATER_HEAD])
    # Beater positions in the footboard's frame (rotated by -REST_TILT about y at the hinge).
    to_body = _rot_y(-REST_TILT).T
    base = to_body @ np.array([fx - HINGE[0], 0.0, fz - HINGE[1]])
    head = to_body @ (head_world - np.array([HINGE[0], 0.0, HINGE[1]]))
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[*base, *head],
        size=[0.004, 0, 0],
        mass=0.03,
        contype=0,
        conaffinity=0,
        rgba=list(METAL),
        group=2,
    )
    body.add_geom(
        name=striker_geom_name("kick"),
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=head,
        size=[BEATER_RADIUS, 0, 0],
        mass=0.03,
        contype=BEATER_CONTYPE,
        conaffinity=0,
        condim=1,
        rgba=[0.92, 0.92, 0.9, 1],
        group=2,
    )
    # The bass drum: its head is the vertical face towards the robot, BASS_GAP ahead of the beater.
    face = fx + BEATER_RADIUS + BASS_GAP
    drum = root.add_body(name="bass_drum", pos=[face, y, BEATER_HEAD], quat=_quat_y(-np.pi / 2))
    drum.add_geom(  # collision: the top face (local +z, world -x) is the head
        name=target_geom_name("kick"),
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[BASS_RADIUS, HEAD_THICKNESS / 2, 0],
        pos=[0, 0, -HEAD_THICKNESS / 2],
        contype=0,
        conaffinity=BEATER_CONTYPE,
        condim=1,
        rgba=[0.5, 0.5, 0.5, 0.3],
        group=3,
    )
    add_visual(
        drum,
        name=skin_geom_name("kick"),
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[BASS_RADIUS, 0.003, 0],
        pos=[0, 0, -0.003],
        rgba=list(HEAD),
    )
    add_shell(drum, BASS_RADIUS, BASS_DEPTH, COLOR_BASS)


def _add_hihat_pedal(root: mujoco.MjsBody) -> None:
    body = _add_footboard(root, "hihat_pedal")
    y = PEDAL_Y["hihat_pedal"]
    striker = np.array([FOOTBOARD_LENGTH - 0.01, 0.0, -2 * FOOTBOARD_HALF[2] - STRIKER_RADIUS])
    body.add_geom(
        name=striker_geom_name("hihat_pedal"),
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=striker,
        size=[STRIKER_RADIUS, 0, 0],
        mass=0.01,
        contype=STOP_CONTYPE,
        conaffinity=0,
        condim=1,
        rgba=list(METAL),
        group=2,
    )
    # The stop: a block whose top the striker meets at STOP_ANGLE of travel.
    pressed = _rot_y(-(REST_TILT - STOP_ANGLE)) @ striker + np.array([HINGE[0], 0.0, HINGE[1]])
    top = pressed[2] - STRIKER_RADIUS
    root.add_geom(
        name=target_geom_name("hihat_pedal"),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.015, 0.02, top / 2],
        pos=[pressed[0], y, top / 2],
        contype=0,
        conaffinity=STOP_CONTYPE,
        condim=1,
        rgba=list(METAL),
        group=2,
    )


def add_pedals(root: mujoco.MjsBody) -> None:
    """The bass drum, the kick pedal and the hi-hat pedal, on the kit's root body."""
    _add_kick(root)
    _add_hihat_pedal(root)
    for pedal in PEDALS:  # heel plates
        add_visual(
            root,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.03, 0.032, 0.008],
            pos=[HINGE[0] - 0.01, PEDAL_Y[pedal], 0.008],
            rgba=list(METAL),
        )
