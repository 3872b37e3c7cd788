"""Strike and lift poses of the planner drummer, and the downstroke leads.

For each (stick, drum) the planner solves inverse kinematics (damped least
squares on MuJoCo Jacobians, that arm's 7 joints within their limits) for
*strike poses* (tip 2–10 cm below the head surface, one per ``PlannerParams.presses``
depth: deeper drives the stick down faster) at the smallest waist turn that
reaches it — the waist is shared by both sticks, so it stays straight
wherever the arm alone reaches — and *lift poses* (tip
2, 4 or 7 cm above the head) at the same waist, nearest the strike posture. Poses are
commanded with a gravity feed-forward (q_cmd = q + τ_gravity(q)/Kp) so the
PD-held arm really reaches them. The *lead* — how many control steps before
the target step the downstroke must be commanded so the tip lands in that
step — is calibrated per (stick, drum, lift height) by simulating the strike
in plain MuJoCo on the scene the env compiles (same actuators, same 5 ms step).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.planner.assign import LEFT, RIGHT
from robot_drummer.planner.cache import dataclass_arrays, load_npz, poses_path, save_npz
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.variants import planner_workers, run_jobs
from robot_drummer.sim.ik import solve_tip_ik
from robot_drummer.sim.kit import head_normal
from robot_drummer.sim.names import (
    ACTUATED_JOINTS,
    ARM_JOINTS,
    KIT,
    ROBOT,
    STICKS,
    TIP_GEOMS,
    TIP_SITES,
    head_geom_name,
    scoped,
)
from robot_drummer.sim.robot import rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene

WAIST = "waist_yaw_joint"


def arm_joints(stick: int) -> tuple[str, ...]:
    return tuple(f"{STICKS[stick]}_{j}" for j in ARM_JOINTS)


@dataclass
class Poses:
    """Commanded 15-joint poses per (stick, drum): strike and lifts; leads in control steps."""

    strike: np.ndarray  # [2, 6, len(params.presses), 15] per press depth
    lift: np.ndarray  # [2, 6, len(params.lifts), 15]
    lead: np.ndarray  # [2, 6, len(params.lifts)] int
    reach_error: np.ndarray  # [2, 6] IK error of the strike pose (m)
    rest: np.ndarray  # [15] commanded rest (= default pose q0)
    # Travel from drum a to drum b passes via_count[s, a, b] via poses first (see via_points).
    via: np.ndarray  # [2, 6, 6, MAX_VIAS, 15] commanded via poses per (stick, from a, to b)
    via_tip: np.ndarray  # [2, 6, 6, MAX_VIAS, 3] their tip positions
    via_count: np.ndarray  # [2, 6, 6] int


POSE_FIELDS = tuple(f.name for f in dataclasses.fields(Poses))


def _gravity_feedforward(model, data, qadr, dadr, act, q: np.ndarray) -> np.ndarray:
    data.qpos[qadr] = q
    data.qvel[:] = 0
    mujoco.mj_forward(model, data)
    kp = model.actuator_gainprm[act, 0]
    return q + data.qfrc_bias[dadr] / kp


def build_poses(cfg: PlannerCfg) -> Poses:
    """Poses and leads for a robot and kit: from the disk cache, or solved (then cached)."""
    path = poses_path(cfg)
    f = load_npz(path)
    if f is not None and set(POSE_FIELDS) <= set(f):
        poses = Poses(**{k: f[k] for k in POSE_FIELDS})
        if _shapes_match(poses, cfg.params):  # else written by another planner version
            return poses
    poses = solve_poses(cfg)
    save_npz(path, dataclass_arrays(poses))
    return poses


def _shapes_match(p: Poses, params: PlannerParams) -> bool:
    n = len(ACTUATED_JOINTS)
    return (
        p.strike.shape == (2, 6, len(params.presses), n)
        and p.lift.shape == (2, 6, len(params.lifts), n)
        and p.lead.shape == (2, 6, len(params.lifts))
        and p.via.shape == (2, 6, 6, MAX_VIAS, n)
        and p.rest.shape == (n,)
    )


# Travel between heads whose heights differ by more than params.via_dz goes round the
# higher one. The cymbals hang over hi-hat and snare (the kit's arrangement): a
# tip moving straight up from the hi-hat meets the crash's underside and stays
# pressed there. So a stick leaving a head under a cymbal moves out past the
# cymbal's rim, rises, then goes over it (and the reverse on the way down).
HOME = (DRUM_INDEX["hihat"], DRUM_INDEX["snare"])  # where each stick rests (left, right)
MAX_VIAS = 2  # via points of one travel: out past a rim, then up over it


def _xy_unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v[:2]))
    return np.array([v[0] / n, v[1] / n, 0.0]) if n > 1e-6 else np.array([-1.0, 0.0, 0.0])


def overhangs(upper: tuple, lower: tuple, tip_radius: float, params: PlannerParams) -> bool:
    """Whether head ``upper`` (centre, radius, tilt) hangs over head ``lower``'s centre."""
    return (
        upper[0][2] > lower[0][2] + params.via_dz
        and float(np.linalg.norm(upper[0][:2] - lower[0][:2])) < upper[1] + tip_radius + params.rim_clearance
    )


