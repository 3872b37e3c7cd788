"""The planner drummer: stick assignment → timed strike/lift poses → joint targets.

Each stick follows its strikes (from :mod:`robot_drummer.planner.assign`):
lifted over its next drum (higher when there is more time), down ``lead``
steps before the strike, up again right after (poses and leads from
:mod:`robot_drummer.planner.poses`). The result is a joint-target table over
the rollout window, fed to the same PD controller as the learned policy
(actions a = (q_cmd − q0)/β).

:func:`plan_song` computes a :class:`PlanResult` (pure: the same inputs give an equal result;
the closed-loop table is cached on disk by :mod:`robot_drummer.planner.cache`); :class:`Planner`
is the accessor the rollouts, the env and the exporter read it through.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.planner.assign import LEFT, RIGHT, Assignment, assign_sticks, reach_f1
from robot_drummer.planner.cache import load_npz, save_npz, source_digest, table_path
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.planner.params import FAST_REPAIRED, TIMINGS, AssignCosts, PlannerParams
from robot_drummer.planner.poses import HOME, Poses, build_poses
from robot_drummer.planner.repair import RepairReport, repair_commands
from robot_drummer.planner.scene import Scene, played_rows, replay, table_f1
from robot_drummer.planner.timing import ARMS, TOP, ClosedLoop, TimingReport, W, min_gaps, waist_leader
from robot_drummer.planner.variants import WORKERS_ENV, WorkersError, planner_workers, run_jobs

__all__ = ["TIMINGS", "WORKERS_ENV", "PlanResult", "Planner", "WorkersError", "plan_song", "planner_workers"]


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Everything the planner decided for one song and window (compare with ``==``: arrays by value)."""

    start_step: int
    end_step: int
    commands: np.ndarray  # [S, 15] joint targets of song steps start_step … end_step
    actions: np.ndarray  # [S, 15] policy actions a = (q_cmd − q0)/β of the same steps
    mode: str  # "open-loop" or "closed-loop": which table it is
    assignment_variant: int  # index into PlannerParams.assignments of the table's stick assignment
    assignment: Assignment
    waist_damping: float | None  # the closed-loop table's waist feedback (None: no closed loop run)
    timing: TimingReport | None  # the closed-loop pass of the kept variant
    repair: RepairReport | None  # its repair pass
    simulated_f1: dict[str, float] = field(default_factory=dict)  # timing "best": each table's replay F1
    reach_f1: float = float("nan")  # the best F1 two sticks get with the planner's stroke times

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PlanResult):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    __hash__ = None  # type: ignore[assignment]  # arrays inside: not hashable


def _same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (np.isnan(a) and np.isnan(b))
    # Reports and assignments hold floats that may be NaN (a strike without a MIDI onset): their
    # reprs are equal exactly when their values are (repr of a float round-trips).
    return repr(a) == repr(b)


@dataclass(frozen=True)
class SetupContext:
    """What every set-up job of one song shares (inherited by forked workers, never pickled)."""

    cfg: PlannerCfg
    poses: Poses
    scene: Scene
    chain: ContactChain
    window: tuple[int, int]


def default_window(chain: ContactChain, cfg: PlannerCfg) -> tuple[int, int]:
    """Song steps from ``lead_in_steps`` before the first contact to ``tail_steps`` after the last."""
    first = int(chain.steps[0]) if len(chain) else 0
    last = int(chain.steps[-1]) if len(chain) else 0
    return first - cfg.lead_in_steps, max(chain.num_steps, last + cfg.tail_steps + 1)


def rest_tips(cfg: PlannerCfg) -> np.ndarray:
    """Where the tips rest: ``rest_height`` over each stick's home drum."""
    return cfg.kit.centres()[list(HOME)] + np.array([0, 0, cfg.params.rest_height])


