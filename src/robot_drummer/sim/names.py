"""Names shared by the scene, the MDP, the planner and the renderer.

mjlab prefixes every element of an entity with ``"<entity>/"`` when it merges
the entities into one scene; :func:`scoped` builds those names so nothing has
to find an element by string suffix.
"""

from __future__ import annotations

ROBOT = "robot"  # the drummer entity
KIT = "kit"  # the drum-kit entity
HIT_SENSOR = "drum_hits"  # the per-substep hit sensor
PEDAL_SENSOR = "pedal_hits"  # the full kit's: kicks and hi-hat chicks
# mjlab wraps a fixed-base entity in a mocap body of this name: the entity's root link,
# the origin of the robot-frame observations.
ROOT_BODY = "mocap_base"

STICKS = ("left", "right")
TIP_GEOMS = ("left_stick_tip", "right_stick_tip")
TIP_SITES = ("left_stick_tip_site", "right_stick_tip_site")


def scoped(entity: str, name: str) -> str:
    """The name of an entity's element in the compiled scene (``"kit/snare_head"``)."""
    return f"{entity}/{name}"


def head_geom_name(drum: str) -> str:
    """Collision geom whose top face is the drum head."""
    return f"{drum}_head"


def skin_geom_name(drum: str) -> str:
    """Visual geom of the head (what the camera sees and the video flashes)."""
    return f"{drum}_skin"


# The drummer's actuated joints (the policy's action order): the waist, then each arm, left then right.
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
