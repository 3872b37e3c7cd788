"""Names shared by the scene, the MDP, the planner and the renderer.

mjlab prefixes every element of an entity with ``"<entity>/"`` when it merges
the entities into one scene; :func:`scoped` builds those names so nothing has
to find an element by string suffix.
"""

from __future__ import annotations

# The joints and sticks are data of the drummer (scene_cfg), re-exported for the scene's users.
from robot_drummer.scene_cfg import ACTUATED_JOINTS as ACTUATED_JOINTS
from robot_drummer.scene_cfg import ARM_JOINTS as ARM_JOINTS
from robot_drummer.scene_cfg import LEG_JOINT_NAMES as LEG_JOINT_NAMES
from robot_drummer.scene_cfg import LEG_JOINTS as LEG_JOINTS
from robot_drummer.scene_cfg import STICKS as STICKS
from robot_drummer.scene_cfg import WAIST as WAIST

ROBOT = "robot"  # the drummer entity
KIT = "kit"  # the drum-kit entity
HIT_SENSOR = "drum_hits"  # the per-substep hit sensor
PEDAL_SENSOR = "pedal_hits"  # the full kit's: kicks and hi-hat chicks
# mjlab wraps a fixed-base entity in a mocap body of this name: the entity's root link,
# the origin of the robot-frame observations.
ROOT_BODY = "mocap_base"

TIP_GEOMS = ("left_stick_tip", "right_stick_tip")
TIP_SITES = ("left_stick_tip_site", "right_stick_tip_site")
GRIP_JOINTS = ("left_grip_joint", "right_grip_joint")  # the compliant grip's passive pivots (unactuated)


def scoped(entity: str, name: str) -> str:
    """The name of an entity's element in the compiled scene (``"kit/snare_head"``)."""
    return f"{entity}/{name}"


def head_geom_name(drum: str) -> str:
    """Collision geom whose top face is the drum head."""
    return f"{drum}_head"


def skin_geom_name(drum: str) -> str:
    """Visual geom of the head (what the camera sees and the video flashes)."""
    return f"{drum}_skin"