def assign(chain: ContactChain, cfg: PlannerCfg, poses: Poses, variant: int) -> Assignment:
    """The stick assignment of ``params.assignments[variant]`` (the default costs without any)."""
    p = cfg.params
    costs = p.assignments[variant] if p.assignments else AssignCosts()
    heads = cfg.kit.heads()
    drum_pos = np.stack([heads[d][0] for d in heads])
    loud = (float(p.loud_velocity), p.lift_gap_steps) if p.dynamics else (128.0, 0)
    return assign_sticks(chain, drum_pos, rest_tips(cfg), costs, min_gap=min_gaps(poses, p), loud=loud)


def song_reach_f1(chain: ContactChain, cfg: PlannerCfg, poses: Poses) -> float:
    """The best F1 two sticks can get on the chain with the planner's stroke times (``min_gaps``):
    what no stick assignment can beat (:func:`robot_drummer.planner.assign.reach_f1`)."""
    heads = cfg.kit.heads()
    drum_pos = np.stack([heads[d][0] for d in heads])
    return reach_f1(chain, drum_pos, rest_tips(cfg), min_gaps(poses, cfg.params))


def open_loop_table(poses: Poses, params: PlannerParams, a: Assignment, window: tuple[int, int]) -> np.ndarray:
    """Open-loop commands (calibrated leads); each stick plans its arm and a wanted waist angle,
    the shared waist follows :func:`~robot_drummer.planner.timing.waist_leader`."""
    start, end = window
    n = end - start + 1
    cmd = np.tile(poses.rest, (n, 1))
    want = np.zeros((2, n))
    soon = np.full((2, n), 10**9)
    for s in (LEFT, RIGHT):
        _open_loop_stick(poses, params, a.for_stick(s), s, window, cmd, want[s], soon[s])
    cmd[:, W] = want[waist_leader(soon, want), np.arange(n)]
    return cmd


def _open_loop_stick(poses, params, strikes, s, window, cmd, want, soon) -> None:
    """One stick's arm columns of the open-loop table, its waist wish and next-strike steps (in place)."""
    start, end = window
    n, idx = end - start + 1, ARMS[s]
    if not strikes:
        return
    prev_step, cursor = start - 100, start
    for st in strikes:
        h = params.lift_for_gap(st.step - prev_step)
        lead = int(poses.lead[s, st.drum, h])
        down_from = min(max(st.step - lead, prev_step + params.open_loop_release_steps, cursor), st.step)
        # Lift over this drum until the downstroke, then strike; release after the step.
        for t in range(cursor, down_from):
            cmd[t - start, idx] = poses.lift[s, st.drum, h, idx]
            want[t - start] = poses.lift[s, st.drum, h, W]
        for t in range(down_from, st.step + 1):
            if 0 <= t - start < n:
                cmd[t - start, idx] = poses.strike[s, st.drum, params.press, idx]
                want[t - start] = poses.strike[s, st.drum, params.press, W]
        for t in range(cursor, st.step + 1):
            if 0 <= t - start < n:
                soon[t - start] = st.step
        cursor, prev_step = st.step + 1, st.step
    last = strikes[-1]
    for t in range(cursor, end + 1):
        cmd[t - start, idx] = poses.lift[s, last.drum, TOP, idx]
        want[t - start] = poses.lift[s, last.drum, TOP, W]


@dataclass(frozen=True)
class VariantJob:
    """One closed-loop job: a stick assignment's strikes with one waist feedback."""

    ctx: SetupContext
    assignment: Assignment
    waist_damping: float
    repair: bool = False  # repair the table too, in the same job (when every variant is repaired)

    def __call__(self, progress: Callable[[int], None]):
        c, p = self.ctx, self.ctx.cfg.params
        a = self.assignment
        loop = ClosedLoop(c.scene, c.poses, p, (a.for_stick(LEFT), a.for_stick(RIGHT)), *c.window, self.waist_damping)
        table, played = loop.run(progress)
        targets = c.chain.targets
        f1 = table_f1(played_rows(played, targets, c.window[0]), targets)
        repaired = RepairJob(c, table, f1)(progress) if self.repair else None
        return f1, table, loop.report, played, repaired


