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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from robot_drummer.planner.assign import LEFT, RIGHT
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.planner.poses import arm_joints
from robot_drummer.planner.timing import PlannerSim, copy_hits, played_f1, replay_f1
from robot_drummer.sim.hits import HitState, new_hit_state
from robot_drummer.sim.robot import ACTUATED_JOINTS

BEFORE = 12  # control steps before a wrong step that an edit may re-time (about one stroke and its travel)
# Control steps after it that score an edit: at least the next strike of each stick, or an edit
# that fixes this strike can spoil the next. Measured on the undamped closed-loop table (mean F1
# over 7 built-ins and the 4 files in ../shared/midi, 0.795 unrepaired): 12 steps took the GMD
# soul groove from 0.859 to 0.731; 30 steps 0.842; 50 steps 0.838.
AFTER = 30
AFTER_STRIKE = 2  # rows past the wrong step the re-timed stretch extends (the release)
SHIFTS = (-3, -2, -1, 1, 2, 3)  # control steps an edit moves a stretch by (negative: earlier)


@dataclass
class RepairReport:
    """What the repair pass did: the wrong steps it looked at, edits tried, edits kept."""

    examined: int = 0
    tried: int = 0
    kept: int = 0
    f1_before: float = float("nan")  # paper-metric F1 of the table's replay before and after
    f1_after: float = float("nan")


def _column_groups() -> list[np.ndarray]:
    """The column sets an edit re-times: each stick's arm, and the whole robot (arms and waist)."""
    arms = [np.array([ACTUATED_JOINTS.index(j) for j in arm_joints(s)]) for s in (LEFT, RIGHT)]
    return [*arms, np.arange(len(ACTUATED_JOINTS))]


def _shifted(table: np.ndarray, cols: np.ndarray, lo: int, hi: int, end: int, k: int) -> np.ndarray:
    """Rows ``lo … end`` of ``table``, with rows ``lo … hi`` of ``cols`` taken from ``k`` rows
    earlier (k > 0: the stroke comes later)."""
    out = table[lo : end + 1].copy()
    src = np.clip(np.arange(lo, hi + 1) - k, 0, len(table) - 1)
    out[: hi + 1 - lo, cols] = table[src][:, cols]
    return out


def repair_commands(
    cfg: PlannerCfg,
    commands: np.ndarray,
    targets: np.ndarray,
    start_step: int,
    position: int = 0,
    progress: bool = True,
) -> tuple[np.ndarray, RepairReport]:
    """The table with its wrong strikes re-timed where a local edit plays them better.

    Args:
        commands: ``[S, 15]`` joint targets for song steps ``start_step …``.
        targets: ``[T, 6]`` the chain's target matrix (hits outside the song's steps are not scored).
    """
    sim = PlannerSim(cfg)
    table = commands.copy()
    n = len(table)
    want = np.zeros((n, targets.shape[1]), dtype=bool)
    scored = np.zeros(n, dtype=bool)
    rows = np.arange(n) + start_step
    inside = (rows >= 0) & (rows < len(targets))
    want[inside] = targets[rows[inside]] > 0
    scored[inside] = True
    size = mujoco.mj_stateSize(sim.model, mujoco.mjtState.mjSTATE_INTEGRATION)
    states = np.zeros((n, size))
    hit_states: list[HitState | None] = [None] * n
    played = np.zeros_like(want)
    groups = _column_groups()
    report = RepairReport()

    def save(i: int, hits: HitState) -> None:
        mujoco.mj_getState(sim.model, sim.data, states[i], mujoco.mjtState.mjSTATE_INTEGRATION)
        hit_states[i] = copy_hits(hits)

    def restore(data: mujoco.MjData, i: int) -> HitState:
        mujoco.mj_setState(sim.model, data, states[i], mujoco.mjtState.mjSTATE_INTEGRATION)
        h = hit_states[i]
        assert h is not None
        return copy_hits(h)

    def errors(got: np.ndarray, lo: int) -> int:
        """Wrong plus missed strikes of rows ``lo …`` played as ``got``."""
        w, s = want[lo : lo + len(got)], scored[lo : lo + len(got), None]
        return int(((got != w) & s).sum())

    def play_window(rows: np.ndarray, lo: int) -> np.ndarray:
        """What the table rows ``rows`` (from row ``lo``) play, from the saved state at ``lo``."""
        h = restore(sim.scratch, lo)
        got = np.zeros((len(rows), want.shape[1]), dtype=bool)
        for r, cmd in enumerate(rows):
            h = sim.step(sim.scratch, cmd, h)
            got[r] = h.hits[0].any(axis=0)
        return got

    from tqdm import tqdm

    # Drawn on a terminal only (and with ``progress``); ``position``: its line when variants are repaired
    # side by side.
    bar = tqdm(
        total=n, desc="planner: repair", unit="step", disable=None if progress else True, leave=False, position=position
    )
    hits = new_hit_state(1, None)
    handled = -1  # wrong steps up to here were looked at already (an edit replays from before them)
    i = 0
    while i < n:
        save(i, hits)
        hits = sim.step(sim.data, table[i], hits)
        played[i] = hits.hits[0].any(axis=0)
        if i > handled and scored[i] and (played[i] != want[i]).any():
            handled = i
            report.examined += 1
            lo, hi = max(0, i - BEFORE), min(n - 1, i + AFTER)
            best, best_err = None, errors(play_window(table[lo : hi + 1], lo), lo)
            for cols in groups:
                for k in SHIFTS:
                    cand = _shifted(table, cols, lo, min(hi, i + AFTER_STRIKE), hi, k)
                    report.tried += 1
                    e = errors(play_window(cand, lo), lo)
                    if e < best_err:
                        best, best_err = cand, e
            if best is not None:
                report.kept += 1
                table[lo : hi + 1] = best
                hits = restore(sim.data, lo)
                i = lo
                continue
        i += 1
        bar.update(max(0, i - bar.n))  # an edit replays from before the step: the bar never goes back
    bar.close()
    report.f1_before = replay_f1(cfg, commands, targets, start_step)
    report.f1_after = played_f1(played[inside], targets[rows[inside]])
    if report.f1_after < report.f1_before:  # edits that won their windows but lost the song: drop them
        return commands.copy(), dataclasses.replace(report, kept=0, f1_after=report.f1_before)
    return table, report
