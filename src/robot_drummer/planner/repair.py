"""Repair pass: the planner replays its own table and fixes the strikes that went wrong.

The closed-loop timing decides each downstroke from a prediction that holds the
other arm's current command; the arms are lightly damped and share the waist, so
some strikes still land a step early or late, swing past a cymbal's rim, or bounce
into an extra onset. The planner owns a deterministic model of the robot, so it
replays the table in plain MuJoCo (the scene the env compiles) and, at each step
where the performance differs from the chain's targets, tries a few local edits of
the table on a copy of the state just before: one stick's arm commands (or the whole
robot's) moved a few control steps earlier or later over the stroke that led there.
An edit is kept when it plays the surrounding window with fewer wrong and missed
strikes than the table had; the replay then continues from the edited table.
Edits only re-time rows the table already has, so every command stays one the
closed-loop planner produced. The targets are never changed.

A candidate edit is simulated from its first changed row (the rows before it play as the
table does) and given up once it has as many errors as the best so far: it could not win.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from robot_drummer.planner.assign import LEFT, RIGHT
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.poses import arm_joints
from robot_drummer.planner.scene import Scene, Sim, replay_f1, table_f1
from robot_drummer.sim.robot import ACTUATED_JOINTS

STATE = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass
class RepairReport:
    """What the repair pass did: the wrong steps it looked at, edits tried, edits kept."""

    examined: int = 0
    tried: int = 0
    kept: int = 0
    f1_before: float = float("nan")  # paper-metric F1 of the table's replay before and after
    f1_after: float = float("nan")


def column_groups() -> list[np.ndarray]:
    """The column sets an edit re-times: each stick's arm, and the whole robot (arms and waist)."""
    arms = [np.array([ACTUATED_JOINTS.index(j) for j in arm_joints(s)]) for s in (LEFT, RIGHT)]
    return [*arms, np.arange(len(ACTUATED_JOINTS))]


def shifted(table: np.ndarray, cols: np.ndarray, lo: int, hi: int, end: int, k: int) -> np.ndarray:
    """Rows ``lo … end`` of ``table``, with rows ``lo … hi`` of ``cols`` taken from ``k`` rows
    earlier (k > 0: the stroke comes later)."""
    out = table[lo : end + 1].copy()
    src = np.clip(np.arange(lo, hi + 1) - k, 0, len(table) - 1)
    out[: hi + 1 - lo, cols] = table[src][:, cols]
    return out