@dataclass(frozen=True)
class RepairJob:
    """One repair job: a closed-loop variant's table, repaired (:mod:`robot_drummer.planner.repair`)."""

    ctx: SetupContext
    table: np.ndarray
    f1: float  # the table's replay F1 (its closed loop played it)

    def __call__(self, progress: Callable[[int], None]):
        c = self.ctx
        return repair_commands(c.scene, c.cfg.params, self.table, c.chain.targets, c.window[0], self.f1, progress)


@dataclass(frozen=True)
class _OpenLoopReplay:
    """The open-loop table's replay F1 (timing "best" compares it with the closed loop's)."""

    ctx: SetupContext
    table: np.ndarray

    def __call__(self, progress: Callable[[int], None]) -> float:
        c = self.ctx
        played = replay(c.scene, self.table, c.chain.num_steps, c.window[0])[0]
        progress(len(self.table))
        return table_f1(played, c.chain.targets)


def plan_song(
    chain: ContactChain,
    cfg: PlannerCfg,
    window: tuple[int, int] | None = None,
    progress: bool = False,
    workers: int | None = None,
) -> PlanResult:
    """The planner's table of a song over ``window`` (song steps; default :func:`default_window`).

    ``progress``: one bar (drawn on a terminal only) over every simulation of the set-up, with an
    ETA; ``workers``: processes for the set-up's simulations (default :func:`planner_workers`). Neither
    changes the result.
    """
    window = default_window(chain, cfg) if window is None else window
    poses = build_poses(cfg)
    p = cfg.params
    if p.timing == "open-loop" or not len(chain):
        base = assign(chain, cfg, poses, 0)
        table = open_loop_table(poses, p, base, window)
        return PlanResult(window[0], window[1], table, _actions(table, poses, cfg), "open-loop", 0, base,
                          None, None, None, {}, song_reach_f1(chain, cfg, poses))  # fmt: skip
    path = table_path(chain, cfg, window, source_digest())
    n = window[1] - window[0] + 1
    found = _load_table(path, (n, len(poses.rest)))
    if found is None:
        found = _closed_loop(chain, cfg, poses, window, progress, planner_workers(workers))
        _save_table(path, found)
    open_table = open_loop_table(poses, p, found.base, window)
    simulated = {"open-loop": found.f1s[0], "closed-loop": found.f1s[1]} if p.timing == "best" else {}
    # With dynamics a tie goes to the closed loop: the open-loop table plays one intensity.
    closed_wins = p.timing == "closed-loop" or simulated["closed-loop"] > simulated["open-loop"]
    if closed_wins or (p.dynamics and simulated["closed-loop"] >= simulated["open-loop"]):
        table, mode, variant, a = found.table, "closed-loop", found.variant, found.kept
    else:
        table, mode, variant, a = open_table, "open-loop", 0, found.base
    return PlanResult(window[0], window[1], table, _actions(table, poses, cfg), mode, variant, a,
                      found.damping, found.timing, found.repair, simulated, found.reach)  # fmt: skip


def _actions(commands: np.ndarray, poses: Poses, cfg: PlannerCfg) -> np.ndarray:
    return (commands - poses.rest) / cfg.action_scale


@dataclass(frozen=True)
class _Found:
    """What the closed-loop set-up found (and the table cache holds)."""

    table: np.ndarray  # the kept variant's repaired closed-loop table
    f1s: tuple[float, float]  # replay F1 of the open-loop table (NaN unless timing "best") and of it
    variant: int  # its index into PlannerParams.assignments
    damping: float  # its waist feedback
    timing: TimingReport
    repair: RepairReport | None
    base: Assignment  # the first assignment (the open-loop table's)
    kept: Assignment  # the kept variant's
    reach: float


