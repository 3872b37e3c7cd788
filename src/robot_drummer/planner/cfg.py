"""What the planner needs to know of the task: the robot, the kit, the control timing."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from robot_drummer.planner.assign import AssignCosts
from robot_drummer.scene_cfg import DrummerCfg, KitCfg


@dataclass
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
    # Downstroke timing: "best" (replay both and keep the better), "open-loop" or "closed-loop".
    timing: str = "best"
    # The closed-loop table then goes through the repair pass (planner.repair): replayed, and its
    # wrong strikes re-timed where a local edit plays them better. False: the closed loop as is.
    repair: bool = True
    # The closed-loop pass is run once per waist velocity feedback here (s; timing.timed_commands),
    # each table repaired, and the one whose replay scores highest is kept: the feedback calms the
    # waist the arms' strikes swing, but helps some songs and hurts others (BENCHMARKS.md).
    waist_damping: tuple[float, ...] = (0.0, 0.05)
    # Stick assignments tried by the closed-loop pass (each distinct one with each waist variant;
    # the replay that scores highest is kept, ties to the first). The second lets the sticks cross:
    # on this kit the ride sits left of and above the snare, and with the body-side costs the left
    # stick takes the backbeat's ride while the right one has no time from the snare back to it.
    # Measured (BENCHMARKS.md, "Not kept (yet): cheaper crossing"): the full-song 0.926 → 0.975 with
    # it alone, the GMD funk groove 0.801 → 0.761, so neither is right for every song; both, chosen by
    # replay: "Planner: stick-assignment variants and the reach bound".
    assignments: tuple[AssignCosts, ...] = (AssignCosts(), AssignCosts(side=0.2, crossed=0.0))

    @property
    def fps(self) -> float:
        return 1.0 / (self.physics_dt * self.decimation)

    def model_key(self) -> str:
        """What the poses and leads depend on (robot, kit, physics), as a stable string."""
        d = asdict(self)
        for k in ("action_scale", "lead_in_steps", "tail_steps", "timing", "repair", "waist_damping", "assignments"):
            d.pop(k)
        return repr(sorted(d.items()))
