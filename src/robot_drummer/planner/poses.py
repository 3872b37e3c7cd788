"""Strike and lift poses of the planner drummer, and the downstroke leads.

For each (stick, drum) the planner solves inverse kinematics (damped least
squares on MuJoCo Jacobians, that arm's 7 joints within their limits) for
*strike poses* (tip 2–10 cm below the head surface, one per ``PRESSES``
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
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.planner.assign import LEFT, RIGHT
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.sim.ik import solve_tip_ik
from robot_drummer.sim.kit import head_normal
from robot_drummer.sim.names import KIT, ROBOT, STICKS, TIP_GEOMS, TIP_SITES, head_geom_name, scoped
from robot_drummer.sim.robot import ACTUATED_JOINTS, ARM_JOINTS, rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene

LIFTS = (0.02, 0.04, 0.07)  # metres above the head
# Strike targets below the head surface: a deeper target drives the stick down faster and
# lands sooner. The closed-loop timing picks the depth per strike (the one predicted to land
# in the target step nearest the MIDI onset); the open-loop table uses PRESSES[PRESS].
# Measured (mean planner F1 over the 9 built-ins and the 4 files in ../shared/midi, one depth
# for every strike): 0.02 m 0.668, 0.04 m 0.711, 0.06 m 0.739.
PRESSES = (0.02, 0.04, 0.06, 0.08, 0.10)
PRESS = 2  # index of the open-loop depth


WAIST = "waist_yaw_joint"


def arm_joints(stick: int) -> tuple[str, ...]:
    return tuple(f"{STICKS[stick]}_{j}" for j in ARM_JOINTS)


def lift_for_gap(gap_steps: int) -> int:
    """Index into LIFTS for the time (control steps) a stick has between strikes: higher with more time,
    but never the lowest. From 2 cm over a head the PD builds barely more than the hit threshold (five-four's
    fast ride strokes peaked at 6–7 N against 5 N), and a stick that has just struck hardly leaves the head
    before it must come down again. Measured (planner F1; BENCHMARKS.md, "Planner: higher lifts (session
    10)"): the lowest lift under 8 steps, the middle under 14, else the top (before): mean 0.935 over 13
    songs, 0.940 over the 8 short built-ins; the middle under 14, else the top: 0.943 on those 8; the middle
    under 8, else the top: 0.943 over 13, 0.952 on the 8."""
    return 2 if gap_steps >= 8 else 1


@dataclass
class Poses:
    """Commanded 15-joint poses per (stick, drum): strike and lifts; leads in control steps."""

    strike: np.ndarray  # [2, 6, len(PRESSES), 15] per press depth
    lift: np.ndarray  # [2, 6, len(LIFTS), 15]
    lead: np.ndarray  # [2, 6, len(LIFTS)] int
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


# Bump when the poses or leads of a configuration would come out differently
# (IK targets, lift heights, calibration): cached set-ups of older versions are ignored.
PLANNER_VERSION = 5
_POSE_CACHE: dict[str, Poses] = {}


def cache_dir() -> Path:
    """Where planner set-ups are cached: ``$ROBOT_DRUMMER_CACHE`` or ``~/.cache/robot_drummer``."""
    env = os.environ.get("ROBOT_DRUMMER_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "robot_drummer"
    return base / "planner"


def source_digest() -> str:
    """Digest of the code a planner table depends on (planner, sim, hit detection): a table cached
    by other code is never reused, without anyone having to remember to bump a version."""
    global _SOURCE_DIGEST
    if _SOURCE_DIGEST is None:
        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for f in sorted(
            [*(root / "planner").glob("*.py"), *(root / "sim").glob("*.py"), root / "functional" / "hits.py"]
        ):
            h.update(f.name.encode() + f.read_bytes())
        _SOURCE_DIGEST = h.hexdigest()
    return _SOURCE_DIGEST


_SOURCE_DIGEST: str | None = None


def cache_path(cfg: PlannerCfg) -> Path:
    """The cache file of a configuration: keyed by robot, kit, physics, planner and MuJoCo version."""
    key = f"{cfg.model_key()}|planner {PLANNER_VERSION}|mujoco {mujoco.__version__}"
    return cache_dir() / f"poses-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"


def build_poses(cfg: PlannerCfg) -> Poses:
    """Poses and leads for a robot and kit: from memory, from the disk cache, or solved (then cached)."""
    key = cfg.model_key()
    if key in _POSE_CACHE:
        return _POSE_CACHE[key]
    path = cache_path(cfg)
    poses = None
    if path.is_file():
        try:
            with np.load(path) as f:
                poses = Poses(**{k: f[k] for k in POSE_FIELDS})
        except (OSError, KeyError, ValueError):  # a damaged cache file is rebuilt
            poses = None
        if poses is not None and not _shapes_match(poses):  # written by another planner version
            poses = None
    if poses is None:
        poses = _build_poses(cfg)
        save_cache_npz(path, {k: getattr(poses, k) for k in POSE_FIELDS})
    _POSE_CACHE[key] = poses
    return poses


def _shapes_match(p: Poses) -> bool:
    n = len(ACTUATED_JOINTS)
    return (
        p.strike.shape == (2, 6, len(PRESSES), n)
        and p.lift.shape == (2, 6, len(LIFTS), n)
        and p.lead.shape == (2, 6, len(LIFTS))
        and p.via.shape == (2, 6, 6, MAX_VIAS, n)
        and p.rest.shape == (n,)
    )


def save_cache_npz(path: Path, arrays: dict[str, Any]) -> None:
    """Atomic write of a cache file (temp file + rename); a read-only cache only costs time later."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
    except OSError:
        pass


