"""Knobs of the drumming MDP (:class:`TaskOptions`) and its reward weights (:class:`RewardWeights`).

``make_drumming_env_cfg(chain, TaskOptions(...))`` (:mod:`robot_drummer.tasks.drumming.drumming_env_cfg`)
turns them into an mjlab env config; everything the paper ablates is a field here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, Literal, TypeVar, get_args

from robot_drummer.errors import UsageError
from robot_drummer.options.fields import knob
from robot_drummer.planner.params import PlannerParams, PlannerTiming
from robot_drummer.scene_cfg import ACTUATED_JOINTS, DrummerCfg, KitCfg, PDGains, StickCfg

if TYPE_CHECKING:
    from robot_drummer.planner.cfg import PlannerCfg

Observation = Literal["goals", "phase", "none"]
# The paper's six stick drums, or the full kit: + kick drum and hi-hat pedal, played by the feet.
Kit = Literal["paper", "full"]
# none: pure RL (the paper); residual: the policy corrects the planner drummer's actions;
# warm-start: the actor is behaviour-cloned from the planner before PPO, then acts alone.
Guidance = Literal["none", "residual", "warm-start"]
OBSERVATIONS: tuple[str, ...] = get_args(Observation)
GUIDANCES: tuple[str, ...] = get_args(Guidance)
PAPER_NUM_ENVS = 8192  # the paper's parallel envs (Isaac Gym on an RTX 4090)
# The guide's timing (a standalone planner baseline keeps PlannerParams' own, "best"). Measured on
# the GMD soul groove with an older planner: residual RL on the open-loop table reached a far higher
# F1 than on the closed-loop one (BENCHMARKS.md, "Defaults chosen by superseded measurements").
GUIDE_PLANNER_TIMING: PlannerTiming = "open-loop"
# The guide's strikes keep a substep inside their step (the standalone planner's: none). Measured
# (BENCHMARKS.md, "Planner: the edge margin"): under a residual actor's exploration noise the
# planner with it plays closer to its noise-free F1.
GUIDE_EDGE_MARGIN = 1


def _guide_planner() -> PlannerParams:
    return PlannerParams(timing=GUIDE_PLANNER_TIMING, edge_margin=GUIDE_EDGE_MARGIN)


@dataclass
class RewardWeights:
    """The paper's reward table; weight 0 switches a term off (the term stays, by name)."""

    correct: float = knob(1.0, "reward weight of a correct strike")
    wrong: float = knob(-0.5, "reward weight of a wrong strike (a drum hit that is not a target)")
    missed: float = knob(-2.0, "reward weight of a missed target")
    proximity: float = knob(-1.0, "reward weight of the stick tips' distance to the next targets")
    action_rate: float = knob(-1.0e-3, "reward weight of the action rate (squared)")
    joint_acc: float = knob(-2.5e-7, "reward weight of the joint accelerations (squared)")
    # Not in the paper: the same drum again within restrike_window steps.
    restrike: float = knob(0.0, "penalty per re-strike of a drum within restrike_window steps (the paper: 0 = off)")
    # Not in the paper: dynamics (functional.velocity). Negative: a penalty.
    velocity: float = knob(
        0.0,
        "reward weight of the velocity error of correct strikes, Σ |played − target MIDI velocity| / 127"
        " (the paper: 0 = off)",
    )


# Reward term name in the env config → RewardWeights field.
REWARD_TERMS: dict[str, str] = {
    "correct_strikes": "correct",
    "wrong_strikes": "wrong",
    "missed_strikes": "missed",
    "proximity": "proximity",
    "action_rate": "action_rate",
    "joint_acc": "joint_acc",
    "restrike": "restrike",
    "velocity_error": "velocity",
}


