"""What the planner needs to know of the task: the robot, the kit, the control timing, and its own knobs."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from robot_drummer.planner.params import PlannerParams
from robot_drummer.scene_cfg import DrummerCfg, KitCfg


@dataclass(frozen=True)
class PlannerCfg:
    """Everything the planner drummer depends on (built by the task from its options)."""

    drummer: DrummerCfg
    kit: KitCfg
    physics_dt: float  # s per physics step
    decimation: int  # physics steps per control step
    force_threshold: float  # N, minimum normal force of a hit
    action_scale: float  # β in q_d = β·a + q0
    lead_in_steps: int  # control steps before the first contact
    tail_steps: int  # control steps after the last contact
    params: PlannerParams = field(default_factory=PlannerParams)  # every tunable number of the planner

    @property
    def fps(self) -> float:
        return 1.0 / (self.physics_dt * self.decimation)

    def model_key(self) -> str:
        """What the poses and leads depend on (robot, kit, physics, pose parameters), as a stable string."""
        d = asdict(self)
        for k in ("action_scale", "lead_in_steps", "tail_steps", "params"):
            d.pop(k)
        d["drummer"].pop("leg_pose")  # the full kit's legs: no stick stroke depends on them (a fixed pelvis)
        return repr(sorted(d.items())) + repr(self.params.pose_key())
