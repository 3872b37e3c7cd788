"""Knobs of the generalist drummer's training (:class:`GeneralistOptions`).

``robot-drummer generalist`` builds its flags from these fields; the run's
``generalist.json`` records them. What the network sees and how it acts are the
run's :class:`~robot_drummer.options.task.TaskOptions` (lookahead, action scale, …)
and its layer sizes ``PPOOptions.hidden_dims``: they live there, not here.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal, get_args

from robot_drummer.errors import UsageError
from robot_drummer.options.fields import knob

Split = Literal["train", "validation", "test"]
SPLITS: tuple[str, ...] = get_args(Split)
TeacherKind = Literal["corrective", "table"]
TEACHERS: tuple[str, ...] = get_args(TeacherKind)
# The generalist's layer sizes (PPOOptions.hidden_dims of its run): measured in BENCHMARKS.md, "Generalist drummer".
GENERALIST_HIDDEN_DIMS = (512, 256, 128)
# Its lookahead (TaskOptions.lookahead_s of its run), seconds.
GENERALIST_LOOKAHEAD_S = 0.5
# Its teacher's edge margin (TaskOptions.planner.edge_margin of its run): strikes a substep inside their
# step, so that an imitation a little off still lands them in it (BENCHMARKS.md, "Generalist drummer").
GENERALIST_EDGE_MARGIN = 1


@dataclass
class GeneralistOptions:
    """How the generalist is learned from the planner drummer (docs/generalist.md: how the shipped one was)."""

    # Which Groove MIDI Dataset files the demonstrations come from (info.csv's columns).
    split: Split = knob("train", "the Groove MIDI Dataset split the demonstrations come from")
    min_seconds: float = knob(5.0, "leave out files shorter than this (s)")
    max_seconds: float = knob(40.0, "leave out files longer than this (s)")
    max_songs: int | None = knob(None, "at most this many files, picked by a seeded shuffle (default: all)")
    # More data: each file also at a faster and a slower tempo (each copy set up and played as a file of its own).
    tempo_stretch: float = knob(0.0, "also learn from each file this fraction faster and slower (0.1: ×0.9, ×1.1)")
    # The weighting rule: a file the planner plays below this F1 is left out (its mistakes are not taught).
    min_planner_f1: float = knob(0.8, "leave out files the planner plays below this paper-metric F1")
    # corrective: the planner's closed loop from each visited state (docs/generalist.md); table: its table's action
    # at the visited state's song step, whatever the state.
    teacher: TeacherKind = knob("corrective", "what labels a visited state: the closed loop from it, or the table")
    rollouts: int = knob(3, "rollouts per song and round of demonstrations")
    noise_std: float = knob(0.05, "std of the Gaussian action noise the demonstration rollouts play with")
    # Default 0: DAgger lowered the validation F1 in every round measured with the table teacher
    # (BENCHMARKS.md, "Generalist drummer") and with the corrective one, and moved it by no more than a fit's
    # noise once the stick schedule was shown (BENCHMARKS.md, "The generalist's corrective teacher").
    dagger_rounds: int = knob(0, "DAgger rounds after behaviour cloning: the network plays, the teacher relabels")
    # Robust by construction: the student's DAgger rollouts in randomized worlds, labelled there by the corrective
    # teacher (whose simulation is that world: docs/generalist.md). Round 0 and the weighting rule: the nominal world.
    randomize: float = knob(
        0.0,
        "DAgger rollouts each in a world drawn within this multiple of the robustness suite's perturbations"
        " (motors, damping, kit, sticks, observation noise; no latency; as train --randomize; 0: nominal)",
    )
    epochs: int = knob(60, "behaviour cloning: passes over the planner's demonstrations")
    dagger_epochs: int = knob(8, "passes over the aggregated dataset after each DAgger round (continuing the fit)")
    batch_size: int = knob(512, "behaviour-cloning minibatch size")
    # Each fit anneals the rate from learning_rate to learning_rate / 20 (cosine): the last passes refine.
    learning_rate: float = knob(1e-3, "Adam learning rate at the start of each fit (cosine-annealed to 1/20)")
    seed: int = knob(0, "seed of the file shuffle, the noise and the network")

    def validate(self) -> None:
        """Raise UsageError naming the first impossible setting."""
        if self.split not in SPLITS:
            raise UsageError(f"{self.split!r} is not one of {', '.join(SPLITS)}", "split")
        if self.teacher not in TEACHERS:
            raise UsageError(f"{self.teacher!r} is not one of {', '.join(TEACHERS)}", "teacher")
        for name in ("rollouts", "epochs", "dagger_epochs", "batch_size"):
            if getattr(self, name) < 1:
                raise UsageError("must be >= 1", name)
        if self.max_songs is not None and self.max_songs < 1:
            raise UsageError("must be >= 1", "max_songs")
        if self.randomize and self.teacher != "corrective":
            raise UsageError("randomized worlds need the corrective teacher (a table cannot follow them)", "randomize")
        if not 0 <= self.tempo_stretch < 0.5:
            raise UsageError("must be in [0, 0.5)", "tempo_stretch")
        for name in ("min_seconds", "noise_std", "dagger_rounds", "min_planner_f1", "randomize"):
            if getattr(self, name) < 0:
                raise UsageError("must be >= 0", name)
        if self.max_seconds <= self.min_seconds:
            raise UsageError("must be more than --min-seconds", "max_seconds")
        if not self.learning_rate > 0:
            raise UsageError("must be positive", "learning_rate")

    def to_dict(self) -> dict:
        return asdict(self)
