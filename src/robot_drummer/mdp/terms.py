"""The term table: every observation and reward term of the drumming MDP, written once.

A row names a term, says how to compute it from a :class:`StepView` (what a backend exposes
of one env step) with the pure functions of :mod:`robot_drummer.functional.mdp`, and which
:class:`~robot_drummer.options.task.TaskOptions` values it reads (``params``). The mjlab config
factory (:func:`robot_drummer.tasks.drumming.drumming_env_cfg.make_drumming_env_cfg`) turns each
row into a manager term whose params are the row's params, and the native env
(:class:`robot_drummer.native.env.NativeTrainEnv`) computes the same rows on its own view:
adding a term is a pure function in ``functional/`` and one row here (docs/training.md).

Observations are computed on the state after the step; rewards on the quantities mjlab's reward
manager reads (before its end-of-step ``forward()``: the stick tips and ``qacc`` of the last substep).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import torch

from robot_drummer.functional import mdp as F
from robot_drummer.music.kit import NUM_DRUMS
from robot_drummer.options.task import REWARD_TERMS, TaskOptions
from robot_drummer.scene_cfg import ACTUATED_JOINTS

if TYPE_CHECKING:
    from robot_drummer.mdp.song import SongTimeline


class StepView(Protocol):
    """What a backend exposes of its envs at one moment of a step: tensors ``[B, …]``.

    Simulator quantities are in the world frame (the fixed base has the identity orientation).
    """

    @property
    def song(self) -> SongTimeline: ...  # where each env is in the score
    @property
    def drum_hits(self) -> torch.Tensor: ...  # [B, 6] bool: drums struck in this step (by either stick)
    @property
    def stick_hits(self) -> torch.Tensor: ...  # [B, 2, 6] bool: per stick
    @property
    def peak_force(self) -> torch.Tensor: ...  # [B, 2, 6] peak normal force of this step's strikes (N)
    @property
    def joint_pos(self) -> torch.Tensor: ...  # [B, J] the actuated joints, ACTUATED_JOINTS order
    @property
    def default_joint_pos(self) -> torch.Tensor: ...  # [B, J] the rest pose (the episode's initial state)
    @property
    def joint_vel(self) -> torch.Tensor: ...  # [B, J]
    @property
    def joint_acc(self) -> torch.Tensor: ...  # [B, J]
    @property
    def root(self) -> torch.Tensor: ...  # [B, 3] the fixed base's origin
    @property
    def drums(self) -> torch.Tensor: ...  # [B, 6, 3] drum head centres, kit order
    @property
    def tips(self) -> torch.Tensor: ...  # [B, 2, 3] stick tips (left, right)
    @property
    def action(self) -> torch.Tensor: ...  # [B, J] the policy's raw action of this step
    @property
    def prev_action(self) -> torch.Tensor: ...  # [B, J] … of the step before
    def planner_action(self, offset: int) -> torch.Tensor: ...  # [B, J] the planner's, step t + offset


def _no_params(_: TaskOptions) -> dict[str, Any]:
    return {}


def _tolerance(o: TaskOptions) -> dict[str, Any]:
    return {"tolerance": o.tolerance_steps}


@dataclass(frozen=True)
class RewardTerm:
    """A reward term: ``fn(view, **params(options)) -> [B]``, times its weight.

    ``weight``: None = the :class:`~robot_drummer.options.task.RewardWeights` field that
    :data:`~robot_drummer.options.task.REWARD_TERMS` names for the term (a flag of ``train``), or a
    fixed number.
    """

    name: str
    fn: Callable[..., torch.Tensor]
    params: Callable[[TaskOptions], dict[str, Any]] = _no_params
    weight: float | None = None

    def weight_of(self, opts: TaskOptions) -> float:
        if self.weight is not None:
            return self.weight
        return float(getattr(opts.rewards, REWARD_TERMS[self.name]))


@dataclass(frozen=True)
class ObservationTerm:
    """An observation term: ``fn(view, **params(options)) -> [B, size(options)]``.

    ``sensed``: what the robot senses (its joints, the kit, its sticks); observation noise perturbs
    these, never the song, the last action or the plan. ``doc``: its meaning in the ONNX metadata.
    ``history``: with ``TaskOptions.history_steps`` K > 0 the term shows its values of the last K + 1
    steps, oldest first (mjlab's term history: after a reset every slot holds the first value).
    ``noise_period``: the term repeats one reading every that many columns (frames of one sensed value), so
    its observation noise is one draw repeated as well (0: a draw per column).
    """

    name: str
    fn: Callable[..., torch.Tensor]
    size: Callable[[TaskOptions], int]
    doc: str
    sensed: bool = False
    params: Callable[[TaskOptions], dict[str, Any]] = _no_params
    history: bool = False
    noise_period: int = 0

    def frames(self, opts: TaskOptions) -> int:
        """How many steps' values the term shows (1: the current one only)."""
        return opts.history_steps + 1 if self.history and opts.history_steps > 0 else 1

    def width(self, opts: TaskOptions) -> int:
        """The term's width in the observation vector: its size times its frames."""
        return self.size(opts) * self.frames(opts)

    def noise(self, shape: tuple[int, ...], draw: Callable[[tuple[int, ...]], torch.Tensor]) -> torch.Tensor:
        """Standard normal noise for a value of ``shape`` [B, D] from ``draw(shape)``, one draw per reading."""
        if not self.noise_period:
            return draw(shape)
        return draw((shape[0], self.noise_period)).repeat(1, shape[1] // self.noise_period)


def lookahead_steps(opts: TaskOptions) -> int:
    """L: how many control steps past the current one the contact goals show (``lookahead_s`` at the control rate)."""
    return int(round(opts.lookahead_s * opts.fps))


J = len(ACTUATED_JOINTS)


def _goals_size(o: TaskOptions) -> int:
    return (lookahead_steps(o) + 1) * NUM_DRUMS


# The paper's reward table (weights: RewardWeights, by REWARD_TERMS), then this project's additions.
REWARDS: tuple[RewardTerm, ...] = (
    RewardTerm(
        "correct_strikes",
        lambda v, tolerance: F.correct_strikes(v.drum_hits, v.song.targets_within(tolerance)),
        _tolerance,
    ),
    RewardTerm(
        "wrong_strikes",
        lambda v, tolerance: F.wrong_strikes(v.drum_hits, v.song.targets_within(tolerance)),
        _tolerance,
    ),
    RewardTerm("missed_strikes", lambda v, tolerance: v.song.missed(v.drum_hits, tolerance), _tolerance),
    RewardTerm("proximity", lambda v: F.proximity(v.tips, v.drums, v.song.current_targets() > 0)),
    RewardTerm("action_rate", lambda v: F.action_rate(v.action, v.prev_action)),
    RewardTerm("joint_acc", lambda v: F.squared_sum(v.joint_acc)),
    RewardTerm(
        "restrike",
        lambda v, window: F.restrikes(v.drum_hits, v.song.hit_history, window),
        lambda o: {"window": o.restrike_window},
    ),
    RewardTerm(
        "velocity_error",
        lambda v: F.velocity_error(
            v.stick_hits, v.peak_force, v.song.current_targets() > 0, v.song.current_velocities()
        ),
    ),
)

OBSERVATIONS: tuple[ObservationTerm, ...] = (
    ObservationTerm(
        "joint_pos",
        lambda v: F.joint_pos_rel(v.joint_pos, v.default_joint_pos),
        lambda o: J,
        "q − q_rest of the 15 joints (rad), joint order; q_rest = rest_pose (the episode's initial state)"
        " (with TaskOptions.history_steps K: of steps t−K … t, oldest first)",
        sensed=True,
        history=True,
    ),
    ObservationTerm("joint_vel", lambda v: v.joint_vel, lambda o: J, "q̇ of the 15 joints (rad/s), joint order", True),
    ObservationTerm(
        "last_action",
        lambda v: v.action,
        lambda o: o.action_dim,
        "the policy's previous output a_{t−1} (0 at the start), before clipping; with TaskOptions.plan_lead the"
        " lead's action last (with TaskOptions.history_steps K: a_{t−1−K} … a_{t−1}, oldest first)",
        history=True,
    ),
    ObservationTerm(
        "drum_positions",
        lambda v: F.points_in_robot_frame(v.drums, v.root),
        lambda o: 3 * NUM_DRUMS,
        "drum centres relative to the pelvis origin (m), x y z per drum in drum order; constant",
        sensed=True,
    ),
    ObservationTerm(
        "stick_tips",
        lambda v: F.points_in_robot_frame(v.tips, v.root),
        lambda o: 6,
        "left then right stick tip relative to the pelvis origin (m), x y z each",
        sensed=True,
    ),
    ObservationTerm(
        "contact_goals",
        lambda v: v.song.command,
        _goals_size,
        "target rows of song steps t … t+L (1 = strike that drum in that step), row-major [L+1, 6] in drum"
        " order; 0 before the song, after its last step and outside the song",
    ),
    ObservationTerm(
        "velocity_goals",
        lambda v: v.song.velocity_goals,
        _goals_size,
        "target MIDI velocity / 127 of each contact goal (0 where none), laid out as contact_goals"
        " (TaskOptions.observe_velocity)",
    ),
    ObservationTerm(
        "stick_goals",
        lambda v: v.song.stick_goals,
        lambda o: 2 * _goals_size(o),
        "the contact goals of steps t … t+L split by the stick the planner's assignment gives them, row-major"
        " [L+1, 2, 6] (left, then right; TaskOptions.observe_sticks)",
    ),
    ObservationTerm(
        "phase",
        lambda v: v.song.phase[:, None],
        lambda o: 1,
        "progress through the episode in [0, 1]: (t − start_step) / (end_step − start_step)",
    ),
    ObservationTerm(
        "planner_targets",
        lambda v: torch.cat([v.planner_action(0), v.planner_action(1)], dim=-1),
        lambda o: 2 * J,
        "the planner's actions for steps t and t+1 (15 + 15, joint order), from the planner table (with"
        " TaskOptions.history_steps K: this pair of each of the steps t−K … t, oldest first: against the joint"
        " positions' history they show how late the robot follows its plan)",
        history=True,
    ),
    ObservationTerm(
        "plan_tracking",
        lambda v, frames: v.song.tracking(v.joint_pos, frames),
        lambda o: J * (o.history_steps + 1),
        "q − q_plan(t − j) of the 15 joints (rad), j = K … 0 (oldest first; K = TaskOptions.history_steps):"
        " the joints against the planner's performance (its joint positions at the start of step t − j)",
        sensed=True,
        params=lambda o: {"frames": o.history_steps + 1},
        noise_period=J,  # every frame holds the same reading of q
    ),
)


@dataclass(frozen=True)
class TermTable:
    """The rows both backends build their MDP from (:data:`TERMS`; a test may extend it)."""

    rewards: tuple[RewardTerm, ...] = REWARDS
    observations: tuple[ObservationTerm, ...] = OBSERVATIONS
    # Which observation terms each TaskOptions.observation variant shows of the song.
    song_terms: Mapping[str, tuple[str, ...]] = field(
        default_factory=lambda: {"goals": ("contact_goals",), "phase": ("phase",), "none": ()}
    )

    def reward(self, name: str) -> RewardTerm:
        return next(t for t in self.rewards if t.name == name)

    def observation(self, name: str) -> ObservationTerm:
        return next(t for t in self.observations if t.name == name)

    def observation_terms(self, opts: TaskOptions) -> tuple[str, ...]:
        """The actor's (and the critic's) observation terms, in their order in the observation vector."""
        song = self.song_terms[opts.observation]
        if opts.observe_velocity:  # validate(): only with the contact goals
            song = (*song, "velocity_goals")
        if opts.observe_sticks:  # validate(): only with the contact goals
            song = (*song, "stick_goals")
        guided = ("planner_targets",) if opts.guidance == "residual" else ()
        if opts.observe_tracking:  # validate(): only with residual guidance
            guided = (*guided, "plan_tracking")
        return ("joint_pos", "joint_vel", "last_action", "drum_positions", "stick_tips", *song, *guided)

    def rewards_of(self, opts: TaskOptions) -> list[tuple[RewardTerm, float, dict[str, Any]]]:
        """Every reward term with its weight and params under ``opts`` (weight 0: off, but listed)."""
        return [(t, t.weight_of(opts), t.params(opts)) for t in self.rewards]


TERMS = TermTable()


def observation_terms(opts: TaskOptions) -> tuple[str, ...]:
    """:meth:`TermTable.observation_terms` of the project's table."""
    return TERMS.observation_terms(opts)
