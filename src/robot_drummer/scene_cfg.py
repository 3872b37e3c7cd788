"""The drummer and the kit as data: stick, PD gains, default pose, kit placement.

Plain dataclasses (no simulator; numpy only when the kit's heads are computed): the task options hold them, so
the command line can build and check options without importing MuJoCo or mjlab.
:mod:`robot_drummer.sim` turns them into MuJoCo specs and mjlab entities.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

from robot_drummer.music.kit import DRUMS

if TYPE_CHECKING:
    import numpy as np


STICKS = ("left", "right")
# The drummer's actuated joints, the policy's action order: the waist, then each arm, left then right.
WAIST = ("waist_yaw_joint",)
ARM_JOINTS = (
    "shoulder_pitch_joint",
    "shoulder_roll_joint",
    "shoulder_yaw_joint",
    "elbow_joint",
    "wrist_roll_joint",
    "wrist_pitch_joint",
    "wrist_yaw_joint",
)
ACTUATED_JOINTS: tuple[str, ...] = WAIST + tuple(f"{s}_{j}" for s in STICKS for j in ARM_JOINTS)
# The full kit's legs (sim/pedals.py): the joints that pedalling needs, per leg, left then right.
LEG_JOINT_NAMES = ("hip_pitch_joint", "knee_joint", "ankle_pitch_joint")
LEG_JOINTS: tuple[str, ...] = tuple(f"{s}_{j}" for s in STICKS for j in LEG_JOINT_NAMES)


@dataclass(frozen=True)
class PDGains:
    """Kp (N·m/rad) and Kd (N·m·s/rad) per joint group, the paper's table."""

    waist: tuple[float, float] = (100.0, 2.0)
    shoulder_pitch: tuple[float, float] = (90.0, 2.0)
    shoulder_roll: tuple[float, float] = (60.0, 1.0)
    shoulder_yaw: tuple[float, float] = (20.0, 0.4)
    elbow: tuple[float, float] = (60.0, 1.0)
    wrist_roll: tuple[float, float] = (20.0, 0.1)
    wrist_pitch: tuple[float, float] = (4.0, 0.2)
    wrist_yaw: tuple[float, float] = (4.0, 0.2)

    def for_joint(self, name: str) -> tuple[float, float]:
        for key in (
            "shoulder_pitch",
            "shoulder_roll",
            "shoulder_yaw",
            "elbow",
            "wrist_roll",
            "wrist_pitch",
            "wrist_yaw",
        ):
            if key in name:
                return getattr(self, key)
        if name.startswith("waist"):
            return self.waist
        raise KeyError(name)


Grip = Literal["rigid", "compliant"]
GRIPS: tuple[str, ...] = ("rigid", "compliant")


@dataclass(frozen=True)
class StickCfg:
    """Drumstick geometry, in the hand (wrist-yaw link) frame."""

    length: float = 0.40
    radius: float = 0.007  # ≈14 mm diameter
    mass: float = 0.05
    grip_from_butt: float = 0.10  # the hand holds the stick 10 cm from its butt
    grip_pos: tuple[float, float, float] = (0.08, 0.0, 0.0)  # the palm site
    # Direction of the stick in the hand frame: forward, slightly down.
    direction: tuple[float, float, float] = (1.0, 0.0, -0.25)
    tip_radius: float = 0.012  # collision sphere at the tip
    # How the hand holds the stick (docs/dynamics.md, "The compliant grip"). "help"/"only"/"flag_format"
    # are the metadata keys options.fields reads (this module sits below options: no import).
    grip: Grip = field(
        default="rigid",
        metadata={
            "help": "how the hands hold the sticks: rigid (the paper's) or compliant (a passive spring-damper"
            " pivot in the hand and a lively tip, so the stick rebounds off the head)"
        },
    )
    # The compliant grip's pivot, about the hand's pitch axis (y) at the palm: with the stick's ≈1.2e-3 kg·m²
    # about the grip, 4 N·m/rad is a ≈9-Hz spring and 0.1 N·m·s/rad a damping ratio ≈ 0.7. The damping and
    # the tip's solref: the best of three pairs by the planner's F1 on train songs, python bench/grip.py
    # (BENCHMARKS.md, "The compliant grip").
    grip_stiffness: float = 4.0
    grip_damping: float = 0.1
    grip_range: float = 0.6  # rad the pivot may turn either way (the fingers stop it)
    # The compliant stick's tip contact (MuJoCo solref: time constant s, damping ratio): under-damped, so the
    # head gives some of a strike's energy back (the rigid grip's contact is MuJoCo's default, critically
    # damped). 0.01 s is the shortest the 5-ms physics step resolves (MuJoCo's safe limit: two steps).
    rebound_solref: tuple[float, float] = (0.01, 0.3)

    @property
    def compliant(self) -> bool:
        return self.grip == "compliant"