class Repair:
    """One repair pass over a table: the replay, its saved states, and the edits tried on them."""

    def __init__(self, scene: Scene, params: PlannerParams, commands: np.ndarray, targets: np.ndarray, start: int):
        self.scene, self.params = scene, params
        self.table = commands.copy()
        n = len(self.table)
        self.want = np.zeros((n, targets.shape[1]), dtype=bool)
        self.scored = np.zeros(n, dtype=bool)
        rows = np.arange(n) + start
        self.inside = (rows >= 0) & (rows < len(targets))
        self.want[self.inside] = targets[rows[self.inside]] > 0
        self.scored[self.inside] = True
        self.states = np.zeros((n, mujoco.mj_stateSize(scene.model, STATE)))
        self.engaged = np.zeros((n, 2, targets.shape[1]), dtype=bool)
        self.played = np.zeros_like(self.want)
        self.sim = scene.start()
        self.scratch = scene.start()
        self.groups = column_groups()
        self.report = RepairReport()

    def save(self, i: int) -> None:
        mujoco.mj_getState(self.scene.model, self.sim.data, self.states[i], STATE)
        self.engaged[i] = self.sim.engaged

    def restore(self, sim: Sim, i: int) -> Sim:
        mujoco.mj_setState(self.scene.model, sim.data, self.states[i], STATE)
        sim.engaged = self.engaged[i].copy()
        return sim

    def errors(self, got: np.ndarray, lo: int) -> int:
        """Wrong plus missed strikes of rows ``lo …`` played as ``got``."""
        w, s = self.want[lo : lo + len(got)], self.scored[lo : lo + len(got), None]
        return int(((got != w) & s).sum())

    def play(self, sim: Sim, rows: np.ndarray, lo: int, stop_at: int | None = None) -> int:
        """Errors of table rows ``rows`` (row ``lo`` first) played from ``sim``; with ``stop_at``,
        given up (returning it) once that many are reached."""
        err = 0
        for r, cmd in enumerate(rows):
            hits, _ = sim.step(cmd)
            err += self.errors(np.any(hits, axis=0, keepdims=True), lo + r)
            if stop_at is not None and err >= stop_at:
                return err
        return err

    def candidate_errors(self, cand: np.ndarray, lo: int, i: int, best: int) -> int:
        """Errors of the window ``cand`` (rows ``lo …``), at least ``best`` once it cannot beat it."""
        same = np.all(cand == self.table[lo : lo + len(cand)], axis=1)
        first = int(np.argmin(same)) if not same.all() else len(cand)
        first = min(first, i - lo)  # states up to row i are saved for the current table
        err = self.errors(self.played[lo : lo + first], lo)
        if err >= best:
            return err
        sim = self.restore(self.scratch, lo + first)
        return err + self.play(sim, cand[first:], lo + first, stop_at=best - err)

    def examine(self, i: int) -> np.ndarray | None:
        """The best edit of the window round wrong row i (rows ``lo …``), or None to keep the table."""
        p, n = self.params, len(self.table)
        self.report.examined += 1
        lo, hi = max(0, i - p.repair_before), min(n - 1, i + p.repair_after)
        # The table's own window: rows lo … i are played already, the rest from the current state.
        best_err = self.errors(self.played[lo : i + 1], lo)
        best_err += self.play(self.sim.copy_into(self.scratch), self.table[i + 1 : hi + 1], i + 1)
        best = None
        for cols in self.groups:
            for k in p.repair_shifts:
                cand = shifted(self.table, cols, lo, min(hi, i + p.repair_release), hi, k)
                self.report.tried += 1
                e = self.candidate_errors(cand, lo, i, best_err)
                if e < best_err:
                    best, best_err = cand, e
                if best_err == 0:  # no edit can play the window better
                    return best
        return best

    def run(self, progress=None) -> np.ndarray:
        """The repaired table (``played`` then holds its performance). ``progress``: called with the
        rows newly reached (an edit replays from before the wrong step: the count never goes back)."""
        n = len(self.table)
        handled = -1  # wrong steps up to here were looked at already (an edit replays from before them)
        i = reached = 0
        while i < n:
            self.save(i)
            hits, _ = self.sim.step(self.table[i])
            self.played[i] = hits.any(axis=0)
            if i > handled and self.scored[i] and (self.played[i] != self.want[i]).any():
                handled = i
                best = self.examine(i)
                if best is not None:
                    self.report.kept += 1
                    lo = max(0, i - self.params.repair_before)
                    self.table[lo : lo + len(best)] = best
                    self.restore(self.sim, lo)
                    i = lo
                    continue
            i += 1
            if progress is not None and i > reached:
                progress(i - reached)
                reached = i
        return self.table


def repair_commands(
    scene: Scene,
    params: PlannerParams,
    commands: np.ndarray,
    targets: np.ndarray,
    start_step: int,
    f1_before: float | None = None,
    progress=None,
) -> tuple[np.ndarray, RepairReport]:
    """The table with its wrong strikes re-timed where a local edit plays them better.

    Args:
        commands: ``[S, 15]`` joint targets for song steps ``start_step …``.
        targets: ``[T, 6]`` the chain's target matrix (hits outside the song's steps are not scored).
        f1_before: the F1 of ``commands``' replay when known (the closed loop played them already).
    """
    rep = Repair(scene, params, commands, targets, start_step)
    table = rep.run(progress)
    report = rep.report
    report.f1_before = replay_f1(scene, commands, targets, start_step) if f1_before is None else f1_before
    rows = np.arange(len(table)) + start_step
    report.f1_after = table_f1(rep.played[rep.inside], targets[rows[rep.inside]])
    if report.f1_after < report.f1_before:  # edits that won their windows but lost the song: drop them
        return commands.copy(), dataclasses.replace(report, kept=0, f1_after=report.f1_before)
    return table, report
