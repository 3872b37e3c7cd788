"""The planner drummer: stick assignment → timed strike/lift poses → joint targets.

Each stick follows its strikes (from :mod:`robot_drummer.planner.assign`):
lifted over its next drum (higher when there is more time), down ``lead``
steps before the strike, up again right after (poses and leads from
:mod:`robot_drummer.planner.poses`). The result is a joint-target table over
the rollout window, fed to the same PD controller as the learned policy
(actions a = (q_cmd − q0)/β).
"""

from __future__ import annotations

import dataclasses
import hashlib
import multiprocessing as mp
import os
from collections.abc import Generator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.planner.assign import LEFT, RIGHT, AssignCosts, Assignment, Strike, assign_sticks, reach_f1
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.planner.poses import (
    HOME,
    PRESS,
    WAIST,
    Poses,
    arm_joints,
    build_poses,
    cache_path,
    lift_for_gap,
    save_cache_npz,
    source_digest,
)
from robot_drummer.planner.repair import RepairReport, repair_commands
from robot_drummer.planner.timing import TimingReport, min_gaps, replay, replay_f1, timed_commands
from robot_drummer.sim.robot import ACTUATED_JOINTS

TIMINGS = ("best", "open-loop", "closed-loop")
# At most this many processes compute the closed-loop variants side by side (default: the cores this
# process may run on); 1: one after the other, in this process (e.g. a cluster task given one CPU).
WORKERS_ENV = "ROBOT_DRUMMER_PLANNER_WORKERS"


# Whether planners built without an explicit ``progress`` draw their set-up's bars: callers that build
# planners deep inside (the training env's cfg factory) switch them off with ``progress_bars(False)``.
_PROGRESS: ContextVar[bool] = ContextVar("planner_progress", default=True)


@contextmanager
def progress_bars(on: bool) -> Generator[None]:
    """Within the block, planners built without ``progress=`` draw their bars only if ``on``."""
    token = _PROGRESS.set(on)
    try:
        yield
    finally:
        _PROGRESS.reset(token)


class WorkersError(ValueError):
    """A bad ``ROBOT_DRUMMER_PLANNER_WORKERS``: the CLI prints this one line and exits 2."""

    exit_status = 2


@dataclasses.dataclass(frozen=True)
class _VariantJob:
    """One closed-loop table to compute: a stick assignment's strikes with one waist feedback."""

    cfg: PlannerCfg
    poses: Poses
    sticks: tuple[list[Strike], list[Strike]]
    window: tuple[int, int]  # start_step, end_step
    waist_damping: float
    targets: np.ndarray
    score: bool  # replay it for its F1 (several tables to choose from)
    label: str
    position: int  # of its progress bar
    progress: bool


def _variant_table(job: _VariantJob) -> tuple[float, np.ndarray, TimingReport, RepairReport | None]:
    """The closed-loop table of a variant, repaired, with its replay F1 (nan when not needed)."""
    cfg, start = job.cfg, job.window[0]
    table, timing = timed_commands(
        cfg,
        job.poses,
        job.sticks,
        start,
        job.window[1],
        job.waist_damping,
        label=job.label,
        position=job.position,
        progress=job.progress,
    )
    repair = None
    if cfg.repair:
        table, repair = repair_commands(cfg, table, job.targets, start, position=job.position, progress=job.progress)
    if repair is not None:
        f1 = repair.f1_after
    elif job.score:
        f1 = replay_f1(cfg, table, job.targets, start)
    else:
        f1 = float("nan")  # not needed: the one table is the closed-loop table
    return f1, table, timing, repair