# Travel between heads whose heights differ by more than VIA_DZ goes round the
# higher one. The cymbals hang over hi-hat and snare (the kit's arrangement): a
# tip moving straight up from the hi-hat meets the crash's underside and stays
# pressed there. So a stick leaving a head under a cymbal moves out past the
# cymbal's rim, rises, then goes over it (and the reverse on the way down).
VIA_DZ = 0.05
HOME = (DRUM_INDEX["hihat"], DRUM_INDEX["snare"])  # where each stick rests (left, right)
RIM_CLEARANCE = 0.03  # m beyond the rim (plus the tip radius) where the tip rises
EDGE = 0.035  # m inside the rim: where a cymbal over another head is struck (nearest the way round)
MAX_VIAS = 2


def _xy_unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v[:2]))
    return np.array([v[0] / n, v[1] / n, 0.0]) if n > 1e-6 else np.array([-1.0, 0.0, 0.0])


def overhangs(upper: tuple, lower: tuple, tip_radius: float) -> bool:
    """Whether head ``upper`` (centre, radius, tilt) hangs over head ``lower``'s centre."""
    return (
        upper[0][2] > lower[0][2] + VIA_DZ
        and float(np.linalg.norm(upper[0][:2] - lower[0][:2])) < upper[1] + tip_radius + RIM_CLEARANCE
    )


def via_points(heads: list[tuple], a: int, b: int, tip_radius: float) -> list[np.ndarray]:
    """Tip positions a stick passes from head ``a`` to head ``b`` (before b's lift), ``[]`` if it goes straight."""
    top = LIFTS[-1]
    ca, cb = heads[a][0], heads[b][0]
    if cb[2] > ca[2] + VIA_DZ:  # up
        if overhangs(heads[b], heads[a], tip_radius):
            out = cb + _xy_unit(ca - cb) * (heads[b][1] + tip_radius + RIM_CLEARANCE)
            return [np.array([out[0], out[1], ca[2] + top]), np.array([out[0], out[1], cb[2] + top])]
        return [np.array([ca[0], ca[1], cb[2] + top])]
    if cb[2] < ca[2] - VIA_DZ:  # down
        if overhangs(heads[a], heads[b], tip_radius):
            out = ca + _xy_unit(cb - ca) * (heads[a][1] + tip_radius + RIM_CLEARANCE)
            return [np.array([out[0], out[1], ca[2] + top]), np.array([out[0], out[1], cb[2] + top])]
        return [np.array([cb[0], cb[1], ca[2] + top])]
    return []


def strike_point(heads: list[tuple], d: int, home: int) -> np.ndarray:
    """Where on head d a stick strikes: the centre, or for a head over others its edge towards ``home``."""
    centre, radius, tilt = heads[d]
    if not any(overhangs(heads[d], heads[k], 0.0) for k in range(len(heads)) if k != d):
        return centre
    n = head_normal(tilt)
    v = _xy_unit(heads[home][0] - centre)
    v = v - (v @ n) * n  # in the head's plane
    return centre + v / np.linalg.norm(v) * (radius - EDGE)


# Waist angles tried for a stick that cannot reach a head with the waist straight,
# smallest turn first: the waist is shared, so every turn pulls the other stick.
WAIST_STEPS = tuple(sorted(np.round(np.arange(-1.2, 1.21, 0.1), 2), key=abs))


