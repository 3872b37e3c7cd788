"""The drumming scene: drummer + kit + hit sensor, and its physics options.

One place builds the scene for every consumer — the mjlab env config, the
planner (IK, lead calibration) and the native MuJoCo rollouts — so they all
simulate the same compiled model.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robot_drummer.scene_cfg import DrummerCfg, KitCfg
from robot_drummer.sim.cache import cached_model, source_file
from robot_drummer.sim.kit import kit_entity_cfg
from robot_drummer.sim.names import KIT, ROBOT, scoped
from robot_drummer.sim.robot import ACTUATED_JOINTS, drummer_entity_cfg

if TYPE_CHECKING:
    from mjlab.scene import SceneCfg
    from mjlab.sim import MujocoCfg

# Solver effort per physics step: contacts here are point-on-plane presses
# with condim 1, which converge in a handful of iterations.
SOLVER_ITERATIONS = 10
LINESEARCH_ITERATIONS = 20


def drumming_scene_cfg(
    drummer: DrummerCfg,
    kit: KitCfg,
    force_threshold: float,
    decimation: int,
    num_envs: int = 1,
    full_kit: bool = False,
) -> SceneCfg:
    """mjlab SceneCfg of ``num_envs`` drummers, each with a kit and a hit sensor (``full_kit``: the legs
    actuated, the pedals and their hit sensor, :mod:`robot_drummer.sim.pedals`)."""
    import mjlab  # noqa: F401 -- first: mjlab's __init__ loads this project's task entry point
    from mjlab.scene import SceneCfg

    from robot_drummer.sim.sensors import DrumHitSensorCfg, PedalHitSensorCfg

    sensors: tuple = (DrumHitSensorCfg(force_threshold=force_threshold, decimation=decimation),)
    if full_kit:
        sensors += (PedalHitSensorCfg(force_threshold=force_threshold, decimation=decimation),)
    return SceneCfg(
        num_envs=num_envs,
        env_spacing=3.0,
        terrain=None,
        entities={ROBOT: drummer_entity_cfg(drummer, full_kit), KIT: kit_entity_cfg(kit, full_kit)},
        sensors=sensors,
    )


def mujoco_cfg(physics_dt: float) -> MujocoCfg:
    """Physics options of the scene (applied by mjlab, and by :func:`compile_scene`)."""
    from mjlab.sim import MujocoCfg

    return MujocoCfg(timestep=physics_dt, iterations=SOLVER_ITERATIONS, ls_iterations=LINESEARCH_ITERATIONS)


def compile_scene(
    drummer: DrummerCfg,
    kit: KitCfg,
    physics_dt: float,
    force_threshold: float = 5.0,
    decimation: int = 4,
    spec_fn: Callable[[mujoco.MjSpec], None] | None = None,
    full_kit: bool = False,
) -> mujoco.MjModel:
    """The plain-MuJoCo model of one drummer's scene, with the env's physics options.

    ``spec_fn`` edits the scene's MjSpec before it compiles (the native backend adds read-only sensors).
    mjlab compiles it (its entities and sensors); the model is cached on disk
    (:mod:`robot_drummer.sim.cache`), so a process that finds it there loads no mjlab.
    """
    key = (drummer, kit, physics_dt, force_threshold, decimation, spec_fn, full_kit)

    def build() -> mujoco.MjModel:
        from mjlab.scene import Scene

        cfg = drumming_scene_cfg(drummer, kit, force_threshold, decimation, full_kit=full_kit)
        cfg.spec_fn = spec_fn
        model = Scene(cfg, "cpu").compile()
        mujoco_cfg(physics_dt).apply(model)
        return model

    return cached_model(key, build, source_file(spec_fn))


def actuated_joint_indices(
    model: mujoco.MjModel, joints: tuple[str, ...] = ACTUATED_JOINTS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(qpos address, dof address, actuator id) of each of ``joints`` (the robot's), in that order."""
    jid = [model.joint(scoped(ROBOT, j)).id for j in joints]
    qadr = np.array([model.jnt_qposadr[j] for j in jid])
    dadr = np.array([model.jnt_dofadr[j] for j in jid])
    act = np.array([next(a for a in range(model.nu) if model.actuator_trnid[a, 0] == j) for j in jid])
    return qadr, dadr, act
