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
simulated state). Travelling arms get extra velocity damping (``TRAVEL_DAMPING``)
so they stop over the next drum instead of swinging past it. The commands of this
closed-loop performance (repaired by :mod:`robot_drummer.planner.repair`) are the
planner's joint-target table, replayed by either backend.

A strike is a hit onset as the env's hit sensor sees it (same contact
sensors, same onset state machine, so a stick still resting on a head must
leave it before it can strike again).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot_drummer.music.kit import NUM_DRUMS
from robot_drummer.planner.assign import LEFT, RIGHT, Strike
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.planner.poses import HOME, PRESS, PRESSES, WAIST, Poses, arm_joints, lift_for_gap
from robot_drummer.sim.hits import HitState, hit_control_step, hit_sensor_addresses, new_hit_state, read_contacts
from robot_drummer.sim.names import ROBOT, TIP_SITES, scoped
from robot_drummer.sim.robot import ACTUATED_JOINTS, rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene

HORIZON = 12  # control steps ahead of a strike at which predictions start
LATE_MARGIN = 3  # steps past the target a prediction keeps looking for the strike
# Via points are passed once the tip is VIA_TOLERANCE close, or given up after VIA_STEPS. Measured
# (mean planner F1 over the 9 built-ins and the 4 files in ../shared/midi): 0.02 m / 8 steps 0.653,
# 0.04 / 4 0.668, 0.04 / 6 0.646.
VIA_TOLERANCE = 0.04  # m
TRAVEL_RATE = 0.2  # rad per control step (measured best of 0.1, 0.2, 0.35 on the real files)
VIA_STEPS = 4  # control steps; then the next pose takes over
AFTER = 2  # control steps after a predicted strike watched for bounces
GUARD_DIST = 0.10  # m from a head within which travel is checked for early strikes
GUARD_STEPS = 4  # control steps that check looks ahead
# Travel commands subtract TRAVEL_DAMPING × the arm's joint velocity (measured at the start of
# the control step): damping on top of the PD's, so an arm arriving over a cymbal stops there
# instead of swinging past its rim. Measured (mean closed-loop F1 over 7 built-ins and the 4
# files in ../shared/midi, before the repair pass): 0 s 0.795, 0.005 s 0.802, 0.01 s 0.810,
# 0.015 s 0.798, 0.03 s 0.699 (the 20-ms hold of the command delays the feedback).
TRAVEL_DAMPING = 0.01  # s


@dataclass
class TimingReport:
    """What the closed-loop pass did: predictions run, and where its own strikes landed."""

    predictions: int
    landed: dict[tuple[int, int], int]  # (stick, strike index) → control step of the onset (absent: no onset)


class PlannerSim:
    """One plain-MuJoCo drummer scene with the env's actuators and the hit sensor's contact data."""

    def __init__(self, cfg: PlannerCfg):
        self.cfg = cfg
        self.model = compile_scene(cfg.drummer, cfg.kit, cfg.physics_dt, cfg.force_threshold, cfg.decimation)
        self.qadr, self.dadr, self.act = actuated_joint_indices(self.model)
        self.found, self.force = hit_sensor_addresses(self.model)
        self.tips = [self.model.site(scoped(ROBOT, TIP_SITES[s])).id for s in (LEFT, RIGHT)]
        self.data = mujoco.MjData(self.model)
        self.scratch = mujoco.MjData(self.model)
        rest = rest_pose(cfg.drummer)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qadr] = [rest[j] for j in ACTUATED_JOINTS]
        mujoco.mj_forward(self.model, self.data)
        self._sd = np.zeros((cfg.decimation, self.model.nsensordata))

    def step(self, data: mujoco.MjData, cmd: np.ndarray, hits: HitState) -> HitState:
        """One control step (``decimation`` physics steps) holding ``cmd``; returns the hit state after it."""
        data.ctrl[self.act] = cmd
        for k in range(self.cfg.decimation):
            mujoco.mj_step(self.model, data)
            self._sd[k] = data.sensordata
        touching, force = read_contacts(self._sd[:, None], self.found, self.force)  # [K, 1, 2, 6]
        return hit_control_step(hits, touching, force, self.cfg.force_threshold, self.cfg.decimation)