def _build_poses(task: PlannerCfg) -> Poses:
    model = compile_scene(task.drummer, task.kit, task.physics_dt, task.force_threshold, task.decimation)
    data = mujoco.MjData(model)
    qadr, dadr, act = actuated_joint_indices(model)
    rest = rest_pose(task.drummer)
    q_rest = np.array([rest[j] for j in ACTUATED_JOINTS])
    q0 = np.array([task.drummer.default_pose[j] for j in ACTUATED_JOINTS])
    heads = task.kit.heads()
    drums = list(heads)
    site = {s: scoped(ROBOT, TIP_SITES[s]) for s in (LEFT, RIGHT)}
    w = ACTUATED_JOINTS.index(WAIST)
    strike = np.tile(q0, (2, 6, len(PRESSES), 1))
    lift = np.tile(q0, (2, 6, len(LIFTS), 1))
    err = np.zeros((2, 6))
    head_list = [heads[n] for n in drums]
    arm: list[list[np.ndarray]] = [[], []]  # strike posture of each arm per drum
    for s in (LEFT, RIGHT):
        joints = arm_joints(s)
        idx = [ACTUATED_JOINTS.index(j) for j in joints]
        for d, name in enumerate(drums):
            _, _, tilt = heads[name]
            centre = strike_point(head_list, d, HOME[s])
            normal = head_normal(tilt)
            # Strike pose: the arm alone at the smallest waist turn that reaches 2 cm into the head.
            best = None
            for waist in WAIST_STEPS:
                res = _ik_in_scene(model, site[s], centre - normal * PRESSES[0], q_rest[idx], joints, waist)
                if best is None or res.error < best[1].error:
                    best = (waist, res)
                if res.converged:
                    break
            assert best is not None
            waist, res = best
            q = q_rest.copy()
            q[w], q[idx] = waist, res.qpos
            strike[s, d, 0] = _gravity_feedforward(model, data, qadr, dadr, act, q)
            err[s, d] = res.error
            arm[s].append(res.qpos)
            # Deeper strike targets: same waist, nearest the shallow strike posture.
            for k, depth in enumerate(PRESSES[1:], start=1):
                dres = _ik_in_scene(model, site[s], centre - normal * depth, res.qpos, joints, waist)
                qd = q.copy()
                qd[idx] = dres.qpos
                strike[s, d, k] = _gravity_feedforward(model, data, qadr, dadr, act, qd)
            # Lift poses: same waist, the arm posture nearest the strike's (a stroke moves little but the tip).
            for h, height in enumerate(LIFTS):
                lres = _ik_in_scene(model, site[s], centre + normal * height, res.qpos, joints, waist)
                ql = q.copy()
                ql[idx] = lres.qpos
                lift[s, d, h] = _gravity_feedforward(model, data, qadr, dadr, act, ql)
    via = np.tile(q0, (2, 6, 6, MAX_VIAS, 1))
    via_tip = np.zeros((2, 6, 6, MAX_VIAS, 3))
    via_count = np.zeros((2, 6, 6), dtype=int)
    tip_radius = task.drummer.stick.tip_radius
    for s in (LEFT, RIGHT):
        joints = arm_joints(s)
        idx = [ACTUATED_JOINTS.index(j) for j in joints]
        for a in range(6):
            for b in range(6):
                points = via_points(head_list, a, b, tip_radius)
                via_count[s, a, b] = len(points)
                seed = arm[s][a]  # the arm posture over the drum it leaves
                for k, tip in enumerate(points):
                    res = _ik_in_scene(model, site[s], tip, seed, joints, 0.0)
                    q = q_rest.copy()
                    q[idx] = seed = res.qpos
                    via[s, a, b, k], via_tip[s, a, b, k] = _gravity_feedforward(model, data, qadr, dadr, act, q), tip
    lead = _calibrate_leads(model, task, qadr, act, q_rest, strike, lift, drums)
    return Poses(strike, lift, lead, err, q0, via, via_tip, via_count)


def _ik_in_scene(model, site, target, q_init_arm, joints, waist: float, restarts: int = 8):
    """IK of one arm with the waist held at ``waist``: of several starts, the converged one nearest ``q_init_arm``."""
    # solve_tip_ik looks joints up by name; scene joints carry an entity prefix.
    names = tuple(scoped(ROBOT, j) for j in joints)
    lo, hi = model.jnt_range[[model.joint(n).id for n in names]].T
    rng = np.random.default_rng(0)
    fixed = {scoped(ROBOT, WAIST): waist}
    best = None
    for k in range(restarts):
        q_init = q_init_arm if k == 0 else np.clip(q_init_arm + rng.normal(0, 0.4, len(q_init_arm)), lo, hi)
        res = solve_tip_ik(model, site, target, q_init, joints=names, max_iters=400, fixed=fixed)
        # Converged solutions first, then the one closest to the seed posture (smooth, natural arms).
        score = (not res.converged, float(np.linalg.norm(res.qpos - q_init_arm)) if res.converged else res.error)
        if best is None or score < best[0]:
            best = (score, res)
    assert best is not None, "restarts must be >= 1"
    return best[1]


def _calibrate_leads(model, task: PlannerCfg, qadr, act, q_rest, strike, lift, drums) -> np.ndarray:
    """Control steps from commanding the downstroke (from a settled lift) to tip contact."""
    data = mujoco.MjData(model)
    tips = [model.geom(scoped(ROBOT, TIP_GEOMS[s])).id for s in (LEFT, RIGHT)]
    heads = [model.geom(scoped(KIT, head_geom_name(d))).id for d in drums]
    lead = np.zeros((2, 6, len(LIFTS)), dtype=int)
    for s in (LEFT, RIGHT):
        for d in range(6):
            for h in range(len(LIFTS)):
                mujoco.mj_resetData(model, data)
                data.qpos[qadr] = q_rest
                data.ctrl[act] = lift[s, d, h]
                for _ in range(80):  # settle 0.4 s in the lift
                    mujoco.mj_step(model, data)
                data.ctrl[act] = strike[s, d, PRESS]
                n = None
                for k in range(1, 60):
                    mujoco.mj_step(model, data)
                    if any(
                        {data.contact[c].geom[0], data.contact[c].geom[1]} == {tips[s], heads[d]}
                        for c in range(data.ncon)
                    ):
                        n = k
                        break
                lead[s, d, h] = (n - 1) // task.decimation if n else 3
    return lead
