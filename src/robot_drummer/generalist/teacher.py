"""The corrective teacher: the planner's closed loop acting from another player's states.

The planner's table is a performance over song time: at a state off its path (a stick a step
late, an arm a little wide) "the table's action at this step" does not bring a strike back into
its step. The closed loop that timed the table does (:class:`~robot_drummer.planner.timing.ClosedLoop`):
it predicts, from the simulated state, where each downstroke would land and starts it when one
lands in the target step. A :class:`Teacher` runs that closed loop on the states of a performance
it does not play — the student's, step by step (PLATO, Kahn et al. 2017: an MPC teacher labels the
states the learner visits): before each step the loop's simulation is put in the player's state,
the loop decides, and the player acts (the teacher's own action, a network's, either with noise).

It keeps the plan's stick assignment and waist feedback, and its own progress through each
stick's strikes (whether a downstroke is under way, the via points passed), so that on the
planner's own path its label is the closed loop's own action. The planner's *repair* pass
(:mod:`robot_drummer.planner.repair`) edited that closed loop's table; a teacher has no repair.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from robot_drummer.music.kit import DRUMS
from robot_drummer.planner.assign import LEFT, RIGHT, Assignment
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.planner.poses import Poses, build_poses
from robot_drummer.planner.scene import Scene
from robot_drummer.planner.timing import ClosedLoop
from robot_drummer.sim.names import KIT, scoped

STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS  # the native env's state vector (NativeSim.state)
FOLLOWED = 1e-5  # rad: a played row this close to the teacher's is the teacher's (float32 actions round it)


class Teacher:
    """One performance's corrective teacher over song steps ``start … end`` (see module docstring).

    Call :meth:`label` once per control step, in order, with the player's state at the start of it.
    """

    def __init__(self, cfg: PlannerCfg, assignment: Assignment, waist_damping: float, window: tuple[int, int],
                 scene: Scene | None = None, poses: Poses | None = None):  # fmt: skip
        self.scene = Scene(cfg) if scene is None else scene
        poses = build_poses(cfg) if poses is None else poses
        strikes = (assignment.for_stick(LEFT), assignment.for_stick(RIGHT))
        self.loop = ClosedLoop(self.scene, poses, cfg.params, strikes, window[0], window[1], waist_damping)
        self.rest = poses.rest
        self.last: np.ndarray | None = None  # the closed loop's nominal command of the step before
        self.row: np.ndarray | None = None  # … and its row (the nominal less the velocity feedback)
        self.t = window[0] - 1

    def label(self, t: int, state: np.ndarray, engaged: np.ndarray, played: np.ndarray | None = None) -> np.ndarray:
        """The closed loop's joint-target row ``[15]`` for song step t from the player's ``state`` (a
        FULLPHYSICS state vector of the scene) with hit engagement ``engaged [2, 6]``.

        ``played``: the row the player commanded in the step before. Where it is not the teacher's own, the
        closed loop's bounded-speed travel goes on from it (what the player sees as its last action), not
        from the command the teacher would have given: the label is a function of what the player sees."""
        if t != self.t + 1:
            raise ValueError(f"a teacher labels consecutive steps: step {t} after {self.t}")
        if played is not None and self.row is not None and self.last is not None:
            if np.abs(played - self.row).max() > FOLLOWED:
                self.last = played + (self.last - self.row)  # its nominal: the same feedback added back
        sim, model = self.loop.sim, self.scene.model
        mujoco.mj_setState(model, sim.data, state, STATE)
        mujoco.mj_forward(model, sim.data)
        sim.engaged = np.asarray(engaged, dtype=bool).copy()
        self.last, self.row = self.loop.command(t, self.last)
        self.t = t
        return self.row


def world_scene(scene: Scene, model: mujoco.MjModel) -> Scene:
    """``scene`` simulating a perturbed ``model`` of the same scene instead (its drums where that model has them)."""
    out = copy.copy(scene)
    ids = [model.body(scoped(KIT, d)).id for d in DRUMS]
    shift = model.body_pos[ids] - scene.model.body_pos[ids]  # a drum body moves its head with it
    out.model, out.head_centres = model, scene.head_centres + shift
    return out