def via_points(heads: list[tuple], a: int, b: int, tip_radius: float, params: PlannerParams) -> list[np.ndarray]:
    """Tip positions a stick passes from head ``a`` to head ``b`` (before b's lift), ``[]`` if it goes straight."""
    top, clear = params.lifts[-1], params.rim_clearance
    ca, cb = heads[a][0], heads[b][0]
    if cb[2] > ca[2] + params.via_dz:  # up
        if overhangs(heads[b], heads[a], tip_radius, params):
            out = cb + _xy_unit(ca - cb) * (heads[b][1] + tip_radius + clear)
            return [np.array([out[0], out[1], ca[2] + top]), np.array([out[0], out[1], cb[2] + top])]
        return [np.array([ca[0], ca[1], cb[2] + top])]
    if cb[2] < ca[2] - params.via_dz:  # down
        if overhangs(heads[a], heads[b], tip_radius, params):
            out = ca + _xy_unit(cb - ca) * (heads[a][1] + tip_radius + clear)
            return [np.array([out[0], out[1], ca[2] + top]), np.array([out[0], out[1], cb[2] + top])]
        return [np.array([cb[0], cb[1], ca[2] + top])]
    return []


def strike_point(heads: list[tuple], d: int, home: int, params: PlannerParams) -> np.ndarray:
    """Where on head d a stick strikes: the centre, or for a head over others its edge towards ``home``."""
    centre, radius, tilt = heads[d]
    if not any(overhangs(heads[d], heads[k], 0.0, params) for k in range(len(heads)) if k != d):
        return centre
    n = head_normal(tilt)
    v = _xy_unit(heads[home][0] - centre)
    v = v - (v @ n) * n  # in the head's plane
    return centre + v / np.linalg.norm(v) * (radius - params.edge)


