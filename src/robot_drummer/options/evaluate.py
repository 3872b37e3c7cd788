"""Names of how a song is played back: the rollout backends and the baseline policies."""

from __future__ import annotations

from typing import Literal, get_args

from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.params import PlannerParams, PlannerTiming

Backend = Literal["native", "mjlab"]
BACKENDS: tuple[str, ...] = get_args(Backend)
Baseline = Literal["zero", "random", "planner"]
BASELINES: tuple[str, ...] = get_args(Baseline)
# The planner baseline is PlannerParams' defaults: it replays both downstroke timings in simulation
# and keeps the better (TaskOptions.planner is the planner that guides RL, open-loop).
BASELINE_PLANNER_TIMING: PlannerTiming = PlannerParams().timing


def baseline_task(timing: PlannerTiming = BASELINE_PLANNER_TIMING) -> TaskOptions:
    """The task a standalone planner baseline plays: the default task with the baseline's planner."""
    return TaskOptions(planner=PlannerParams(timing=timing))


def default_backend(device: str) -> Backend:
    """native on a CPU (C-speed rollouts), mjlab on a GPU (thousands of worlds in Warp)."""
    return "native" if device == "cpu" else "mjlab"
