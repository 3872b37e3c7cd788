"""Every tunable number of the planner drummer, in one frozen dataclass (numpy-free, simulator-free).

One line per field says where its value comes from: a measurement (the section of the benchmarks file
that holds it, cited by its title; tests/test_benchmarks_doc.py checks that each exists) or a physical
reason. The CLI reads these fields to generate its flags, ``run.json`` stores
:meth:`PlannerParams.to_dict`, and the planner's caches are keyed by them. This module imports only
the standard library, so reading the defaults costs no simulator import.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from robot_drummer.errors import UsageError

PlannerTiming = Literal["best", "open-loop", "closed-loop"]
TIMINGS: tuple[str, ...] = get_args(PlannerTiming)


@dataclass(frozen=True)
class AssignCosts:
    """Costs of the stick assignment's Viterbi pass (:mod:`robot_drummer.planner.assign`)."""

    # Per metre of tip travel per control step of time available: speed m/s × the 20-ms control period.
    travel: float = 1.0
    travel_period: float = 0.02  # s: turns tip speed (m/s) into metres per control step (50-Hz control)
    hurry: float = 2.0  # per control step short of the stick's min_gap (hand-set: two steps ≈ one skip)
    min_restrike_steps: int = 5  # the min_gap of a re-strike when none is given (5 × 20 ms: one PD stroke)
    side: float = 2.0  # per metre a stick plays across the body's midline (hand-set against crossing)
    crossed: float = 3.0  # left stick right of the right one in one step (hand-set: arms collide)
    crossed_margin: float = 0.05  # m of lateral overlap of two heads before the sticks count as crossed
    # Per drum of a step left unplayed (inf: every kept drum is struck). Measured on an older planner
    # (inf, 4, 2.5 and 1.5 tried): BENCHMARKS.md, "Defaults chosen by superseded measurements".
    skip: float = 2.5
    memory: int = 24  # control steps after which a stick's last strike no longer constrains the next (≈ 0.5 s)
    # Per loud strike (PlannerParams.loud_velocity) given to a stick with less than lift_gap_steps since its
    # last strike: it cannot lift high enough to land loud (PlannerParams.rushed). 0: velocity-blind (1 and 3
    # cost F1 on GMD train beats: BENCHMARKS.md, "Planner dynamics").
    rushed: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> AssignCosts:
        _check_keys(cls, d)
        kw: dict[str, Any] = {k: float(v) if isinstance(v, str) else v for k, v in d.items()}  # "inf" from JSON
        return cls(**kw)


def _default_assignments() -> tuple[AssignCosts, ...]:
    # The second lets the sticks cross (on this kit the ride sits left of and above the snare).
    # Measured on an older planner: BENCHMARKS.md, "Defaults chosen by superseded measurements".
    return (AssignCosts(), AssignCosts(side=0.2, crossed=0.0))