def planner_workers() -> int:
    """Processes the closed-loop variants may use: the cores this process may run on, capped by
    ``ROBOT_DRUMMER_PLANNER_WORKERS``. Raises :class:`WorkersError` on a bad setting (the CLI checks
    it up front, so a cached table does not hide it until the next song that needs a set-up)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    limit = os.environ.get(WORKERS_ENV, "").strip()
    if not limit:
        return cores
    if not limit.isdigit() or int(limit) < 1:
        raise WorkersError(f"{WORKERS_ENV} must be a positive integer, got {limit!r}")
    return min(cores, int(limit))


def _run_variants(jobs: list[_VariantJob]) -> list[tuple[float, np.ndarray, TimingReport, RepairReport | None]]:
    """The variants' tables, in parallel processes where there are several and the machine has the cores.

    Each table is its own deterministic simulation, so the result is the same either way; forked
    workers start at once (a spawned one would import mjlab again, ≈ 8 s).
    """
    workers = min(len(jobs), planner_workers())
    if workers < 2 or "fork" not in mp.get_all_start_methods():
        return [_variant_table(j) for j in jobs]
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) as pool:
        return list(pool.map(_variant_table, jobs))


class Planner:
    """Joint-target table of a song for the rollout window ``[start_step, end_step]``."""

    def __init__(
        self,
        chain: ContactChain,
        cfg: PlannerCfg,
        start_step: int | None = None,
        end_step: int | None = None,
        progress: bool | None = None,
    ):
        self.task = cfg
        # Progress bars of the closed-loop set-up (drawn on a terminal only); None: as progress_bars says.
        self.progress = _PROGRESS.get() if progress is None else progress
        self.chain = chain
        self.poses = build_poses(cfg)
        heads = self.task.kit.heads()
        self._drum_pos = np.stack([heads[d][0] for d in heads])
        self._min_gap = min_gaps(self.poses)
        self._assignments: dict[int, Assignment] = {}
        # The table's stick assignment: the first of cfg.assignments (the open-loop table's), or the
        # one whose closed-loop table the planner kept (assignment_variant indexes cfg.assignments).
        self.assignment_variant = 0
        self.assignment: Assignment = self._assign(0)
        first = int(chain.steps[0]) if len(chain) else 0
        last = int(chain.steps[-1]) if len(chain) else 0
        self.start_step = first - self.task.lead_in_steps if start_step is None else start_step
        self.end_step = max(chain.num_steps, last + self.task.tail_steps + 1) if end_step is None else end_step
        if cfg.timing not in TIMINGS:
            raise ValueError(f"planner timing must be one of {TIMINGS}, got {cfg.timing!r}")
        self.timing: TimingReport | None = None
        self.repair: RepairReport | None = None  # the repair pass of the closed-loop table
        self.waist_damping: float | None = None  # the closed-loop table's waist feedback (PlannerCfg.waist_damping)
        self.simulated_f1: dict[str, float] = {}  # with timing "best": the F1 of each table's replay
        self.commands = self._commands()
        self.mode = "open-loop"
        if cfg.timing != "open-loop" and len(chain):
            timed, variant = self._closed_loop()
            if cfg.timing == "closed-loop" or self.simulated_f1["closed-loop"] > self.simulated_f1["open-loop"]:
                self.commands, self.mode = timed, "closed-loop"
                if variant != self.assignment_variant:
                    self.assignment_variant, self.assignment = variant, self._assign(variant)
        # Policy actions a = (q_cmd − q0)/β, once: rollouts look them up every step.
        self._actions = (self.commands - self.poses.rest) / self.task.action_scale
        self._states: tuple[np.ndarray, np.ndarray] | None = None

    def _assign(self, variant: int) -> Assignment:
        """The stick assignment of ``cfg.assignments[variant]`` (each Viterbi pass run once)."""
        if variant not in self._assignments:
            costs = self.task.assignments[variant] if self.task.assignments else AssignCosts()
            self._assignments[variant] = assign_sticks(
                self.chain, self._drum_pos, self._rest_tips(), costs, min_gap=self._min_gap
            )
        return self._assignments[variant]

    def reach_f1(self) -> float:
        """The best F1 two sticks can get on the chain with this planner's stroke times (``min_gaps``):
        what no stick assignment can beat (:func:`robot_drummer.planner.assign.reach_f1`)."""
        return reach_f1(self.chain, self._drum_pos, self._rest_tips(), self._min_gap)

    def _closed_loop(self) -> tuple[np.ndarray, int]:
        """The closed-loop table and the index of its assignment variant (and with timing "best"
        both tables' simulated F1), cached on disk.

        The pass costs about a fifth of the song's duration per variant (each distinct stick
        assignment × each waist feedback); its result depends only on the chain, the planner
        configuration and the code, all in the cache key.
        """
        cfg, chain = self.task, self.chain
        path = self._table_cache_path()
        if path.is_file():
            try:
                with np.load(path) as f:
                    timed, f1 = f["commands"], f["simulated_f1"]
                    self.timing = TimingReport(
                        int(f["predictions"]),
                        dict(zip(map(tuple, f["landed_at"].tolist()), f["landed"].tolist(), strict=True)),
                    )
                    self.waist_damping = float(f["waist_damping"])
                    variant = int(f["assignment_variant"])
                    if "repair" in f:
                        ex, tried, kept, before, after = f["repair"].tolist()
                        self.repair = RepairReport(int(ex), int(tried), int(kept), before, after)
                if timed.shape == self.commands.shape:
                    if cfg.timing == "best":
                        self.simulated_f1 = {"open-loop": float(f1[0]), "closed-loop": float(f1[1])}
                    return timed, variant
            except (OSError, KeyError, ValueError):  # a damaged cache file is computed again
                pass
        assignments = [(0, self.assignment)]
        for k in range(1, len(cfg.assignments)):
            a = self._assign(k)
            if all(a.strikes != b.strikes for _, b in assignments):  # the same strikes play the same
                assignments.append((k, a))
        dampings = cfg.waist_damping or (0.0,)
        variants = [(k, a, d) for k, a in assignments for d in dampings]
        jobs = [
            _VariantJob(
                cfg,
                self.poses,
                (a.for_stick(LEFT), a.for_stick(RIGHT)),
                (self.start_step, self.end_step),
                d,
                chain.targets,
                len(variants) > 1 or cfg.timing == "best",
                f" ({i + 1}/{len(variants)})" if len(variants) > 1 else "",
                i,
                self.progress,
            )
            for i, (k, a, d) in enumerate(variants)
        ]
        best = None
        for (k, _, damping), (f1, table, timing, repair) in zip(variants, _run_variants(jobs), strict=True):
            if best is None or f1 > best[0]:  # ties: the first (default assignment, no feedback)
                best = (f1, k, damping, table, timing, repair)
        assert best is not None
        f1, variant, self.waist_damping, timed, self.timing, self.repair = best
        if cfg.timing == "best":
            # The planner owns a model of the robot: it plays both tables in plain MuJoCo
            # and keeps the one that scores higher.
            self.simulated_f1 = {"open-loop": replay_f1(cfg, self.commands, chain.targets, self.start_step)}
            self.simulated_f1["closed-loop"] = f1
        landed = self.timing.landed
        save_cache_npz(
            path,
            {
                "commands": timed,
                "simulated_f1": np.array([self.simulated_f1.get(k, np.nan) for k in ("open-loop", "closed-loop")]),
                "predictions": np.array(self.timing.predictions),
                "landed_at": np.array(list(landed), dtype=np.int64).reshape(-1, 2),
                "landed": np.array(list(landed.values()), dtype=np.int64),
                **({} if self.repair is None else {"repair": np.array(dataclasses.astuple(self.repair))}),
                "waist_damping": np.array(self.waist_damping),
                "assignment_variant": np.array(variant),
            },
        )
        return timed, variant

    def _table_cache_path(self) -> Path:
        c = self.chain
        h = hashlib.sha256()
        for a in (c.steps, c.drums, c.velocities, c.sticks, c.onset_times):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(
            repr(
                (c.fps, c.num_steps, self.start_step, self.end_step)
                + (self.task.timing, self.task.repair, self.task.waist_damping, self.task.assignments)
            ).encode()
        )
        h.update(cache_path(self.task).name.encode())  # robot, kit, physics, planner and MuJoCo versions
        h.update(source_digest().encode())
        return cache_path(self.task).parent / f"table-{h.hexdigest()[:24]}.npz"

    def _rest_tips(self) -> np.ndarray:
        """Where the tips rest: 5 cm over each stick's home drum."""
        centres = self.task.kit.centres()
        return centres[list(HOME)] + np.array([0, 0, 0.05])

    def _commands(self) -> np.ndarray:
        """Open-loop commands (calibrated leads); each stick plans its arm and a wanted waist angle.

        The shared waist follows the stick whose next strike comes first (on a
        tie, the one striking the drum that needs more waist rotation).
        """
        p = self.poses
        n = self.end_step - self.start_step + 1
        cmd = np.tile(p.rest, (n, 1))
        w = ACTUATED_JOINTS.index(WAIST)
        waist_want = np.zeros((2, n))
        next_strike = np.full((2, n), 10**9)
        for s in (LEFT, RIGHT):
            idx = [ACTUATED_JOINTS.index(j) for j in arm_joints(s)]
            strikes = self.assignment.for_stick(s)
            if not strikes:
                continue
            prev_step = self.start_step - 100
            cursor = self.start_step
            for st in strikes:
                gap = st.step - prev_step
                h = lift_for_gap(gap)
                lead = int(p.lead[s, st.drum, h])
                down_from = min(max(st.step - lead, prev_step + 2, cursor), st.step)
                # Lift over this drum until the downstroke, then strike; release after the step.
                for t in range(cursor, down_from):
                    cmd[t - self.start_step, idx] = p.lift[s, st.drum, h, idx]
                    waist_want[s, t - self.start_step] = p.lift[s, st.drum, h, w]
                for t in range(down_from, st.step + 1):
                    if 0 <= t - self.start_step < n:
                        cmd[t - self.start_step, idx] = p.strike[s, st.drum, PRESS, idx]
                        waist_want[s, t - self.start_step] = p.strike[s, st.drum, PRESS, w]
                for t in range(cursor, st.step + 1):
                    if 0 <= t - self.start_step < n:
                        next_strike[s, t - self.start_step] = st.step
                cursor = st.step + 1
                prev_step = st.step
            last = strikes[-1]
            for t in range(cursor, self.end_step + 1):
                cmd[t - self.start_step, idx] = p.lift[s, last.drum, 2, idx]
                waist_want[s, t - self.start_step] = p.lift[s, last.drum, 2, w]
        lead_stick = np.where(
            next_strike[LEFT] == next_strike[RIGHT],
            np.argmax(np.abs(waist_want), axis=0),
            np.argmin(next_strike, axis=0),
        )
        cmd[:, w] = waist_want[lead_stick, np.arange(n)]
        return cmd

    def actions(self) -> np.ndarray:
        """``[S, 15]`` policy actions a = (q_cmd − q0)/β over the window."""
        return self._actions

    def action_at(self, steps: np.ndarray) -> np.ndarray:
        """Actions for song steps (clamped to the window), ``[B, 15]``."""
        a = self._actions
        i = np.clip(np.asarray(steps) - self.start_step, 0, len(a) - 1)
        return a[i]

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """``[S, 15]`` joint positions and velocities of the planner's performance over the window.

        Row i is the robot's state at the start of song step ``start_step + i`` when the
        table is played from the rest pose in plain MuJoCo (computed once, on first use):
        where planner state initialization starts an episode.
        """
        if self._states is None:
            _, qpos, qvel = replay(self.task, self.commands, self.chain.num_steps, self.start_step)
            self._states = (qpos, qvel)
        return self._states