STROKE_STEPS = 3  # control steps of a downstroke and its release, on top of the travel


def min_gaps(poses: Poses) -> np.ndarray:
    """``[2, 7, 6]`` control steps stick s needs between a strike on drum a (6: rest) and one on b.

    The closed loop's own travel: from a's strike pose through the via points to b's lowest
    lift at TRAVEL_RATE per step (each via point at least one step), then the stroke. (The closed
    loop commands the middle lift at least — ``lift_for_gap`` — so this errs fast, as it did before.)
    """
    out = np.zeros((2, 7, 6), dtype=int)
    for s in (LEFT, RIGHT):
        idx = np.array([ACTUATED_JOINTS.index(j) for j in arm_joints(s)])
        for a in range(7):
            for b in range(6):
                path = [poses.rest if a == 6 else poses.strike[s, a, PRESS]]
                if a < 6:
                    path += list(poses.via[s, a, b, : poses.via_count[s, a, b]])
                path.append(poses.lift[s, b, 0])
                travel = sum(
                    max(1, int(np.ceil(np.abs(q1[idx] - q0[idx]).max() / TRAVEL_RATE)))
                    for q0, q1 in zip(path, path[1:], strict=False)
                )
                out[s, a, b] = travel + STROKE_STEPS
    return out


def copy_hits(h: HitState) -> HitState:
    """An independent copy of a hit state (predictions run on copies)."""
    return HitState(h.engaged.copy(), h.hits.copy(), h.peak.copy(), h.onset.copy(), h.substep)


