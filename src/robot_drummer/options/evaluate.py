"""Names of how a song is played back: the rollout backends, the baseline policies and the viewers."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Literal, get_args

from robot_drummer.errors import UsageError
from robot_drummer.options.fields import knob
from robot_drummer.options.task import Kit, TaskOptions
from robot_drummer.planner.params import PlannerParams, PlannerTiming
from robot_drummer.scene_cfg import DrummerCfg, Grip, StickCfg

Backend = Literal["native", "mjlab"]
BACKENDS: tuple[str, ...] = get_args(Backend)
Baseline = Literal["zero", "random", "planner"]
BASELINES: tuple[str, ...] = get_args(Baseline)
# The shipped generalist network (robot_drummer.generalist): a run like any other, playing any song.
GENERALIST = "generalist"
POLICIES: tuple[str, ...] = (*BASELINES, GENERALIST)
# The planner baseline is PlannerParams' defaults: it replays both downstroke timings in simulation
# and keeps the better (TaskOptions.planner is the planner that guides RL, open-loop).
BASELINE_PLANNER_TIMING: PlannerTiming = PlannerParams().timing


@dataclass
class BaselineOptions:
    """The standalone planner baseline (``evaluate``/``play --policy planner``): ``--planner-timing``,
    ``--no-planner-dynamics``, at PlannerParams' own defaults (the guide of RL is ``train --guide-*``)."""

    planner: PlannerParams = knob(
        help="with --policy planner", default_factory=PlannerParams, only=("timing", "dynamics")
    )
    stick: StickCfg = knob(help="with --policy", default_factory=StickCfg, only=("grip",), flag_format="{}")


def baseline_task(
    timing: PlannerTiming = BASELINE_PLANNER_TIMING, dynamics: bool = True, kit: Kit = "paper", grip: Grip = "rigid"
) -> TaskOptions:
    """The task a standalone planner baseline plays: the default task with the baseline's planner
    (``dynamics`` off: the velocity-blind planner, PlannerParams.dynamics) on ``kit`` (TaskOptions.drum_kit),
    the sticks held with ``grip`` (StickCfg.grip)."""
    drummer = DrummerCfg(stick=StickCfg(grip=grip))
    return TaskOptions(planner=PlannerParams(timing=timing, dynamics=dynamics), drum_kit=kit, drummer=drummer)


def default_backend(device: str) -> Backend:
    """native on a CPU (C-speed rollouts), mjlab on a GPU (thousands of worlds in Warp)."""
    return "native" if device == "cpu" else "mjlab"


def check_backend(backend: str, device: str) -> None:
    """UsageError (setting ``backend``) unless ``backend`` is one of BACKENDS that runs on ``device``
    (``cpu``, ``cuda`` or ``cuda:N``): the one check of a backend (the CLI, run configs, rollouts)."""
    if backend not in BACKENDS:
        raise UsageError(f"{backend!r} is not one of {', '.join(BACKENDS)}", "backend")
    if backend == "native" and device != "cpu":
        raise UsageError(f"the native backend runs on the CPU, not {device} (use the mjlab backend)", "backend")


Viewer = Literal["auto", "native", "web"]
VIEWERS: tuple[str, ...] = get_args(Viewer)


def has_display() -> bool:
    """Whether a window can open here (the native viewer needs one; auto picks it then)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_viewer(mode: str) -> str:
    """The viewer front end ``mode`` stands for here: auto → native with a display, else web; a UsageError
    (setting ``viewer``) for native without one."""
    if mode not in VIEWERS:
        raise UsageError(f"{mode!r}: one of {', '.join(VIEWERS)}", "viewer")
    if mode == "auto":
        return "native" if has_display() else "web"
    if mode == "native" and not has_display():
        raise UsageError("native: needs a display (DISPLAY is not set); use web", "viewer")
    return mode