@dataclass(frozen=True)
class PlannerParams:
    """The planner's knobs. Changing one changes the planner's tables (and their cache keys)."""

    # --- which table, and which variants of it the closed loop tries -------------------------------
    # "best": replay the open- and closed-loop tables and keep the better; or one of them. The default
    # is the standalone planner's (``--policy planner``); TaskOptions.planner sets the guide's own.
    # "help" is the metadata key options.fields reads (this module sits below options: no import).
    timing: PlannerTiming = field(
        default="best",
        metadata={
            "help": "the planner's downstroke timing: open-loop (calibrated leads), closed-loop (predicted)"
            " or best (replay both in simulation, keep the better)"
        },
    )
    # Repair the closed-loop table (planner.repair). Measured on an older planner:
    # BENCHMARKS.md, "Defaults chosen by superseded measurements".
    repair: bool = True
    # The set-up's approximate shortcuts (planner.timing, planner.plan): depths predicted slowest first and
    # given up once one lands early; no predictions while a stroke would land early (``wait_margin``) or
    # while the stick rests on its next drum; only the best ``FAST_REPAIRED`` closed loops repaired. About
    # 2× faster again, but the tables change, and on the benchmark the mean F1 fell a little while the
    # velocity scores rose: BENCHMARKS.md, "Planner set-up speed" (off: the exact set-up).
    fast: bool = field(
        default=False,
        metadata={
            "help": "the planner's approximate set-up shortcuts (about 2x faster; other tables: a little lower"
            " mean F1, better velocities on the benchmark)"
        },
    )
    # Waist velocity feedbacks (s) tried by the closed loop, the best replay kept (the feedback helps some songs,
    # hurts others). Measured on an older planner: BENCHMARKS.md, "Defaults chosen by superseded measurements".
    waist_damping: tuple[float, ...] = (0.0, 0.05)
    # Stick assignments tried by the closed loop (each distinct one with each waist variant).
    assignments: tuple[AssignCosts, ...] = field(default_factory=_default_assignments)

    # --- poses (planner.poses) ---------------------------------------------------------------------
    lifts: tuple[float, ...] = (0.02, 0.04, 0.07)  # m above the head (the kit's heads sit ≥ 8 cm apart)
    # Strike targets below the head surface (deeper: faster downstroke); one depth for all strikes plays worse
    # than a depth per strike, each depth winning on other songs. Measured on an older planner:
    # BENCHMARKS.md, "Defaults chosen by superseded measurements".
    presses: tuple[float, ...] = (0.02, 0.04, 0.06, 0.08, 0.10)
    press: int = 2  # index into presses of the open-loop depth (the best single depth above)
    rest_height: float = 0.05  # m over its home drum where a tip rests (clear of the head)
    via_dz: float = 0.05  # m of head-height difference above which travel goes round the higher head
    rim_clearance: float = 0.03  # m beyond a rim (plus the tip radius) where the tip rises
    edge: float = 0.035  # m inside the rim where a cymbal over another head is struck
    waist_limit: float = 1.2  # rad, largest waist turn tried for a stick that cannot reach straight
    waist_step: float = 0.1  # rad between the waist turns tried
    ik_restarts: int = 8  # IK starts per pose (the seed, then random ones): converged poses nearest the seed
    ik_restart_noise: float = 0.4  # rad, spread of the random IK starts around the seed
    ik_iters: int = 400  # damped-least-squares iterations per IK start (converges in < 100 on this arm)
    settle_steps: int = 80  # physics steps a lift is held before a lead is calibrated (0.4 s: the PD settles)
    calibrate_steps: int = 60  # physics steps a calibration downstroke may take to touch (0.3 s)
    fallback_lead: int = 3  # control steps of lead where a calibration downstroke never touches

    # --- lifts between strikes (both loops) --------------------------------------------------------
    # The middle lift under this many control steps between a stick's strikes, else the top one; the
    # lowest is never commanded (from 2 cm the PD builds barely more than the hit threshold).
    # Measured on an older planner: BENCHMARKS.md, "Defaults chosen by superseded measurements".
    lift_gap_steps: int = 8
    open_loop_release_steps: int = 2  # control steps after a strike before the open loop's next downstroke

    # --- closed-loop timing (planner.timing) -------------------------------------------------------
    horizon: int = 12  # control steps ahead of a strike at which predictions start (> the slowest lead)
    # With ``fast``: control steps before a downstroke could first land in its target step (a stroke predicted
    # early a few steps ago, started a step later, lands about a step later) that predictions resume: a margin
    # for the stroke's duration changing as the arm settles (not tuned; its cost and the tables it gives
    # are in BENCHMARKS.md, "Planner set-up speed").
    wait_margin: int = 2
    late_margin: int = 3  # control steps past the target a prediction keeps looking for the strike
    bounce_steps: int = 2  # control steps after a predicted strike watched for bounces (a rebound's time)
    # Via points are passed once the tip is this close (m), or given up after via_steps. Chosen by the mean
    # F1 over the 13 real songs of an older planner (commit b0e9d31).
    via_tolerance: float = 0.04
    via_steps: int = 4
    travel_rate: float = 0.2  # rad per control step of travel (measured best of 0.1, 0.2, 0.35 on the real files)
    guard_dist: float = 0.10  # m from a head within which travel is checked for early strikes
    guard_steps: int = 4  # control steps that check looks ahead (one stroke)
    # Arm velocity feedback (s) on travel commands (0 to 0.03 s tried). Measured on an older planner:
    # BENCHMARKS.md, "Defaults chosen by superseded measurements".
    travel_damping: float = 0.01
    stroke_steps: int = 3  # control steps of a downstroke and its release (the calibrated leads: 2–3)
    # Physics substeps a landing keeps from its step's edges where a depth allows: a strike in a
    # step's first or last substep moves to the next step under a millisecond of perturbation.
    # Measured: BENCHMARKS.md, "Planner: the edge margin" (alone it plays held-out beats a little
    # worse; under exploration noise, better: TaskOptions' guide uses 1).
    edge_margin: int = field(
        default=0,
        metadata={
            "help": "physics substeps the planner's strikes keep inside their control step's edges where a"
            " depth allows (robust to small perturbations: exploration noise, a heavier stick)"
        },
    )

    # --- dynamics (functional.velocity: a strike's MIDI velocity from its peak force) ---------------
    # The closed loop predicts each strike depth's velocity with its landing and plays the one nearest
    # the MIDI velocity among those that land in the target step (after onsets and edges, before
    # the substep nearest the onset). Measured: BENCHMARKS.md, "Planner dynamics".
    dynamics: bool = field(
        default=True,
        metadata={
            "help": "play the MIDI velocities (stroke depth and lift per target velocity; off: the paper's"
            " one-intensity planner)"
        },
    )
    # From this target velocity a stroke starts from the top lift where the gap allows; softer ones
    # from the middle lift (a ghost note from a low stick).
    loud_velocity: int = 64
    # Below this target velocity (a ghost note) from the lowest lift: barely above the hit threshold.
    ghost_velocity: int = 32
    # MIDI units: a downstroke that would land in the target step waits a step where a depth that
    # lands within the step before it is this much nearer the target velocity (a louder stroke).
    velocity_wait: int = 16
    # MIDI units within which two depths count as equally loud (then the one nearer the MIDI onset):
    # the velocity-aware onset F1's tolerance is about this on a 1–127 range.
    velocity_bin: int = 12

    # --- repair pass (planner.repair) --------------------------------------------------------------
    repair_before: int = 12  # control steps before a wrong step an edit may re-time (a stroke and its travel)
    # Control steps after it that score an edit (at least each stick's next strike; 12, 30 and 50 tried).
    # Measured on an older planner: BENCHMARKS.md, "Defaults chosen by superseded measurements".
    repair_after: int = 30
    repair_release: int = 2  # rows past the wrong step the re-timed stretch extends (the release)
    repair_shifts: tuple[int, ...] = (-3, -2, -1, 1, 2, 3)  # control steps an edit moves a stretch by

    def __post_init__(self) -> None:
        if self.timing not in TIMINGS:
            raise UsageError(f"must be one of {', '.join(TIMINGS)}, got {self.timing!r}", setting="timing")
        if not 0 <= self.press < len(self.presses):
            raise UsageError(f"must index presses (0 … {len(self.presses) - 1}), got {self.press}", setting="press")
        if self.edge_margin < 0:
            raise UsageError(f"must be >= 0, got {self.edge_margin}", setting="edge_margin")
        if len(self.lifts) != 3:
            raise UsageError(f"must be three heights (low, middle, top), got {self.lifts}", setting="lifts")

    @property
    def waist_turns(self) -> tuple[float, ...]:
        """Waist angles tried for a stick that cannot reach straight, smallest turn first."""
        n = int(round(self.waist_limit / self.waist_step))
        return tuple(sorted((round(k * self.waist_step, 6) for k in range(-n, n + 1)), key=abs))

    def lift_for_gap(self, gap_steps: int, velocity: float = 127.0) -> int:
        """Index into ``lifts`` for the control steps a stick has between strikes (``lift_gap_steps``)
        and, with ``dynamics``, the strike's target velocity (a soft one from the middle lift)."""
        if self.dynamics and velocity < self.ghost_velocity:
            return 0
        if self.dynamics and velocity < self.loud_velocity:
            return 1
        return 2 if gap_steps >= self.lift_gap_steps else 1

    def rushed(self, gap_steps: int, velocity: float) -> bool:
        """Whether a loud strike (``loud_velocity``) has too short a gap for the top lift."""
        return self.dynamics and velocity >= self.loud_velocity and gap_steps < self.lift_gap_steps

    def pose_key(self) -> tuple:
        """The fields the poses and leads depend on (the poses cache's key)."""
        return tuple((f, getattr(self, f)) for f in POSE_PARAMS)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (tuples become lists, ``inf`` stays a float: json writes Infinity)."""
        d = dataclasses.asdict(self)
        d["assignments"] = [a.to_dict() for a in self.assignments]
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PlannerParams:
        """The inverse of :meth:`to_dict` (JSON lists become the tuples they were); unknown keys are an error."""
        _check_keys(cls, d)
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name not in d:
                continue
            v = d[f.name]
            if f.name == "assignments":
                v = tuple(AssignCosts.from_dict(a) for a in v)
            elif isinstance(v, list):
                v = tuple(v)
            kw[f.name] = v
        return cls(**kw)

    def digest(self) -> str:
        """A stable string of every value (cache keys): repr of the sorted dict, ``inf`` spelled out."""
        return repr(sorted(_stable(self.to_dict()).items()))


FAST_REPAIRED = 2  # closed loops repaired with ``fast`` (17 GMD train beats: none lost F1 against all four)

POSE_PARAMS = (
    "lifts",
    "presses",
    "press",
    "rest_height",
    "via_dz",
    "rim_clearance",
    "edge",
    "waist_limit",
    "waist_step",
    "ik_restarts",
    "ik_restart_noise",
    "ik_iters",
    "settle_steps",
    "calibrate_steps",
    "fallback_lead",
)


def _stable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _stable(x) for k, x in sorted(v.items())}
    if isinstance(v, list | tuple):
        return [_stable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


def _check_keys(cls: Any, d: Mapping[str, Any]) -> None:
    unknown = set(d) - {f.name for f in dataclasses.fields(cls)}
    if unknown:
        raise ValueError(f"unknown {cls.__name__} settings: {', '.join(sorted(unknown))}")