@dataclass(frozen=True)
class _Assign:
    """One stick assignment's Viterbi pass (or, with ``variant`` None, the reach bound's)."""

    chain: ContactChain
    cfg: PlannerCfg
    poses: Poses
    variant: int | None

    def __call__(self, progress: Callable[[int], None]):
        if self.variant is None:
            return song_reach_f1(self.chain, self.cfg, self.poses)
        return assign(self.chain, self.cfg, self.poses, self.variant)


def _closed_loop(chain, cfg, poses, window, progress, workers) -> _Found:
    """The assignments and the reach bound side by side; then every distinct variant (and the
    open-loop replay with timing "best") side by side; the variant that plays best is kept."""
    from tqdm import tqdm

    p = cfg.params
    n = window[1] - window[0] + 1
    found = run_jobs([_Assign(chain, cfg, poses, k) for k in range(max(1, len(p.assignments)))] +
                     [_Assign(chain, cfg, poses, None)], workers, lambda k: None)  # fmt: skip
    *all_assignments, reach = found
    assignments: list[tuple[int, Assignment]] = []
    for k, a in enumerate(all_assignments):
        if all(a.strikes != b.strikes for _, b in assignments):  # the same strikes play the same
            assignments.append((k, a))
    base = all_assignments[0]
    ctx = SetupContext(cfg, poses, Scene(cfg), chain, window)
    variants = [(k, a, d) for k, a in assignments for d in (p.waist_damping or (0.0,))]
    repaired = (min(len(variants), FAST_REPAIRED) if p.fast else len(variants)) if p.repair else 0
    every = p.repair and repaired == len(variants)  # each variant's job repairs its own table: one batch
    jobs: list = [VariantJob(ctx, a, d, repair=every) for _, a, d in variants]
    if p.timing == "best":
        jobs.append(_OpenLoopReplay(ctx, open_loop_table(poses, p, base, window)))
    bar = tqdm(total=n * (len(variants) + repaired + (p.timing == "best")), desc="planner set-up", unit="step",
               disable=None if progress else True, leave=False)  # fmt: skip
    with bar:
        results = run_jobs(jobs, workers, bar.update)
        loops = results[: len(variants)]
        # The best closed loops are repaired (ties: the first: default assignment, no feedback): every one,
        # or with ``fast`` the best FAST_REPAIRED (docs/planner.md: the measurement).
        ranked = sorted(range(len(variants)), key=lambda i: -loops[i][0])[:repaired]
        if every:
            repairs = [loops[i][4] for i in ranked]
        else:
            repairs = run_jobs([RepairJob(ctx, loops[i][1], loops[i][0]) for i in ranked], workers, bar.update)
    best = None
    for i, (k, a, damping) in enumerate(variants):
        f1, table, timing = loops[i][:3]
        repair = None
        if i in ranked:
            table, repair = repairs[ranked.index(i)]
            f1 = repair.f1_after
        if best is None or f1 > best[0]:  # ties: the first (default assignment, no feedback)
            best = (f1, table, k, damping, timing, repair, a)
    assert best is not None
    f1, table, k, damping, timing, repair, kept = best
    open_f1 = results[-1] if p.timing == "best" else float("nan")
    return _Found(table, (open_f1, f1), k, damping, timing, repair, base, kept, reach)


def _save_table(path, found: _Found) -> None:
    landed = found.timing.landed
    repair = found.repair
    save_npz(
        path,
        {
            "commands": found.table,
            "simulated_f1": np.array(found.f1s),
            "predictions": np.array(found.timing.predictions),
            "landed_at": np.array(list(landed), dtype=np.int64).reshape(-1, 2),
            "landed": np.array(list(landed.values()), dtype=np.int64),
            **({} if repair is None else {"repair": np.array(dataclasses.astuple(repair))}),
            "waist_damping": np.array(found.damping),
            "assignment_variant": np.array(found.variant),
            "reach_f1": np.array(found.reach),
            **found.base.to_arrays("base_"),
            **found.kept.to_arrays("kept_"),
        },
    )