@dataclass
class TaskOptions:
    """Knobs of the drumming MDP (defaults: the paper's setup at CPU scale)."""

    num_envs: int = knob(128, f"parallel environments (the paper: {PAPER_NUM_ENVS} on a GPU)")
    # Temporal decomposition: episodes are segments of segment_seconds (or num_segments per song).
    decomposition: bool = knob(True, "temporal decomposition (off: train on the whole song per episode, an ablation)")
    segment_seconds: float = knob(4.0, "target segment length in seconds")
    num_segments: int | None = knob(None, "segments per song, instead of a target segment length")
    music_state_init: bool = knob(True, "music state initialization (off: episodes always start at the segment start)")
    # Planner state initialization: episodes start in the state the planner drummer's
    # performance has at their start step (reference state initialization) instead of
    # the default pose. Only for training: evaluation always starts the song from rest.
    planner_state_init: bool = knob(
        False,
        "start each training episode in the state the planner drummer's performance has at that song step"
        " instead of the default pose (reference state initialization; with guidance)",
    )
    lookahead_s: float = knob(0.5, "contact-goal lookahead in seconds", flag="lookahead")
    observe_velocity: bool = knob(
        False,
        "the lookahead also shows each contact goal's target MIDI velocity (v/127): a policy that can"
        " play dynamics (off: the paper's observation)",
    )
    observe_sticks: bool = knob(
        False,
        "the lookahead also shows which stick plays each contact goal: the planner's stick assignment, a"
        " Viterbi pass over the song (no simulation; off: the paper's observation)",
    )
    observation: Observation = knob(
        "goals", "what the policy sees of the song: contact goals, a phase variable, or neither (ablations)"
    )
    rewards: RewardWeights = knob(default_factory=RewardWeights, flag_format="{}-weight")
    tolerance_steps: int = knob(0, "credit strikes within ±N control steps (the paper: 0)", flag="tolerance")
    restrike_window: int = knob(3, "a re-strike: the same drum again within this many control steps")
    action_scale: float = knob(0.5, "β in q_d = β·a + q0")
    force_threshold: float = knob(5.0, "minimum normal force of a hit in N")
    physics_dt: float = knob(0.005, "physics time step in s")
    decimation: int = knob(4, "physics steps per control step (50 Hz policy with 5 ms physics)")
    lead_in_steps: int = knob(10, "control steps before a song's first contact")
    tail_steps: int = knob(10, "control steps after a song's last contact")
    guidance: Guidance = knob(
        "none",
        "planner guidance: none (pure PPO, the paper), residual (learn a correction to the planner),"
        " warm-start (behaviour-clone the planner first)",
    )
    residual_scale: float = knob(0.25, "residual guidance: the largest correction of the planner's action")
    # A residual bounded by residual_scale cannot move a downstroke by a whole control step; a late world
    # (action latency) needs the plan played that much earlier.
    plan_lead: int = knob(
        0,
        "residual guidance: one more action chooses how far ahead, 0…K control steps, the planner's actions"
        " are played (for latency; 0: off, the planner's action of the current step)",
        metavar="K",
    )
    # How many steps behind its plan the arm moves (a late world) is hard to read from raw histories.
    observe_tracking: bool = knob(
        False,
        "residual guidance: the observation also shows q − q_plan(t − j), j = 0…K (K: --history), the joints"
        " against the planner's performance of the last K + 1 steps (off: not shown)",
    )
    # Domain randomization (options.perturb.randomized_world): each training episode in its own world,
    # so that a policy is a closed-loop controller rather than a replay. Evaluation: the nominal world.
    randomize: float = knob(
        0.0,
        "domain randomization: each training episode in a world drawn within this multiple of the"
        " robustness suite's perturbations (motors, damping, kit, sticks, observation noise; 0: off)",
    )
    # Off by default: a policy that sees no history cannot tell a late world from the nominal one, and
    # with --history 2 a residual still did not learn late worlds in 15 min, losing nominal F1:
    # BENCHMARKS.md, "Robust residual RL".
    randomize_latency: int = knob(
        0,
        "with --randomize: each world's action latency drawn uniformly in 0…K control steps (0: none)",
        metavar="K",
    )
    # A short history lets a policy tell a late world (action latency) from the nominal one.
    history_steps: int = knob(
        0,
        "the observation also shows the joint positions and the actions (and a residual's planner targets) of"
        " this many past control steps (0: none, the paper's observation)",
        flag="history",
        metavar="K",
    )
    # The planner drummer that guides RL (and starts episodes): every field is in run.json, only
    # its timing, edge margin and dynamics are flags (--guide-timing, --guide-edge-margin,
    # --no-guide-dynamics: the guide's, not the standalone planner's --planner-timing of evaluate
    # and play, whose defaults are PlannerParams' own); the others are data a spec or code sets.
    planner: PlannerParams = knob(
        help="the guide (the planner drummer of --guidance residual|warm-start and --planner-state-init)",
        default_factory=_guide_planner,
        flag_format="guide-{}",
        only=("timing", "edge_margin", "dynamics"),
    )
    drum_kit: Kit = knob(
        "paper",
        "paper: the six stick drums, kicks dropped (the paper); full: + kick drum and hi-hat pedal played by the"
        " feet, open and closed hi-hat (docs/full_kit.md)",
        flag="kit",
    )
    kit: KitCfg = knob(default_factory=KitCfg, expose=False)
    # Only the grip is a setting (``--grip``); the rest of the drummer is data in run.json.
    drummer: DrummerCfg = knob(default_factory=DrummerCfg, only=("stick",), flag_format="{}")

    def validate(self) -> None:
        """Raise UsageError naming the first impossible setting."""
        for name, allowed in (("guidance", GUIDANCES), ("observation", OBSERVATIONS), ("drum_kit", get_args(Kit))):
            if getattr(self, name) not in allowed:
                raise UsageError(f"{getattr(self, name)!r} is not one of {', '.join(allowed)}", name)
        positive = ["num_envs", "action_scale", "physics_dt", "decimation", "residual_scale"]
        if self.num_segments is None:  # else the segment count decides
            positive.append("segment_seconds")
        for name in positive:
            if not getattr(self, name) > 0:
                raise UsageError("must be positive", name)
        if self.num_segments is not None and self.num_segments < 1:
            raise UsageError("must be >= 1", "num_segments")
        nonnegative = ("tolerance_steps", "lookahead_s", "force_threshold", "lead_in_steps", "tail_steps", "randomize")
        for name in (*nonnegative, "randomize_latency", "history_steps", "plan_lead"):
            if getattr(self, name) < 0:
                raise UsageError("must be >= 0", name)
        if self.plan_lead and self.guidance != "residual":
            raise UsageError("leads the planner's actions: only with --guidance residual", "plan_lead")
        if self.observe_tracking and self.guidance != "residual":
            raise UsageError("shows the planner's performance: only with --guidance residual", "observe_tracking")
        if self.restrike_window < 1:
            raise UsageError("must be >= 1", "restrike_window")
        for name, what in (("observe_velocity", "target velocities are"), ("observe_sticks", "the stick schedule is")):
            if getattr(self, name) and self.observation != "goals":
                raise UsageError(f"{what} shown with the contact goals (--observation goals)", name)

    @property
    def action_dim(self) -> int:
        """The policy's action size: a target per actuated joint, and the plan lead's (``plan_lead`` > 0)."""
        return len(ACTUATED_JOINTS) + (1 if self.plan_lead else 0)

    @property
    def full_kit(self) -> bool:
        return self.drum_kit == "full"

    @property
    def fps(self) -> float:
        """Control rate (Hz)."""
        return 1.0 / (self.physics_dt * self.decimation)

    def planner_cfg(self) -> PlannerCfg:
        from robot_drummer.planner.cfg import PlannerCfg

        return PlannerCfg(
            drummer=self.drummer,
            kit=self.kit,
            physics_dt=self.physics_dt,
            decimation=self.decimation,
            force_threshold=self.force_threshold,
            action_scale=self.action_scale,
            lead_in_steps=self.lead_in_steps,
            tail_steps=self.tail_steps,
            params=self.planner,
        )

    def replace(self, **changes) -> TaskOptions:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return asdict(self) | {"planner": self.planner.to_dict()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TaskOptions:
        """The inverse of :meth:`to_dict` (JSON lists become the tuples they were)."""
        d = dict(d)
        d["rewards"] = _from_json(RewardWeights, d.get("rewards", {}))
        if "planner" in d:
            d["planner"] = PlannerParams.from_dict(d["planner"])
        d["kit"] = _from_json(KitCfg, d.get("kit", {}))
        dr = d.get("drummer", {})
        d["drummer"] = DrummerCfg(
            stick=_from_json(StickCfg, dr.get("stick", {})),
            gains=_from_json(PDGains, dr.get("gains", {})),
            default_pose=dr.get("default_pose") or DrummerCfg().default_pose,
        )
        return cls(**d)


_Cfg = TypeVar("_Cfg")


def _from_json(cls: type[_Cfg], fields: Mapping[str, Any]) -> _Cfg:
    """A dataclass from its :func:`asdict` JSON form: lists back to tuples (dicts stay dicts)."""
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})


def check_rate(chains: Sequence[Any], opts: TaskOptions) -> None:
    """Every chain (a ContactChain: anything with ``fps``) is at the policy's control rate, else a
    UsageError naming ``decimation`` (songs are read at ``opts.fps``, so only a mismatch with a run's
    saved chains or a hand-made chain gets here)."""
    for c in chains:
        if abs(opts.fps - c.fps) > 1e-6:
            raise UsageError(
                f"{opts.decimation} runs the policy at {opts.fps:g} Hz (physics_dt {opts.physics_dt:g} s),"
                f" but the song's contact chain is at {c.fps:g} Hz",
                "decimation",
            )
