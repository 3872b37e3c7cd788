"""Closed-loop strike timing: the planner predicts its own strikes with the simulator.

The open-loop plan commands each downstroke a calibrated number of steps (the
*lead*) before its target step. On real songs that breaks down — strikes
follow one another before the stick settles, the shared waist moves under
the other arm, timing is humanized — so here the planner plays the song in
plain MuJoCo (the scene the env compiles, same actuators and substeps) and,
at every control step, for each stick whose next strike is near, predicts on
a copy of the current state when (to the physics substep) the tip would
strike if a downstroke to each of the strike depths were commanded *now*.
The downstroke starts as soon as a depth lands in the target step (the one
with the fewest other onsets, then nearest the MIDI onset); a stroke under
way is re-predicted every step and may change depth; travel near a head is
checked for early strikes (model-predictive: re-planned every step from the
simulated state). Travelling arms get extra velocity damping
(``PlannerParams.travel_damping``) so they stop over the next drum instead of
swinging past it. With ``PlannerParams.dynamics`` each prediction also says how
loud the strike would be (its peak force as a MIDI velocity,
:mod:`robot_drummer.functional.velocity`): the depth nearest the target
velocity is struck, a louder stroke a step later may be waited for, and the
lift a stick waits at depends on the velocity (docs/dynamics.md). The
commands of this closed-loop performance (repaired by
:mod:`robot_drummer.planner.repair`) are the planner's joint-target table,
replayed by either backend.

A strike is a hit onset as the env's hit sensor sees it (same contact
sensors, same onset state machine, so a stick still resting on a head must
leave it before it can strike again).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from robot_drummer.planner.assign import LEFT, RIGHT, Strike
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.poses import HOME, WAIST, Poses, arm_joints
from robot_drummer.planner.scene import Scene, Sim
from robot_drummer.sim.hits import force_to_velocity
from robot_drummer.sim.robot import ACTUATED_JOINTS

NEVER = 10**9  # "no next strike" (a step no song reaches)
W = ACTUATED_JOINTS.index(WAIST)
ARMS = tuple(np.array([ACTUATED_JOINTS.index(j) for j in arm_joints(s)]) for s in (LEFT, RIGHT))
TOP = 2  # index of the top lift (PlannerParams.lifts): where a stick waits after its last strike


def waist_leader(soon: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Which stick the shared waist follows: the one whose next strike comes first (``soon [2, …]``,
    control steps); on a tie the one whose pose wants the larger turn (``want [2, …]``, rad).
    The one rule of both the open-loop table and the closed loop."""
    return np.where(soon[LEFT] == soon[RIGHT], np.argmax(np.abs(want), axis=0), np.argmin(soon, axis=0))


@dataclass
class TimingReport:
    """What the closed-loop pass did: predictions run, and where its own strikes landed."""

    predictions: int
    landed: dict[tuple[int, int], int]  # (stick, strike index) → control step of the onset (absent: no onset)


def near_edge(landed: float, decimation: int, margin: int) -> bool:
    """Whether a landing (control steps, to the physics substep) is within ``margin`` substeps of its step's edges."""
    sub = int(round((landed - int(landed)) * decimation))
    return min(sub, decimation - 1 - sub) < margin


def min_gaps(poses: Poses, params: PlannerParams) -> np.ndarray:
    """``[2, 7, 6]`` control steps stick s needs between a strike on drum a (6: rest) and one on b.

    The closed loop's own travel: from a's strike pose through the via points to b's lowest
    lift at ``travel_rate`` per step (each via point at least one step), then the stroke. (The closed
    loop commands the middle lift at least — ``lift_for_gap`` — so this errs fast, as it did before.)
    """
    out = np.zeros((2, 7, 6), dtype=int)
    for s in (LEFT, RIGHT):
        idx = ARMS[s]
        for a in range(7):
            for b in range(6):
                path = [poses.rest if a == 6 else poses.strike[s, a, params.press]]
                if a < 6:
                    path += list(poses.via[s, a, b, : poses.via_count[s, a, b]])
                path.append(poses.lift[s, b, 0])
                travel = sum(
                    max(1, int(np.ceil(np.abs(q1[idx] - q0[idx]).max() / params.travel_rate)))
                    for q0, q1 in zip(path, path[1:], strict=False)
                )
                out[s, a, b] = travel + params.stroke_steps
    return out


