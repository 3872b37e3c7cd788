"""The model edits of a :class:`~robot_drummer.options.perturb.Perturbation` (plain MuJoCo, in place)."""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from robot_drummer.music.kit import DRUMS
from robot_drummer.sim.names import KIT, ROBOT, STICKS, scoped


def perturb_model(model: mujoco.MjModel, p, seed: int = 0) -> None:
    """Apply the model part of ``p`` (motors, damping, kit placement, sticks) to ``model``.

    Position actuators: force = kp·(q_d − q) − kd·q̇, i.e. gainprm[0] = kp, biasprm[1] = −kp, biasprm[2] = −kd.
    """
    model.actuator_gainprm[:, 0] *= p.actuator_strength
    model.actuator_biasprm[:, 1] *= p.actuator_strength
    model.actuator_biasprm[:, 2] *= p.actuator_strength * p.joint_damping
    if p.kit_shift_m:
        rng = np.random.default_rng(seed)
        for drum in DRUMS:
            angle = rng.uniform(0.0, 2.0 * np.pi)
            model.body_pos[model.body(scoped(KIT, drum)).id, :2] += p.kit_shift_m * np.array(
                [np.cos(angle), np.sin(angle)]
            )
    for stick in STICKS:
        b = model.body(scoped(ROBOT, f"{stick}_stick")).id
        model.body_mass[b] *= p.stick_mass
        model.body_inertia[b] *= p.stick_mass
    mujoco.mj_setConst(model, mujoco.MjData(model))  # the constants derived from masses and positions


# The model fields perturb_model edits (a simulator that writes them recomputes the constants derived from them).
WORLD_FIELDS = ("actuator_gainprm", "actuator_biasprm", "body_mass", "body_inertia", "body_pos")


def world_fields(model: mujoco.MjModel, worlds, seed: int = 0) -> dict[str, np.ndarray]:
    """``{field: [W, …]}``: each of :data:`WORLD_FIELDS` in each world (world w perturbed with seed ``seed + w``;
    world 0 of a nominal list is the model itself), for a simulator that keeps one model per env."""
    out: dict[str, list[np.ndarray]] = {f: [] for f in WORLD_FIELDS}
    for w, p in enumerate(worlds):
        m = copy.copy(model)
        if not p.is_nominal():
            perturb_model(m, p, seed + w)
        for f in WORLD_FIELDS:
            out[f].append(getattr(m, f).copy())
    return {f: np.stack(v) for f, v in out.items()}