def _load_table(path, shape) -> _Found | None:
    f = load_npz(path)
    if f is None:
        return None
    try:
        if f["commands"].shape != shape:
            return None
        landed = dict(zip(map(tuple, f["landed_at"].tolist()), f["landed"].tolist(), strict=True))
        timing = TimingReport(int(f["predictions"]), landed)
        repair = None
        if "repair" in f:
            ex, tried, kept, before, after = f["repair"].tolist()
            repair = RepairReport(int(ex), int(tried), int(kept), before, after)
        f1s = (float(f["simulated_f1"][0]), float(f["simulated_f1"][1]))
        base, kept = Assignment.from_arrays(f, "base_"), Assignment.from_arrays(f, "kept_")
        return _Found(f["commands"], f1s, int(f["assignment_variant"]), float(f["waist_damping"]), timing, repair,
                      base, kept, float(f["reach_f1"]))  # fmt: skip
    except (KeyError, ValueError, TypeError):  # a damaged or older cache file is computed again
        return None


class Planner:
    """Joint-target table of a song for the rollout window ``[start_step, end_step]`` (a thin
    accessor over :func:`plan_song`'s :class:`PlanResult`)."""

    def __init__(
        self,
        chain: ContactChain,
        cfg: PlannerCfg,
        start_step: int | None = None,
        end_step: int | None = None,
        progress: bool = False,
        workers: int | None = None,
    ):
        start, end = default_window(chain, cfg)
        window = (start if start_step is None else start_step, end if end_step is None else end_step)
        self._init(chain, cfg, plan_song(chain, cfg, window, progress, workers))

    def _init(self, chain: ContactChain, cfg: PlannerCfg, result: PlanResult) -> None:
        self.chain, self.task, self.result = chain, cfg, result
        self._states: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def from_result(cls, chain: ContactChain, cfg: PlannerCfg, result: PlanResult) -> Planner:
        """The accessor of a result computed elsewhere (e.g. before the env cfg is built)."""
        plan = cls.__new__(cls)
        plan._init(chain, cfg, result)
        return plan

    start_step = property(lambda self: self.result.start_step)
    end_step = property(lambda self: self.result.end_step)
    commands = property(lambda self: self.result.commands)
    mode = property(lambda self: self.result.mode)
    assignment = property(lambda self: self.result.assignment)
    assignment_variant = property(lambda self: self.result.assignment_variant)
    waist_damping = property(lambda self: self.result.waist_damping)
    timing = property(lambda self: self.result.timing)
    repair = property(lambda self: self.result.repair)
    simulated_f1 = property(lambda self: self.result.simulated_f1)

    def reach_f1(self) -> float:
        """The best F1 two sticks can get on the chain with this planner's stroke times."""
        return self.result.reach_f1

    def rushed(self) -> int:
        """Loud strikes (``PlannerParams.loud_velocity``) whose stick has too few steps since its
        previous strike for the top lift: a fast passage leaves them softer than asked."""
        p, out = self.task.params, 0
        for stick in (LEFT, RIGHT):
            prev = None
            for st in self.assignment.for_stick(stick):
                out += prev is not None and p.rushed(st.step - prev, st.velocity)
                prev = st.step
        return out

    def actions(self) -> np.ndarray:
        """``[S, 15]`` policy actions a = (q_cmd − q0)/β over the window."""
        return self.result.actions

    def action_at(self, steps: np.ndarray) -> np.ndarray:
        """Actions for song steps (clamped to the window), ``[B, 15]``."""
        a = self.result.actions
        i = np.clip(np.asarray(steps) - self.start_step, 0, len(a) - 1)
        return a[i]

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """``[S, 15]`` joint positions and velocities of the planner's performance over the window.

        Row i is the robot's state at the start of song step ``start_step + i`` when the
        table is played from the rest pose in plain MuJoCo (computed once, on first use):
        where planner state initialization starts an episode.
        """
        if self._states is None:
            _, qpos, qvel = replay(Scene(self.task), self.commands, self.chain.num_steps, self.start_step)
            self._states = (qpos, qvel)
        return self._states