@dataclass
class Stick:
    """One stick's progress through its strikes in the closed loop."""

    index: int  # LEFT / RIGHT
    strikes: Sequence[Strike]
    prev: int  # step of the previous strike
    via_since: int  # step the current via point was first commanded
    nxt: int = 0  # index of the next strike
    down: bool = False  # downstroke commanded for the next strike
    depth: int = 0  # index into PlannerParams.presses of the downstroke
    at: int = 0  # drum last struck (or rested over)
    via: int = 0  # via points towards the next drum passed so far
    quiet_until: int = -NEVER  # until this step a downstroke towards the next strike is predicted early

    @property
    def done(self) -> bool:
        return self.nxt >= len(self.strikes)

    @property
    def next(self) -> Strike:
        return self.strikes[self.nxt]

    @property
    def soon(self) -> int:
        return NEVER if self.done else self.next.step

    def advance(self, t: int) -> None:
        """Strikes whose step has passed: lift towards the next one."""
        while not self.done and self.next.step < t:
            self.prev, self.at = self.next.step, self.next.drum
            self.nxt += 1
            self.down = False
            self.via, self.via_since = 0, t
            self.quiet_until = -NEVER


@dataclass
class ClosedLoop:
    """The closed-loop performance of one stick assignment with one waist feedback."""

    scene: Scene
    poses: Poses
    params: PlannerParams
    strikes: tuple[Sequence[Strike], Sequence[Strike]]
    start_step: int
    end_step: int
    waist_damping: float = 0.0
    report: TimingReport = field(default_factory=lambda: TimingReport(0, {}))

    def __post_init__(self) -> None:
        p = self.params
        self.sticks = [
            Stick(s, self.strikes[s], self.start_step - 100, self.start_step, depth=p.press, at=HOME[s])
            for s in (LEFT, RIGHT)
        ]
        self.sim = self.scene.start()
        self.scratch = self.scene.start()
        # Per (left down, right down): which joints travel (the arms not striking), and each joint's
        # velocity feedback gain (travel_damping on those, waist_damping on the waist).
        n = len(self.poses.rest)
        self.travelling: dict[tuple[bool, bool], np.ndarray] = {}
        self.gain: dict[tuple[bool, bool], np.ndarray] = {}
        for key in ((False, False), (False, True), (True, False), (True, True)):
            mask = np.zeros(n, dtype=bool)
            for s in (LEFT, RIGHT):
                mask[ARMS[s]] |= not key[s]
            self.travelling[key] = mask
            self.gain[key] = np.where(mask, p.travel_damping, 0.0)
            self.gain[key][W] = self.waist_damping

    # --- poses and commands ------------------------------------------------------------------------

    def vias_left(self, st: Stick) -> int:
        if st.done:
            return 0
        return int(self.poses.via_count[st.index, st.at, st.next.drum]) - st.via

    def pose(self, st: Stick, down: bool, depth: int) -> np.ndarray:
        """Stick st's wanted 15-joint pose (its arm's columns and its wish for the waist)."""
        ps, s = self.poses, st.index
        if st.done:
            return ps.lift[s, st.strikes[-1].drum, TOP] if st.strikes else ps.rest
        nx = st.next
        if down:
            return ps.strike[s, nx.drum, depth]
        if self.vias_left(st) > 0:
            return ps.via[s, st.at, nx.drum, st.via]
        return ps.lift[s, nx.drum, self.params.lift_for_gap(nx.step - st.prev, nx.velocity)]

    def compose(self, down: Sequence[bool], depth: Sequence[int]) -> np.ndarray:
        """Both arms' poses, and the waist of the stick :func:`waist_leader` picks."""
        cmd = self.poses.rest.copy()
        want = np.zeros(2)
        for st in self.sticks:
            p = self.pose(st, down[st.index], depth[st.index])
            cmd[ARMS[st.index]] = p[ARMS[st.index]]
            want[st.index] = p[W]
        cmd[W] = want[int(waist_leader(np.array([st.soon for st in self.sticks]), want))]
        return cmd

    def limit(self, last: np.ndarray, cmd: np.ndarray, down: Sequence[bool]) -> np.ndarray:
        """Travel (lifts, via points) moves at a bounded joint speed: a step change of the PD
        target swings the lightly damped arms past the pose, through other heads."""
        r = self.params.travel_rate
        return np.where(self.travelling[down[0], down[1]], last + np.minimum(np.maximum(cmd - last, -r), r), cmd)

    def damped(self, sim: Sim, cmd: np.ndarray, down: Sequence[bool]) -> np.ndarray:
        """``cmd`` with the travelling arms' velocity feedback (travel_damping) and the waist's."""
        return cmd - self.gain[down[0], down[1]] * sim.qvel[self.scene.dadr]

    def release(self, st: Stick) -> np.ndarray:
        """Stick st's arm target after its next strike: towards the strike after it."""
        ps, s, nx = self.poses, st.index, st.next
        if st.nxt + 1 >= len(st.strikes):
            return ps.lift[s, nx.drum, TOP]
        after = st.strikes[st.nxt + 1]
        if ps.via_count[s, nx.drum, after.drum] > 0:
            return ps.via[s, nx.drum, after.drum, 0]
        return ps.lift[s, after.drum, self.params.lift_for_gap(after.step - nx.step, after.velocity)]

    def update_via(self, st: Stick, t: int) -> None:
        """Pass st's current via point once its simulated tip gets there (or it took too long)."""
        if self.vias_left(st) <= 0:
            return
        want = self.poses.via_tip[st.index, st.at, st.next.drum, st.via]
        tip = self.sim.data.site_xpos[self.scene.tips[st.index]]
        if np.linalg.norm(tip - want) <= self.params.via_tolerance or t - st.via_since >= self.params.via_steps:
            st.via += 1
            st.via_since = t

    # --- predictions -------------------------------------------------------------------------------

    def predict(self, t: int, st: Stick, depth: int, last: np.ndarray | None, exact_only: bool = False,
                late: bool = True):  # fmt: skip
        """St's downstroke to ``presses[depth]`` started at step t: ``(landed, extra, velocity)`` — when
        it strikes its next drum (control steps, substep resolution), how many other onsets of that
        stick come with it (other heads on the way, bounces in the ``bounce_steps`` after) and the
        strike's MIDI velocity (:mod:`robot_drummer.functional.velocity`); None if it does not strike
        the drum within ``late_margin``; an early landing returns at once, ``extra`` -1 (the caller
        only needs to know it is early, and how loud). ``exact_only``: the caller only needs landings
        in the target step, so a stroke is given up (None) as soon as it cannot land there; ``late``
        False: the same for late landings only (an early one is still returned)."""
        p, s, nx = self.params, st.index, st.next
        self.report.predictions += 1
        sim = self.sim.copy_into(self.scratch)
        down = [x.down for x in self.sticks]
        depths = [x.depth for x in self.sticks]
        down[s], depths[s] = True, depth
        raw = self.compose(down, depths)
        cmd = raw if last is None else self.limit(last, raw, down)
        landed, extra, end = None, 0, 0
        for k in range(nx.step - t + p.late_margin + 1 + p.bounce_steps):
            hits, onset = sim.step(self.damped(sim, cmd, down))
            mine = hits[s]
            if landed is None and mine[nx.drum]:
                loud = float(force_to_velocity(float(sim.peak[s, nx.drum]), nx.drum))
                if t + k < nx.step and not exact_only:  # early: choose only needs to know that
                    return (t + k + float(onset[s, nx.drum]) / self.scene.cfg.decimation, -1, loud)
                if exact_only and t + k != nx.step:
                    return None
                landed = t + k + float(onset[s, nx.drum]) / self.scene.cfg.decimation
                extra += int(mine.sum()) - 1
                end = t + k + p.bounce_steps
                raw = raw.copy()
                raw[ARMS[s]] = self.release(st)[ARMS[s]]
                down[s] = False
            else:
                extra += int(mine.sum())
                if (exact_only or not late) and landed is None and t + k >= nx.step:
                    return None
            if landed is not None and t + k >= end:
                break
            cmd = self.limit(cmd, raw, down)
        return None if landed is None else (landed, extra, loud)

    def predict_depths(self, t: int, st: Stick, last: np.ndarray | None, exact_only: bool) -> dict | None:
        """``{depth: prediction}`` of st's downstroke started now (see :meth:`predict`), or None where
        :meth:`choose` would wait anyway: a stroke is certainly early, or cannot strike yet.

        With ``PlannerParams.fast`` (else every depth is predicted, the exact set-up): shallowest (slowest)
        depth first: when one lands before the target step and none has landed in
        it, the deeper, faster strokes land earlier still and the stick waits (far from a strike this
        costs one or two predictions, not five). A stick still engaged on its next drum (just after a
        strike on it) cannot strike it again by pressing down, so beyond its calibrated lead it waits
        unpredicted. Once
        one depth lands in the target step, the others only matter if they land in it too, and are
        given up as soon as they cannot (an early landing is not followed through its bounces).
        """
        p, nx = self.params, st.next
        if p.fast and nx.step - t > self.lead(st) and self.sim.engaged[st.index, nx.drum]:
            return None
        landed: dict[int, tuple[float, int, float] | None] = {}
        for d in sorted(range(len(p.presses)), key=p.presses.__getitem__):
            settled = any(v is not None and int(v[0]) == nx.step for v in landed.values())
            # Settled, a late landing cannot be chosen (with dynamics an early one still can be waited on).
            v = self.predict(t, st, d, last, exact_only=exact_only or (settled and not p.dynamics), late=not settled)
            if p.fast and v is not None and int(v[0]) < nx.step and not settled:
                # A stroke started a step later lands about a step later: the next predictions are
                # worth making only once one could land in the target step (``wait_margin`` early).
                st.quiet_until = int(np.floor(nx.step - (v[0] - t))) - p.wait_margin
                return None
            landed[d] = v
        return landed

    def lead(self, st: Stick) -> int:
        """The calibrated open-loop lead of st's next strike (control steps)."""
        nx = st.next
        return int(self.poses.lead[st.index, nx.drum, self.params.lift_for_gap(nx.step - st.prev, nx.velocity)])

    def choose(self, t: int, st: Stick, last: np.ndarray | None, exact_only: bool = False) -> int | None:
        """The depth to start st's downstroke with now, or None to wait a step.

        Of the depths predicted to strike in the target step, the one with the fewest other
        onsets, then one at least ``edge_margin`` substeps inside the step, then (``dynamics``) the
        nearest the target velocity, then nearest the MIDI onset; with ``dynamics`` it waits a step
        instead where a depth landing within the step before is ``velocity_wait`` nearer the target
        velocity (a faster, louder stroke started a step later). If every predicted strike is late,
        the earliest; if all are early, wait. Without any
        predicted strike on the target (from here the stroke would miss it or meet another drum
        first), fall back on the calibrated open-loop lead.
        The depths are predicted by :meth:`predict_depths`.
        """
        p, nx = self.params, st.next
        landed = self.predict_depths(t, st, last, exact_only)
        if landed is None:
            return None
        hit = {d: v for d, v in sorted(landed.items()) if v is not None}
        onset = nx.onset * self.scene.cfg.fps if np.isfinite(nx.onset) else float(nx.step)
        exact = {d: v for d, v in hit.items() if int(v[0]) == nx.step}

        def miss(d: int) -> float:  # MIDI units off the target velocity (0 without dynamics)
            return abs(hit[d][2] - nx.velocity) if p.dynamics else 0.0

        n = self.scene.cfg.decimation
        if exact:
            best = min(
                exact,
                key=lambda d: (
                    exact[d][1],
                    near_edge(exact[d][0], n, p.edge_margin),
                    miss(d) // p.velocity_bin,  # within a bin, timing decides
                    abs(exact[d][0] - onset),
                    abs(d - p.press),
                ),
            )
            # A step later a stroke lands about a step later, at the same phase of its step.
            edge = near_edge(exact[best][0], n, p.edge_margin)
            louder_later = [
                d
                for d, v in hit.items()
                if int(v[0]) == nx.step - 1
                and miss(d) + p.velocity_wait <= miss(best)
                and near_edge(v[0], n, p.edge_margin) <= edge
            ]
            if p.dynamics and not exact_only and louder_later and t + 1 < nx.step:
                return None
            return best
        if exact_only:
            return None
        if hit and all(int(v[0]) > nx.step for v in hit.values()):
            return min(hit, key=lambda d: (hit[d][0], hit[d][1]))
        if hit:
            return None
        return p.press if nx.step - t <= self.lead(st) else None

    # --- the travel guard --------------------------------------------------------------------------

    def near_head(self, st: Stick) -> bool:
        """Whether st's tip is within guard_dist of a head (only then can travel strike one)."""
        sc = self.scene
        v = self.sim.data.site_xpos[sc.tips[st.index]] - sc.head_centres
        lateral = np.maximum(np.linalg.norm(v[:, :2], axis=1) - sc.head_radii, 0.0)
        return bool((np.hypot(lateral, v[:, 2]) < self.params.guard_dist).any())

    def strikes_early(self, t: int, st: Stick, last: np.ndarray, raw: np.ndarray) -> bool:
        """Whether travelling towards ``raw`` makes st strike anything before its next strike step."""
        self.report.predictions += 1
        sim = self.sim.copy_into(self.scratch)
        down = [x.down for x in self.sticks]
        cmd = self.limit(last, raw, down)
        for _ in range(min(st.next.step - t, self.params.guard_steps)):
            hits, _ = sim.step(self.damped(sim, cmd, down))
            if hits[st.index].any():
                return True
            cmd = self.limit(cmd, raw, down)
        return False

    def guard_travel(self, t: int, st: Stick, last: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """Travel that would strike a head early (a lightly damped arm overshooting its lift or
        coming down from a cymbal) holds the arm's last command instead: on an older planner, better than
        aiming at the highest lift or trying that lift first
        (BENCHMARKS.md, "Defaults chosen by superseded measurements")."""
        arm = ARMS[st.index]
        if np.array_equal(cmd[arm], last[arm]):  # the arm holds its command already: nothing to guard
            return cmd
        if not self.strikes_early(t, st, last, cmd):
            return cmd
        trial = cmd.copy()
        trial[arm] = last[arm]
        return trial if not self.strikes_early(t, st, last, trial) else cmd

    # --- one control step, and the whole song --------------------------------------------------------

    def decide(self, t: int, st: Stick, last: np.ndarray | None) -> None:
        """Start, re-plan or keep waiting with st's next downstroke at step t."""
        if st.done:
            return
        nx = st.next
        if st.down:
            # Re-plan a stroke under way from the simulated state (the other arm moved since it
            # started): keep its depth while it is still predicted to land in the target step.
            if t < nx.step and last is not None:
                now = self.predict(t, st, st.depth, last, exact_only=True)
                if now is None:
                    alt = self.choose(t, st, last, exact_only=True)
                    if alt is not None:
                        st.depth = alt
            return
        self.update_via(st, t)
        # Until the via points are passed a downstroke would meet another head on its way.
        near = nx.step - t <= self.params.horizon and t > st.quiet_until
        if near and (self.vias_left(st) <= 0 or nx.step <= t):
            d = self.choose(t, st, last)
            if d is not None:
                st.down, st.depth = True, d

    def command(self, t: int, last: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Decide step t from the simulated state: ``(nominal command, commanded row)`` (the row is the
        nominal command with the velocity feedback of the state; nothing is simulated)."""
        for st in self.sticks:
            st.advance(t)
        for st in self.sticks:
            self.decide(t, st, last)
        down = [st.down for st in self.sticks]
        cmd = self.compose(down, [st.depth for st in self.sticks])
        if last is not None:
            for st in self.sticks:
                if not st.down and not st.done and self.near_head(st):
                    cmd = self.guard_travel(t, st, last, cmd)
        nominal = cmd if last is None else self.limit(last, cmd, down)
        return nominal, self.damped(self.sim, nominal, down)

    def control_step(self, t: int, last: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Decide, command and simulate step t: ``(nominal command, commanded row, onsets [2, 6])``."""
        nominal, row = self.command(t, last)
        hits, _ = self.sim.step(row)
        for st in self.sticks:
            if not st.done and hits[st.index, st.next.drum]:
                self.report.landed.setdefault((st.index, st.nxt), t)
        return nominal, row, hits

    def run(self, progress=None) -> tuple[np.ndarray, np.ndarray]:
        """``([S, 15] commanded joint targets, [S, 6] onsets of the performance)`` for steps
        ``start_step … end_step``. ``progress``: called with 1 after each step (a progress bar)."""
        n = self.end_step - self.start_step + 1
        table = np.tile(self.poses.rest, (n, 1))
        played = np.zeros((n, 6), dtype=bool)
        last = None
        for i, t in enumerate(range(self.start_step, self.end_step + 1)):
            last, table[i], hits = self.control_step(t, last)
            played[i] = hits.any(axis=0)
            if progress is not None:
                progress(1)
        return table, played
