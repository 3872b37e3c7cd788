"""Damped least-squares inverse kinematics for the stick tips (MuJoCo Jacobians).

The planner's strike poses are solved with it (``planner/poses.py``), and the tests
prove kit reachability with it. Works on a plain ``mujoco.MjModel`` of the drummer
(+ kit), not on the batched env.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot_drummer.sim.robot import ACTUATED_JOINTS


@dataclass
class IKResult:
    qpos: np.ndarray  # [len(joints)] angles of the solved joints, in their order
    error: float  # final tip position error, metres
    converged: bool


def solve_tip_ik(
    model: mujoco.MjModel,
    site: str,
    target: np.ndarray,
    q_init: np.ndarray,
    joints: tuple[str, ...] = ACTUATED_JOINTS,
    tol: float = 2e-3,
    max_iters: int = 300,
    damping: float = 1e-2,
    limit_margin: float = 0.02,
    fixed: dict[str, float] | None = None,
) -> IKResult:
    """Move ``site`` to ``target`` (world xyz) with the given joints, within their limits.

    ``fixed``: angles of other joints (by name) held during the solve; the rest stay at ``qpos0``.
    """
    data = mujoco.MjData(model)
    for name, value in (fixed or {}).items():
        data.qpos[model.joint(name).qposadr[0]] = value
    jids = [model.joint(j).id for j in joints]
    qadr = np.array([model.jnt_qposadr[j] for j in jids])
    dadr = np.array([model.jnt_dofadr[j] for j in jids])
    lo = model.jnt_range[jids, 0] + limit_margin
    hi = model.jnt_range[jids, 1] - limit_margin
    q = np.clip(np.asarray(q_init, dtype=float).copy(), lo, hi)
    sid = model.site(site).id
    jac = np.zeros((3, model.nv))
    err = np.inf
    for _ in range(max_iters):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        e = np.asarray(target) - data.site_xpos[sid]
        err = float(np.linalg.norm(e))
        if err < tol:
            break
        mujoco.mj_jacSite(model, data, jac, None, sid)
        j = jac[:, dadr]
        dq = j.T @ np.linalg.solve(j @ j.T + damping * np.eye(3), e)
        q = np.clip(q + np.clip(dq, -0.2, 0.2), lo, hi)
    return IKResult(q, err, err < tol)