class _Solver:
    """The scene, its actuated joints and the pose parameters one solve needs."""

    def __init__(self, task: PlannerCfg):
        self.task, self.params = task, task.params
        self.model = compile_scene(task.drummer, task.kit, task.physics_dt, task.force_threshold, task.decimation)
        self.data = mujoco.MjData(self.model)
        self.qadr, self.dadr, self.act = actuated_joint_indices(self.model)
        rest = rest_pose(task.drummer)
        self.q_rest = np.array([rest[j] for j in ACTUATED_JOINTS])
        self.q0 = np.array([task.drummer.default_pose[j] for j in ACTUATED_JOINTS])
        self.heads = list(task.kit.heads().values())
        self.site = {s: scoped(ROBOT, TIP_SITES[s]) for s in (LEFT, RIGHT)}

    def feedforward(self, q: np.ndarray) -> np.ndarray:
        return _gravity_feedforward(self.model, self.data, self.qadr, self.dadr, self.act, q)

    def ik(self, s: int, target: np.ndarray, seed: np.ndarray, waist: float):
        return _ik_in_scene(self.model, self.site[s], target, seed, arm_joints(s), waist, self.params)

    def strike_and_lifts(self, s: int, d: int) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """Stick s's strike poses (one per depth) and lift poses over head d, the IK error and the arm posture."""
        p, w = self.params, ACTUATED_JOINTS.index(WAIST)
        idx = [ACTUATED_JOINTS.index(j) for j in arm_joints(s)]
        centre = strike_point(self.heads, d, HOME[s], p)
        normal = head_normal(self.heads[d][2])
        # Strike pose: the arm alone at the smallest waist turn that reaches the shallowest depth.
        best = None
        for waist in p.waist_turns:
            res = self.ik(s, centre - normal * p.presses[0], self.q_rest[idx], waist)
            if best is None or res.error < best[1].error:
                best = (waist, res)
            if res.converged:
                break
        assert best is not None
        waist, res = best
        q = self.q_rest.copy()
        q[w], q[idx] = waist, res.qpos
        strikes = [self.feedforward(q)]
        # Deeper strike targets and the lifts: same waist, nearest the shallow strike posture (a
        # stroke moves little but the tip).
        for offset in [-depth for depth in p.presses[1:]] + list(p.lifts):
            qd = q.copy()
            qd[idx] = self.ik(s, centre + normal * offset, res.qpos, waist).qpos
            strikes.append(self.feedforward(qd))
        n = len(p.presses)
        return np.stack(strikes[:n]), np.stack(strikes[n:]), float(res.error), res.qpos

    def vias(self, s: int, arm: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stick s's via poses, their tips and counts per (from a, to b) (see :func:`via_points`);
        ``arm``: its strike posture per drum."""
        via = np.tile(self.q0, (6, 6, MAX_VIAS, 1))
        via_tip = np.zeros((6, 6, MAX_VIAS, 3))
        via_count = np.zeros((6, 6), dtype=int)
        tip_radius = self.task.drummer.stick.tip_radius
        idx = [ACTUATED_JOINTS.index(j) for j in arm_joints(s)]
        for a in range(6):
            for b in range(6):
                points = via_points(self.heads, a, b, tip_radius, self.params)
                via_count[a, b] = len(points)
                seed = arm[a]  # the arm posture over the drum it leaves
                for k, tip in enumerate(points):
                    q = self.q_rest.copy()
                    q[idx] = seed = self.ik(s, tip, seed, 0.0).qpos
                    via[a, b, k], via_tip[a, b, k] = self.feedforward(q), tip
        return via, via_tip, via_count


@dataclass(frozen=True)
class _StickPoses:
    """One stick's poses, via points and leads: a set-up job (the two sticks' solves are independent)."""

    task: PlannerCfg
    stick: int

    def __call__(self, progress) -> tuple[np.ndarray, ...]:
        sv, s = _Solver(self.task), self.stick
        solved = [sv.strike_and_lifts(s, d) for d in range(6)]
        strike, lift = np.stack([x[0] for x in solved]), np.stack([x[1] for x in solved])
        via, via_tip, via_count = sv.vias(s, [x[3] for x in solved])
        lead = _calibrate_leads(sv, s, strike, lift)
        return strike, lift, lead, np.array([x[2] for x in solved]), via, via_tip, via_count


def solve_poses(task: PlannerCfg, workers: int | None = None) -> Poses:
    """Solve every pose by IK and calibrate the leads in the scene the env compiles (no cache); the
    two sticks side by side where there are cores (``workers``: default :func:`planner_workers`)."""
    sticks = run_jobs([_StickPoses(task, s) for s in (LEFT, RIGHT)], planner_workers(workers), lambda k: None)
    strike, lift, lead, err, via, via_tip, via_count = (np.stack(parts) for parts in zip(*sticks, strict=True))
    q0 = np.array([task.drummer.default_pose[j] for j in ACTUATED_JOINTS])
    return Poses(strike, lift, lead, err, q0, via, via_tip, via_count)


def _ik_in_scene(model, site, target, q_init_arm, joints, waist: float, params: PlannerParams):
    """IK of one arm with the waist held at ``waist``: of several starts, the converged one nearest ``q_init_arm``."""
    # solve_tip_ik looks joints up by name; scene joints carry an entity prefix.
    names = tuple(scoped(ROBOT, j) for j in joints)
    lo, hi = model.jnt_range[[model.joint(n).id for n in names]].T
    rng = np.random.default_rng(0)
    fixed = {scoped(ROBOT, WAIST): waist}
    best = None
    for k in range(params.ik_restarts):
        noise = params.ik_restart_noise
        q_init = q_init_arm if k == 0 else np.clip(q_init_arm + rng.normal(0, noise, len(q_init_arm)), lo, hi)
        res = solve_tip_ik(model, site, target, q_init, joints=names, max_iters=params.ik_iters, fixed=fixed)
        # Converged solutions first, then the one closest to the seed posture (smooth, natural arms).
        score = (not res.converged, float(np.linalg.norm(res.qpos - q_init_arm)) if res.converged else res.error)
        if best is None or score < best[0]:
            best = (score, res)
    assert best is not None, "ik_restarts must be >= 1"
    return best[1]


def _calibrate_leads(sv: _Solver, s: int, strike: np.ndarray, lift: np.ndarray) -> np.ndarray:
    """Stick s's control steps from commanding the downstroke (from a settled lift) to tip contact, per
    (drum, lift); ``strike``/``lift``: its poses per drum."""
    model, p = sv.model, sv.params
    data = mujoco.MjData(model)
    tip = model.geom(scoped(ROBOT, TIP_GEOMS[s])).id
    heads = [model.geom(scoped(KIT, head_geom_name(d))).id for d in sv.task.kit.heads()]
    lead = np.zeros((6, len(p.lifts)), dtype=int)
    for d in range(6):
        for h in range(len(p.lifts)):
            mujoco.mj_resetData(model, data)
            data.qpos[sv.qadr] = sv.q_rest
            data.ctrl[sv.act] = lift[d, h]
            for _ in range(p.settle_steps):
                mujoco.mj_step(model, data)
            data.ctrl[sv.act] = strike[d, p.press]
            n = None
            for k in range(1, p.calibrate_steps):
                mujoco.mj_step(model, data)
                if any({data.contact[c].geom[0], data.contact[c].geom[1]} == {tip, heads[d]} for c in range(data.ncon)):
                    n = k
                    break
            lead[d, h] = (n - 1) // sv.task.decimation if n else p.fallback_lead
    return lead
