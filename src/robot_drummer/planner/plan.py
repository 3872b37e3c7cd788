"""The planner drummer: stick assignment → timed strike/lift poses → joint targets.

For each (stick, drum) the planner solves inverse kinematics (damped least
squares on MuJoCo Jacobians, that arm's 7 joints, within joint limits) for a
*strike pose* (tip 2 cm below the head surface, so the stick presses in) and
*lift poses* (tip 2, 4 or 7 cm above the head). Poses are commanded with a
gravity feed-forward (q_cmd = q + τ_gravity(q)/Kp) so the PD-held arm really
reaches them. The *lead* — how many control steps before the target step the
downstroke must be commanded so the tip lands in that step — is calibrated
per (stick, drum, lift height) by simulating the strike in plain MuJoCo with
the env's actuators and 5 ms step.

Each stick then follows its strikes: lifted over its next drum (higher when
there is more time), down ``lead`` steps before the strike, up again right
after. The result is a joint-target table over the rollout window, fed to
the same PD controller as the learned policy (actions a = (q_cmd − q0)/β).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.planner.assign import LEFT, RIGHT, Assignment, assign_sticks
from robot_drummer.sim.ik import solve_tip_ik
from robot_drummer.sim.robot import ACTUATED_JOINTS, ARM_JOINTS, STICKS, TIP_SITES, rest_pose
from robot_drummer.task.env_cfg import TaskOptions

LIFTS = (0.02, 0.04, 0.07)  # metres above the head
PRESS = 0.02  # strike target below the head surface


WAIST = "waist_yaw_joint"


def arm_joints(stick: int) -> tuple[str, ...]:
    return tuple(f"{STICKS[stick]}_{j}" for j in ARM_JOINTS)


def ik_joints(stick: int) -> tuple[str, ...]:
    """Joints the planner moves for one stick: the waist (toms need the torso turned) and that arm."""
    return (WAIST,) + arm_joints(stick)


def lift_for_gap(gap_steps: int) -> int:
    """Index into LIFTS for the time (control steps) a stick has between strikes."""
    return 2 if gap_steps >= 14 else 1 if gap_steps >= 8 else 0


@dataclass
class Poses:
    """Commanded 15-joint poses per (stick, drum): strike and lifts; leads in control steps."""

    strike: np.ndarray  # [2, 6, 15]
    lift: np.ndarray  # [2, 6, len(LIFTS), 15]
    lead: np.ndarray  # [2, 6, len(LIFTS)] int
    reach_error: np.ndarray  # [2, 6] IK error of the strike pose (m)
    rest: np.ndarray  # [15] commanded rest (= default pose q0)


def _scene_model(task: TaskOptions) -> mujoco.MjModel:
    from mjlab.scene import Scene

    from robot_drummer.task.env_cfg import drumming_env_cfg

    dummy = ContactChain([0], np.eye(6, dtype=bool)[[0]], fps=1.0 / (task.physics_dt * task.decimation))
    cfg = drumming_env_cfg(dummy, task)
    return Scene(cfg.scene, "cpu").compile()


def _joint_index(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qpos adr, dof adr and actuator id of each ACTUATED_JOINT in the scene model."""
    names = [model.joint(i).name for i in range(model.njnt)]
    jid = [next(i for i, n in enumerate(names) if n.endswith(j)) for j in ACTUATED_JOINTS]
    qadr = np.array([model.jnt_qposadr[j] for j in jid])
    dadr = np.array([model.jnt_dofadr[j] for j in jid])
    act = np.array([next(a for a in range(model.nu) if model.actuator_trnid[a, 0] == j) for j in jid])
    return qadr, dadr, act


def _gravity_feedforward(model, data, qadr, dadr, act, q: np.ndarray) -> np.ndarray:
    data.qpos[qadr] = q
    data.qvel[:] = 0
    mujoco.mj_forward(model, data)
    kp = model.actuator_gainprm[act, 0]
    return q + data.qfrc_bias[dadr] / kp


_POSE_CACHE: dict[str, Poses] = {}


def build_poses(task: TaskOptions | None = None) -> Poses:
    """Poses and leads for a task's robot and kit (cached per configuration)."""
    task = task or TaskOptions()
    key = repr({k: v for k, v in task.to_dict().items() if k != "num_envs"})
    if key not in _POSE_CACHE:
        _POSE_CACHE[key] = _build_poses(task)
    return _POSE_CACHE[key]