def timed_commands(
    cfg: PlannerCfg,
    poses: Poses,
    strikes: tuple[list[Strike], list[Strike]],
    start_step: int,
    end_step: int,
    waist_damping: float = 0.0,
    label: str = "",
    position: int = 0,
    progress: bool = True,
) -> tuple[np.ndarray, TimingReport]:
    """``[S, 15]`` commanded joint targets for song steps ``start_step … end_step`` by closed-loop timing.

    ``waist_damping`` (s): the waist command subtracts that × the waist's velocity at every step
    (velocity feedback against the arms' strikes swinging the shared waist). ``label``: shown on
    the progress bar (drawn on a terminal only: the pass takes minutes on a long song), ``position``
    its line (variants computed side by side); ``progress=False``: no bar.
    """
    from tqdm import tqdm

    sim = PlannerSim(cfg)
    n = end_step - start_step + 1
    table = np.tile(poses.rest, (n, 1))
    nominal = table.copy()
    w = ACTUATED_JOINTS.index(WAIST)
    arm = [np.array([ACTUATED_JOINTS.index(j) for j in arm_joints(s)]) for s in (LEFT, RIGHT)]
    dadr = sim.dadr

    def damped(data: mujoco.MjData, cmd: np.ndarray, is_down: list[bool]) -> np.ndarray:
        """``cmd`` with the travelling arms' velocity feedback (TRAVEL_DAMPING) in the state ``data``."""
        out = cmd.copy()
        v = data.qvel[dadr]
        for s in (LEFT, RIGHT):
            if not is_down[s]:
                out[arm[s]] -= TRAVEL_DAMPING * v[arm[s]]
        out[w] -= waist_damping * v[w]
        return out

    nxt = [0, 0]  # index of each stick's next strike
    prev = [start_step - 100, start_step - 100]  # step of each stick's previous strike
    down = [False, False]  # downstroke commanded for the next strike
    depth = [PRESS, PRESS]  # index into PRESSES of each stick's downstroke
    at = list(HOME)  # drum each stick last struck (or rests over)
    via = [0, 0]  # via points towards the next drum passed so far
    via_since = [start_step, start_step]  # step the current via point was first commanded

    def vias_left(s: int) -> int:
        if nxt[s] >= len(strikes[s]):
            return 0
        return int(poses.via_count[s, at[s], strikes[s][nxt[s]].drum]) - via[s]

    hits = new_hit_state(1, None)
    report = TimingReport(0, {})

    def pose(s: int, is_down: bool, p: int) -> np.ndarray:
        if nxt[s] >= len(strikes[s]):
            last = strikes[s][-1].drum if strikes[s] else None
            return poses.lift[s, last, 2] if last is not None else poses.rest
        st = strikes[s][nxt[s]]
        if is_down:
            return poses.strike[s, st.drum, p]
        if vias_left(s) > 0:
            return poses.via[s, at[s], st.drum, via[s]]
        return poses.lift[s, st.drum, lift_for_gap(st.step - prev[s])]

    def update_via(s: int, t: int) -> None:
        """Pass stick s's current via point once its simulated tip gets there (or it took too long)."""
        if vias_left(s) <= 0:
            return
        want = poses.via_tip[s, at[s], strikes[s][nxt[s]].drum, via[s]]
        tip = sim.data.site_xpos[sim.tips[s]]
        if np.linalg.norm(tip - want) <= VIA_TOLERANCE or t - via_since[s] >= VIA_STEPS:
            via[s] += 1
            via_since[s] = t

    def compose(is_down: list[bool], depths: list[int]) -> np.ndarray:
        cmd = poses.rest.copy()
        want = []
        for s in (LEFT, RIGHT):
            p = pose(s, is_down[s], depths[s])
            cmd[arm[s]] = p[arm[s]]
            want.append(p[w])
        # The shared waist follows the stick whose next strike comes first (tie: the larger turn).
        soon = [strikes[s][nxt[s]].step if nxt[s] < len(strikes[s]) else 10**9 for s in (LEFT, RIGHT)]
        lead = int(np.argmax(np.abs(want))) if soon[LEFT] == soon[RIGHT] else int(np.argmin(soon))
        cmd[w] = want[lead]
        return cmd

    def limit(last: np.ndarray, cmd: np.ndarray, is_down: list[bool]) -> np.ndarray:
        """Travel (lifts, via points) moves at a bounded joint speed: a step change of the PD
        target swings the lightly damped arms past the pose, through other heads."""
        out = cmd.copy()
        for s in (LEFT, RIGHT):
            if not is_down[s]:
                out[arm[s]] = last[arm[s]] + np.clip(cmd[arm[s]] - last[arm[s]], -TRAVEL_RATE, TRAVEL_RATE)
        return out

    def release(s: int) -> np.ndarray:
        """Stick s's arm target after its next strike: towards the strike after it."""
        st = strikes[s][nxt[s]]
        if nxt[s] + 1 >= len(strikes[s]):
            return poses.lift[s, st.drum, 2]
        after = strikes[s][nxt[s] + 1]
        if poses.via_count[s, st.drum, after.drum] > 0:
            return poses.via[s, st.drum, after.drum, 0]
        return poses.lift[s, after.drum, lift_for_gap(after.step - st.step)]

    def predict(t: int, s: int, p: int, last: np.ndarray | None) -> tuple[float, int] | None:
        """Stick s's downstroke to depth PRESSES[p] started at step t: when it strikes its next
        drum (control steps, substep resolution) and how many other onsets of that stick come with
        it (other heads on the way, bounces in the AFTER steps that follow); None if it does not
        strike the drum within the margin."""
        st = strikes[s][nxt[s]]
        report.predictions += 1
        mujoco.mj_copyData(sim.scratch, sim.model, sim.data)
        h = copy_hits(hits)
        trial, depths = list(down), list(depth)
        trial[s], depths[s] = True, p
        raw = compose(trial, depths)
        cmd = raw if last is None else limit(last, raw, trial)
        landed, extra, end = None, 0, 0
        for k in range(st.step - t + LATE_MARGIN + 1 + AFTER):
            h = sim.step(sim.scratch, damped(sim.scratch, cmd, trial), h)
            onsets = h.hits[0, s]
            if landed is None and onsets[st.drum]:
                landed = t + k + float(h.onset[0, s, st.drum]) / cfg.decimation
                extra += int(onsets.sum()) - 1
                end = t + k + AFTER
                raw = raw.copy()
                raw[arm[s]] = release(s)[arm[s]]
                trial[s] = False
            else:
                extra += int(onsets.sum())
            if landed is not None and t + k >= end:
                break
            cmd = limit(cmd, raw, trial)
        return None if landed is None else (landed, extra)

    centres = np.stack([c for c, _, _ in cfg.kit.heads().values()])
    radii = np.array([r for _, r, _ in cfg.kit.heads().values()])

    def near_head(s: int) -> bool:
        """Whether stick s's tip is within GUARD_DIST of a head (only then can travel strike one)."""
        v = sim.data.site_xpos[sim.tips[s]] - centres
        lateral = np.maximum(np.linalg.norm(v[:, :2], axis=1) - radii, 0.0)
        return bool((np.hypot(lateral, v[:, 2]) < GUARD_DIST).any())

    def strikes_early(t: int, s: int, last: np.ndarray, raw: np.ndarray) -> bool:
        """Whether travelling towards ``raw`` makes stick s strike anything before its next strike step."""
        st = strikes[s][nxt[s]]
        report.predictions += 1
        mujoco.mj_copyData(sim.scratch, sim.model, sim.data)
        h = copy_hits(hits)
        cmd = limit(last, raw, down)
        for _ in range(min(st.step - t, GUARD_STEPS)):
            h = sim.step(sim.scratch, damped(sim.scratch, cmd, down), h)
            if h.hits[0, s].any():
                return True
            cmd = limit(cmd, raw, down)
        return False

    def guard_travel(t: int, s: int, last: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """Travel that would strike a head early (a lightly damped arm overshooting its lift or
        coming down from a cymbal) holds the arm's last command instead. Measured (mean planner F1
        over 13 songs): hold 0.831, the highest lift over the next drum 0.807, that lift else hold 0.818."""
        if not strikes_early(t, s, last, cmd):
            return cmd
        trial = cmd.copy()
        trial[arm[s]] = last[arm[s]]
        return trial if not strikes_early(t, s, last, trial) else cmd

    def choose(t: int, s: int, last: np.ndarray | None, exact_only: bool = False) -> int | None:
        """The depth to start stick s's downstroke with now, or None to wait a step.

        Of the depths predicted to strike in the target step, the one with the fewest other
        onsets, then nearest the MIDI onset. If every predicted strike is late, the earliest; if
        all are early, wait. Without any predicted strike on the target (from here the stroke
        would miss it or meet another drum first), fall back on the calibrated open-loop lead.
        """
        st = strikes[s][nxt[s]]
        landed = {p: predict(t, s, p, last) for p in range(len(PRESSES))}
        hit = {p: v for p, v in landed.items() if v is not None}
        onset = st.onset * cfg.fps if np.isfinite(st.onset) else float(st.step)
        exact = {p: v for p, v in hit.items() if int(v[0]) == st.step}
        if exact:
            return min(exact, key=lambda p: (exact[p][1], abs(exact[p][0] - onset), abs(p - PRESS)))
        if exact_only:
            return None
        if hit and all(int(v[0]) > st.step for v in hit.values()):
            return min(hit, key=lambda p: (hit[p][0], hit[p][1]))
        if hit:
            return None
        return PRESS if st.step - t <= int(poses.lead[s, st.drum, lift_for_gap(st.step - prev[s])]) else None

    steps = tqdm(
        range(start_step, end_step + 1),
        desc=f"planner: closed loop{label}",
        unit="step",
        disable=None if progress else True,
        leave=False,
        position=position,
    )
    for i, t in enumerate(steps):
        for s in (LEFT, RIGHT):  # strikes whose step has passed: lift towards the next one
            while nxt[s] < len(strikes[s]) and strikes[s][nxt[s]].step < t:
                prev[s] = strikes[s][nxt[s]].step
                at[s] = strikes[s][nxt[s]].drum
                nxt[s] += 1
                down[s] = False
                via[s], via_since[s] = 0, t
        for s in (LEFT, RIGHT):
            if nxt[s] >= len(strikes[s]):
                continue
            if down[s]:
                # Re-plan a stroke under way from the simulated state (the other arm moved since it
                # started): keep its depth while it is still predicted to land in the target step.
                st = strikes[s][nxt[s]]
                if t < st.step and i > 0:
                    now = predict(t, s, depth[s], nominal[i - 1])
                    if now is None or int(now[0]) != st.step:
                        alt = choose(t, s, nominal[i - 1], exact_only=True)
                        if alt is not None:
                            depth[s] = alt
                continue
            update_via(s, t)
            st = strikes[s][nxt[s]]
            # Until the via points are passed a downstroke would meet another head on its way.
            if st.step - t <= HORIZON and (vias_left(s) <= 0 or st.step <= t):
                p = choose(t, s, nominal[i - 1] if i > 0 else None)
                if p is not None:
                    down[s], depth[s] = True, p
        cmd = compose(down, depth)
        if i > 0:
            for s in (LEFT, RIGHT):
                if not down[s] and nxt[s] < len(strikes[s]) and near_head(s):
                    cmd = guard_travel(t, s, nominal[i - 1], cmd)
        nominal[i] = cmd if i == 0 else limit(nominal[i - 1], cmd, down)
        table[i] = damped(sim.data, nominal[i], down)
        hits = sim.step(sim.data, table[i], hits)
        for s in (LEFT, RIGHT):
            if nxt[s] < len(strikes[s]) and hits.hits[0, s, strikes[s][nxt[s]].drum]:
                report.landed.setdefault((s, nxt[s]), t)
    return table, report


def replay(
    cfg: PlannerCfg, commands: np.ndarray, num_steps: int, start_step: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Play a command table (song steps ``start_step …``) in plain MuJoCo from the rest pose.

    Returns ``played [num_steps, 6]`` (hits on the song's steps; hits outside them are not
    scored) and the robot's actuated joint positions and velocities ``[S, 15]`` at the start
    of each table step — where the planner drummer is at that song step.
    """
    sim = PlannerSim(cfg)
    hits = new_hit_state(1, None)
    played = np.zeros((num_steps, NUM_DRUMS), dtype=bool)
    qpos = np.zeros((len(commands), len(sim.qadr)))
    qvel = np.zeros_like(qpos)
    for i, cmd in enumerate(commands):
        qpos[i], qvel[i] = sim.data.qpos[sim.qadr], sim.data.qvel[sim.dadr]
        hits = sim.step(sim.data, cmd, hits)
        t = start_step + i
        if 0 <= t < num_steps:
            played[t] = hits.hits[0].any(axis=0)
    return played, qpos, qvel


def replay_f1(cfg: PlannerCfg, commands: np.ndarray, targets: np.ndarray, start_step: int) -> float:
    """The paper-metric F1 of playing a command table (song steps ``start_step …``) in plain MuJoCo.

    ``targets [T, 6]``: the chain's target matrix; hits outside the song's steps are not scored.
    """
    return played_f1(replay(cfg, commands, len(targets), start_step)[0], targets)


def played_f1(played: np.ndarray, targets: np.ndarray) -> float:
    """Paper-metric F1 of hits ``played [T, 6]`` (bool) against a target matrix ``targets [T, 6]``."""
    want = targets > 0
    tp, fp, fn = int((played & want).sum()), int((played & ~want).sum()), int((~played & want).sum())
    return 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 1.0
