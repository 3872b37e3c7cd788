"""Names of how a song is played back: the rollout backends and the baseline policies."""

from __future__ import annotations

from typing import Literal, get_args

from robot_drummer.options.task import PlannerTiming

Backend = Literal["native", "mjlab"]
BACKENDS: tuple[str, ...] = get_args(Backend)
Baseline = Literal["zero", "random", "planner"]
BASELINES: tuple[str, ...] = get_args(Baseline)
# The planner baseline replays both downstroke timings in simulation and keeps the better
# (TaskOptions.planner_timing is the timing of the planner that guides RL, open-loop).
BASELINE_PLANNER_TIMING: PlannerTiming = "best"


def default_backend(device: str) -> Backend:
    """native on a CPU (C-speed rollouts), mjlab on a GPU (thousands of worlds in Warp)."""
    return "native" if device == "cpu" else "mjlab"