# Default pose q0 (rad): upper arms back, forearms and sticks forward and down,
# so that at rest (the gravity equilibrium of q0, see rest_pose) both tips hover
# 5 cm above hi-hat (left) and snare (right) of the default kit. Solved once by
# IK from the first hand-set pose; tests/sim/test_robot_kit.py checks the hover.
DEFAULT_POSE: dict[str, float] = {
    "waist_yaw_joint": 0.0,
    "left_shoulder_pitch_joint": 0.291,
    "left_shoulder_roll_joint": 0.355,
    "left_shoulder_yaw_joint": 0.05,
    "left_elbow_joint": 0.053,
    "left_wrist_roll_joint": -0.014,
    "left_wrist_pitch_joint": -0.387,
    "left_wrist_yaw_joint": -0.017,
    "right_shoulder_pitch_joint": 0.496,
    "right_shoulder_roll_joint": -0.398,
    "right_shoulder_yaw_joint": -0.078,
    "right_elbow_joint": 0.012,
    "right_wrist_roll_joint": 0.03,
    "right_wrist_pitch_joint": -0.578,
    "right_wrist_yaw_joint": 0.045,
}


# The legs' default pose on the full kit (rad; sim/pedals.py): standing with the knees slightly bent
# (the feet off the floor, over the footboards), toes 0.1 rad up from flat so a press has the
# ankle's travel. Commanded, so that its gravity rest (rest_pose) is hip −0.35, knee 0.75, ankle
# −0.50, where the balls of the feet rest on the two footboards (tests/sim/test_pedals.py).
LEG_POSE: dict[str, float] = {
    "left_hip_pitch_joint": -0.472,
    "left_knee_joint": 0.764,
    "left_ankle_pitch_joint": -0.506,
    "right_hip_pitch_joint": -0.472,
    "right_knee_joint": 0.764,
    "right_ankle_pitch_joint": -0.506,
}


@dataclass
class DrummerCfg:
    """Everything that defines the simulated drummer."""

    stick: StickCfg = field(default_factory=StickCfg, metadata={"only": ("grip",), "flag_format": "{}"})
    gains: PDGains = field(default_factory=PDGains)
    default_pose: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_POSE))
    leg_pose: dict[str, float] = field(default_factory=lambda: dict(LEG_POSE))


# Barsky et al. 2019: (x, y, z) centre of the head and radius, metres.
BARSKY_KIT: dict[str, tuple[tuple[float, float, float], float]] = {
    "snare": ((0.798, -0.582, 0.922), 0.21),
    "hihat": ((0.892, 0.531, 0.895), 0.22),
    "cymbal1": ((0.932, 0.671, 1.404), 0.22),
    "cymbal2": ((0.957, -0.413, 1.406), 0.22),
    "tom1": ((1.204, 0.260, 1.152), 0.19),
    "tom2": ((1.201, -0.253, 1.147), 0.19),
}
# Tilt of each head towards the player (rad, rotation about the y axis).
TILT: dict[str, float] = {"snare": 0.0, "hihat": 0.0, "tom1": 0.35, "tom2": 0.35, "cymbal1": 0.17, "cymbal2": 0.17}


@dataclass
class KitCfg:
    """Scale and placement of the Barsky kit around the G1 (world frame, metres)."""

    scale: float = 0.45
    # Translation applied after scaling: 10 cm higher and 10 cm closer than the
    # first placement (0.185, 0.0115, 0.187), where the heads lay at the edge of
    # the G1's reach — strokes needed the shared waist turned up to 1.3 rad and
    # the two sticks pulled it apart. Here every head is reachable by either
    # arm with the waist straight (tests/sim/test_robot_kit.py).
    offset: tuple[float, float, float] = (0.085, 0.0115, 0.287)
    tilt: dict[str, float] = field(default_factory=lambda: dict(TILT))

    def heads(self) -> dict[str, tuple[np.ndarray, float, float]]:
        """``{drum: (centre xyz of the head surface, radius, tilt)}`` in kit order."""
        import numpy as np  # here, not at the top: the CLI reads options without loading numpy

        out = {}
        for d in DRUMS:
            pos, r = BARSKY_KIT[d]
            out[d] = (np.asarray(pos) * self.scale + np.asarray(self.offset), r * self.scale, self.tilt[d])
        return out

    def centres(self) -> np.ndarray:
        """``[6, 3]`` head centres in kit order."""
        import numpy as np

        return np.stack([h[0] for h in self.heads().values()])


@dataclass(frozen=True)
class CameraCfg:
    """A fixed free camera on the drumming scene, in MuJoCo's convention (``mjvCamera``, which mjlab's
    ``ViewerConfig`` copies): it looks at ``lookat`` (world frame, m) from ``distance`` m away, its
    viewing direction turned ``azimuth`` degrees about the vertical from +x and ``elevation`` degrees
    above the horizontal (negative: looking down)."""

    lookat: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float


# The one camera on the scene: what ``play --video`` renders, the live viewer opens with and mjlab's
# viewers read from the env config. It sees both sticks and all six drums from beyond the kit, on the robot's right.
CAMERA = CameraCfg(lookat=(0.45, 0.0, 0.75), distance=1.9, azimuth=150.0, elevation=-28.0)
# The full kit's (task.drum_kit "full"): lower and farther back, the two pedals in view.
FULL_KIT_CAMERA = CameraCfg(lookat=(0.4, 0.0, 0.55), distance=2.2, azimuth=150.0, elevation=-28.0)


def scene_camera(full_kit: bool = False) -> CameraCfg:
    """The camera on the paper's kit (:data:`CAMERA`) or, ``full_kit``, on the full kit (:data:`FULL_KIT_CAMERA`)."""
    return FULL_KIT_CAMERA if full_kit else CAMERA
