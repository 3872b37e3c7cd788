"""The planner's plain-MuJoCo model of the robot: the scene the env compiles, its hit sensor, replays.

One :class:`Scene` (compiled once per song's set-up) serves every simulation of the set-up: the
closed loop, its predictions, the repair pass and the replays. :class:`Sim` is one simulated
performance on it (MuJoCo data plus the hit detector's state).

The hit detector is the env's onset state machine (:mod:`robot_drummer.functional.hits`: same
contact sensors, same threshold, an onset only while not engaged), specialised to one env and to
what the planner reads — each control step's onsets and the substep of the first — so that the
many short predictions do not pay for the general batched version.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot_drummer.metrics import timestep_prf
from robot_drummer.music.kit import NUM_DRUMS
from robot_drummer.planner.assign import LEFT, RIGHT
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.sim.hits import hit_sensor_addresses
from robot_drummer.sim.names import ROBOT, TIP_SITES, scoped
from robot_drummer.sim.robot import ACTUATED_JOINTS, rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene

NO_HITS = np.zeros((2, NUM_DRUMS), dtype=bool)
NO_ONSETS = np.full((2, NUM_DRUMS), -1, dtype=np.int64)
NO_FORCE = np.zeros((2, NUM_DRUMS))
NO_HITS.flags.writeable = False
NO_FORCE.flags.writeable = False
NO_ONSETS.flags.writeable = False


def _as_slice(index: np.ndarray) -> np.ndarray | slice:
    """A run of consecutive addresses as a slice (a view, no copy: the many short predictions read
    and write these every step), else the index array itself."""
    index = np.asarray(index)
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


class Scene:
    """The compiled drummer scene with the addresses the planner reads."""

    def __init__(self, cfg: PlannerCfg, rest_qpos: np.ndarray | None = None):
        self.cfg = cfg
        self.model = compile_scene(cfg.drummer, cfg.kit, cfg.physics_dt, cfg.force_threshold, cfg.decimation)
        self.qadr, self.dadr, self.act = (_as_slice(a) for a in actuated_joint_indices(self.model))
        self.found, self.force = hit_sensor_addresses(self.model)
        self.tips = [self.model.site(scoped(ROBOT, TIP_SITES[s])).id for s in (LEFT, RIGHT)]
        if rest_qpos is None:
            rest = rest_pose(cfg.drummer)
            rest_qpos = np.array([rest[j] for j in ACTUATED_JOINTS])
        self.rest_qpos = rest_qpos
        heads = cfg.kit.heads()
        self.head_centres = np.stack([c for c, _, _ in heads.values()])
        self.head_radii = np.array([r for _, r, _ in heads.values()])

    def start(self) -> Sim:
        """A performance at the rest pose, nothing engaged."""
        data = mujoco.MjData(self.model)
        mujoco.mj_resetData(self.model, data)
        data.qpos[self.qadr] = self.rest_qpos
        mujoco.mj_forward(self.model, data)
        return Sim(self, data, np.zeros((2, NUM_DRUMS), dtype=bool))


@dataclass
class Sim:
    """One simulated performance: MuJoCo data, and which tips rest engaged on which heads."""

    scene: Scene
    data: mujoco.MjData
    engaged: np.ndarray  # [2, 6] bool

    def __post_init__(self) -> None:
        self.peak = NO_FORCE
        # Views into the data's buffers, taken once (each attribute access builds a new array).
        self._ctrl, self._sensordata, self.qvel = self.data.ctrl, self.data.sensordata, self.data.qvel
        self._sd = np.empty((self.scene.cfg.decimation, self.scene.model.nsensordata))

    def copy_into(self, other: Sim) -> Sim:
        """``other`` set to this state (its data reused): the start of a prediction."""
        mujoco.mj_copyData(other.data, self.scene.model, self.data)
        other.engaged = self.engaged.copy()
        return other

    def step(self, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control step holding ``cmd``: ``(onsets [2, 6] bool, first-onset substep [2, 6], -1 none)``;
        :attr:`peak` then holds the step's peak normal force of engaged contacts ``[2, 6]`` (N, the
        hit detector's ``peak``: a strike's loudness, :mod:`robot_drummer.functional.velocity`).

        The returned arrays may be shared read-only constants: copy before writing.
        """
        self.peak = NO_FORCE
        sc, data, model, sd, sensordata = self.scene, self.data, self.scene.model, self._sd, self._sensordata
        self._ctrl[sc.act] = cmd
        dec = len(sd)
        contact = False
        for k in range(dec):
            mujoco.mj_step(model, data)
            # No contact at all (the sticks in the air): no contact sensor can have found one.
            if data.ncon:
                sd[k] = sensordata
                contact = True
            else:
                sd[k] = 0.0
        if not contact:
            self.engaged = np.zeros((2, NUM_DRUMS), dtype=bool)
            return NO_HITS, NO_ONSETS
        touching = (sd[:, sc.found] > 0).reshape(dec, -1)  # [K, 12]: (stick, drum) channels
        channels = np.flatnonzero(touching.any(axis=0))
        if not len(channels):  # the common case between strikes: nothing engaged, no onset
            self.engaged = np.zeros((2, NUM_DRUMS), dtype=bool)
            return NO_HITS, NO_ONSETS
        return self._onsets(channels, touching, np.abs(sd[:, sc.force]).reshape(dec, -1))

    def _onsets(self, channels: np.ndarray, touching: np.ndarray, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The onset state machine over the substeps, on the channels touched in them (one or two: a
        plain loop; an untouched channel disengages at the first substep and has no onset)."""
        threshold, was = self.scene.cfg.force_threshold, self.engaged.reshape(-1)
        engaged = np.zeros(2 * NUM_DRUMS, dtype=bool)
        onset = np.full(2 * NUM_DRUMS, -1, dtype=np.int64)
        peak = np.zeros(2 * NUM_DRUMS)
        for c in channels.tolist():
            e, first, top = bool(was[c]), -1, 0.0
            for k, (touch, f) in enumerate(zip(touching[:, c].tolist(), force[:, c].tolist(), strict=True)):
                new = not e and touch and f > threshold
                if new and first < 0:
                    first = k
                e = (e or new) and touch
                if e and f > top:
                    top = f
            engaged[c], onset[c], peak[c] = e, first, top
        self.engaged = engaged.reshape(2, NUM_DRUMS)
        self.peak = peak.reshape(2, NUM_DRUMS)
        return onset.reshape(2, NUM_DRUMS) >= 0, onset.reshape(2, NUM_DRUMS)


def replay(
    scene: Scene, commands: np.ndarray, num_steps: int, start_step: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Play a command table (song steps ``start_step …``) in plain MuJoCo from the rest pose.

    Returns ``played [num_steps, 6]`` (hits on the song's steps; hits outside them are not
    scored) and the robot's actuated joint positions and velocities ``[S, 15]`` at the start
    of each table step — where the planner drummer is at that song step.
    """
    sim = scene.start()
    played = np.zeros((num_steps, NUM_DRUMS), dtype=bool)
    qpos = np.zeros((len(commands), len(scene.rest_qpos)))
    qvel = np.zeros_like(qpos)
    for i, cmd in enumerate(commands):
        qpos[i], qvel[i] = sim.data.qpos[scene.qadr], sim.data.qvel[scene.dadr]
        hits, _ = sim.step(cmd)
        t = start_step + i
        if 0 <= t < num_steps:
            played[t] = hits.any(axis=0)
    return played, qpos, qvel


def played_rows(played_table: np.ndarray, targets: np.ndarray, start_step: int) -> np.ndarray:
    """``[T, 6]`` song-step hits from per-table-row hits (rows outside the song are not scored)."""
    out = np.zeros(targets.shape, dtype=bool)
    rows = np.arange(len(played_table)) + start_step
    inside = (rows >= 0) & (rows < len(targets))
    out[rows[inside]] = played_table[inside]
    return out


def table_f1(played: np.ndarray, targets: np.ndarray) -> float:
    """Paper-metric F1 (:func:`robot_drummer.metrics.timestep_prf`) of song-step hits ``[T, 6]``."""
    return timestep_prf(targets > 0, played).f1


def replay_f1(scene: Scene, commands: np.ndarray, targets: np.ndarray, start_step: int) -> float:
    """The paper-metric F1 of playing a command table (song steps ``start_step …``) in plain MuJoCo.

    ``targets [T, 6]``: the chain's target matrix; hits outside the song's steps are not scored.
    """
    return table_f1(replay(scene, commands, len(targets), start_step)[0], targets)