def _build_poses(task: TaskOptions) -> Poses:
    model = _scene_model(task)
    data = mujoco.MjData(model)
    qadr, dadr, act = _joint_index(model)
    rest = rest_pose(task.drummer)
    q_rest = np.array([rest[j] for j in ACTUATED_JOINTS])
    q0 = np.array([task.drummer.default_pose[j] for j in ACTUATED_JOINTS])
    heads = task.kit.heads()
    drums = list(heads)
    site = {s: next(model.site(i).name for i in range(model.nsite) if model.site(i).name.endswith(TIP_SITES[s])) for s in (LEFT, RIGHT)}
    strike = np.tile(q0, (2, 6, 1))
    lift = np.tile(q0, (2, 6, len(LIFTS), 1))
    err = np.zeros((2, 6))
    for s in (LEFT, RIGHT):
        joints = ik_joints(s)
        idx = [ACTUATED_JOINTS.index(j) for j in joints]
        for d, name in enumerate(drums):
            centre, _, tilt = heads[name]
            normal = np.array([-math.sin(tilt), 0.0, math.cos(tilt)])

            def solve(offset: float, q_init: np.ndarray) -> tuple[np.ndarray, float]:
                res = _ik_in_scene(model, site[s], centre + normal * offset, q_init, joints)
                q = q_rest.copy()
                q[idx] = res.qpos
                return _gravity_feedforward(model, data, qadr, dadr, act, q), res.error

            q_strike, e = solve(-PRESS, q_rest[idx])
            strike[s, d], err[s, d] = q_strike, e
            for h, height in enumerate(LIFTS):
                lift[s, d, h], _ = solve(height, q_rest[idx])
    lead = _calibrate_leads(model, task, qadr, act, q_rest, strike, lift, drums)
    return Poses(strike, lift, lead, err, q0)


def _ik_in_scene(model, site, target, q_init_arm, joints, restarts: int = 8):
    """Best of several IK solves (rest-pose start plus seeded random starts within limits)."""
    # solve_tip_ik looks joints up by name; scene joints carry an entity prefix.
    names = [model.joint(i).name for i in range(model.njnt)]
    scoped = tuple(next(n for n in names if n.endswith(j)) for j in joints)
    lo, hi = model.jnt_range[[model.joint(n).id for n in scoped]].T
    rng = np.random.default_rng(0)
    best = None
    for k in range(restarts):
        q_init = q_init_arm if k == 0 else np.clip(q_init_arm + rng.normal(0, 0.4, len(q_init_arm)), lo, hi)
        res = solve_tip_ik(model, site, target, q_init, joints=scoped, max_iters=400)
        # Prefer solutions close to the rest posture among converged ones (smooth, natural arms).
        score = res.error + (0.002 * float(np.linalg.norm(res.qpos - q_init_arm)) if res.converged else 1.0)
        if best is None or score < best[0]:
            best = (score, res)
    return best[1]


def _calibrate_leads(model, task, qadr, act, q_rest, strike, lift, drums) -> np.ndarray:
    """Control steps from commanding the downstroke (from a settled lift) to tip contact."""
    data = mujoco.MjData(model)
    model.opt.timestep = task.physics_dt
    tips = [next(i for i in range(model.ngeom) if model.geom(i).name.endswith(f"{STICKS[s]}_stick_tip")) for s in (LEFT, RIGHT)]
    heads = [next(i for i in range(model.ngeom) if model.geom(i).name.endswith(f"{d}_head")) for d in drums]
    lead = np.zeros((2, 6, len(LIFTS)), dtype=int)
    for s in (LEFT, RIGHT):
        for d in range(6):
            for h in range(len(LIFTS)):
                mujoco.mj_resetData(model, data)
                data.qpos[qadr] = q_rest
                data.ctrl[act] = lift[s, d, h]
                for _ in range(80):  # settle 0.4 s in the lift
                    mujoco.mj_step(model, data)
                data.ctrl[act] = strike[s, d]
                n = None
                for k in range(1, 60):
                    mujoco.mj_step(model, data)
                    if any({data.contact[c].geom[0], data.contact[c].geom[1]} == {tips[s], heads[d]} for c in range(data.ncon)):
                        n = k
                        break
                lead[s, d, h] = (n - 1) // task.decimation if n else 3
    return lead


class Planner:
    """Joint-target table of a song for the rollout window ``[start_step, end_step]``."""

    def __init__(self, chain: ContactChain, task: TaskOptions | None = None, start_step: int | None = None, end_step: int | None = None):
        self.task = task or TaskOptions()
        self.chain = chain
        self.poses = build_poses(self.task)
        heads = self.task.kit.heads()
        drum_pos = np.stack([heads[d][0] for d in heads])
        rest_tips = self._rest_tips()
        self.assignment: Assignment = assign_sticks(chain, drum_pos, rest_tips)
        first = int(chain.steps[0]) if len(chain) else 0
        last = int(chain.steps[-1]) if len(chain) else 0
        self.start_step = first - self.task.lead_in_steps if start_step is None else start_step
        self.end_step = max(chain.num_steps, last + self.task.tail_steps + 1) if end_step is None else end_step
        self.commands = self._commands()



    def _rest_tips(self) -> np.ndarray:
        heads = self.task.kit.heads()
        return np.stack([heads["hihat"][0], heads["snare"][0]]) + np.array([0, 0, 0.05])

    def _commands(self) -> np.ndarray:
        """Per-step commands; each stick plans its arm and a wanted waist angle.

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
            for k, st in enumerate(strikes):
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
                        cmd[t - self.start_step, idx] = p.strike[s, st.drum, idx]
                        waist_want[s, t - self.start_step] = p.strike[s, st.drum, w]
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
        return (self.commands - self.poses.rest) / self.task.action_scale

    def action_at(self, steps: np.ndarray) -> np.ndarray:
        """Actions for song steps (clamped to the window), ``[B, 15]``."""
        a = self.actions()
        i = np.clip(np.asarray(steps) - self.start_step, 0, len(a) - 1)
        return a[i]
