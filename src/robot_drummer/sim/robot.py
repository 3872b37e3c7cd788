"""The drummer: mjlab's Unitree G1 with a fixed base, 15 actuated joints and two sticks.

MjSpec edits on the asset-zoo G1 (``mjlab.asset_zoo.robots.unitree_g1``):

* the free joint is removed and the pelvis is welded at standing height;
* legs and waist roll/pitch joints are deleted, which locks those bodies at
  their zero pose (the robot only drums with the upper body);
* every robot geom stops colliding (contype = conaffinity = 0): only the stick
  tips touch anything, and only the drum heads (see ``sim/kit.py``);
* a 0.40 m, ≈14 mm, 50 g drumstick is mounted in each hand, with a collision
  sphere and a site at its tip: rigidly (the paper), or with ``StickCfg.grip``
  "compliant" on a passive spring-damper pivot (``GRIP_JOINTS``) and a lively
  tip contact, so it rebounds off a head.

The 15 joints are PD position-controlled with the paper's gains (appendix
table "PD Controller Parameters"); effort limits and armature come from the
G1 motor constants. No gravity compensation is used: the stiff gains hold the
arms (the paper's remedy for sagging arms).
"""

from __future__ import annotations

import re
from types import ModuleType
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robot_drummer.scene_cfg import DrummerCfg, PDGains, StickCfg
from robot_drummer.sim.cache import cached_json

if TYPE_CHECKING:
    from mjlab.actuator import BuiltinPositionActuatorCfg
    from mjlab.entity import EntityCfg
from robot_drummer.sim.names import ACTUATED_JOINTS, GRIP_JOINTS, LEG_JOINTS, STICKS, TIP_GEOMS, TIP_SITES

# Bits: stick tips collide only with drum heads (contype 2 vs conaffinity 2).
TIP_CONTYPE = 2
DRUM_CONAFFINITY = 2

# Feet touch only the pedals' footboards (contype 4 vs conaffinity 4).
FOOT_CONTYPE = 4
PEDAL_CONAFFINITY = 4
FOOT_GEOMS = ("left_foot_ball", "right_foot_ball")
# The ball of the foot (ankle-roll link frame): where it presses a footboard. A capsule across the
# foot: two contact points on a footboard, not the seven of the G1's own sole capsules.
FOOT_BALL_POS = (0.10, 0.0, -0.027)
FOOT_BALL_RADIUS = 0.012
FOOT_BALL_HALF_WIDTH = 0.03


PELVIS_HEIGHT = 0.793


def _add_stick(spec: mujoco.MjSpec, side: str, cfg: StickCfg) -> None:
    hand = spec.body(f"{side}_wrist_yaw_link")
    d = np.asarray(cfg.direction, dtype=float)
    d /= np.linalg.norm(d)
    grip = np.asarray(cfg.grip_pos, dtype=float)
    butt = grip - d * cfg.grip_from_butt
    tip = butt + d * cfg.length
    stick = hand.add_body(name=f"{side}_stick")
    if cfg.compliant:
        _add_grip(stick, side, cfg, grip)
    shaft_len = cfg.length - cfg.tip_radius
    volume = np.pi * cfg.radius**2 * shaft_len + 4 / 3 * np.pi * cfg.radius**3
    stick.add_geom(
        name=f"{side}_stick_shaft",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=np.concatenate([butt, tip - d * cfg.tip_radius]),
        size=[cfg.radius, 0, 0],
        density=cfg.mass / volume,
        contype=0,
        conaffinity=0,
        group=1,
        rgba=[0.85, 0.7, 0.45, 1.0],
    )
    stick.add_geom(
        name=TIP_GEOMS[STICKS.index(side)],
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=tip,
        size=[cfg.tip_radius, 0, 0],
        density=0.0,  # its mass is part of the shaft's 50 g
        contype=TIP_CONTYPE,
        conaffinity=0,
        condim=1,
        group=1,
        rgba=[0.95, 0.9, 0.8, 1.0],
        # The compliant stick's lively contact: with the higher priority its solref is the pair's own.
        **({"priority": 1, "solref": list(cfg.rebound_solref)} if cfg.compliant else {}),
    )
    stick.add_site(name=TIP_SITES[STICKS.index(side)], pos=tip, size=[0.005, 0, 0])


def _add_grip(stick: mujoco.MjsBody, side: str, cfg: StickCfg, grip: np.ndarray) -> None:
    """The compliant grip's passive pivot: a hinge about the hand's pitch axis at the palm, a spring-damper
    that holds the stick in its rigid pose (``springref`` 0) and lets it swing back up off a head."""
    stick.add_joint(
        name=GRIP_JOINTS[STICKS.index(side)],
        type=mujoco.mjtJoint.mjJNT_HINGE,
        pos=grip,
        axis=[0.0, 1.0, 0.0],
        stiffness=cfg.grip_stiffness,
        springref=0.0,
        damping=cfg.grip_damping,
        range=[-cfg.grip_range, cfg.grip_range],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )


def _add_foot(spec: mujoco.MjSpec, side: str) -> None:
    spec.body(f"{side}_ankle_roll_link").add_geom(
        name=FOOT_GEOMS[STICKS.index(side)],
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        pos=FOOT_BALL_POS,
        quat=[np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0],  # the capsule's axis along y
        size=[FOOT_BALL_RADIUS, FOOT_BALL_HALF_WIDTH, 0],
        density=0.0,  # the foot's mass is the G1's
        contype=FOOT_CONTYPE,
        conaffinity=0,
        condim=1,
        group=3,
    )


def mjlab_g1() -> ModuleType:
    """mjlab's G1 (its MJCF and motor configs), imported when a scene is first built: a process that
    finds its scene in the cache (:func:`robot_drummer.sim.scene.compile_scene`) never loads mjlab."""
    import mjlab  # noqa: F401 -- first: mjlab's __init__ loads this project's task entry point
    from mjlab.asset_zoo.robots.unitree_g1 import g1_constants

    return g1_constants


def drummer_spec(stick: StickCfg = StickCfg(), legs: bool = False) -> mujoco.MjSpec:
    """MjSpec of the fixed-base, 15-joint G1 with sticks (``legs``: + LEG_JOINTS and the balls of the feet)."""
    spec = mjlab_g1().get_spec()
    keep = set(ACTUATED_JOINTS) | (set(LEG_JOINTS) if legs else set())
    for j in list(spec.joints):
        if j.name not in keep:
            spec.delete(j)
    for s in list(spec.sensors):
        spec.delete(s)  # IMU sensors of the walking robot are of no use here
    for k in list(spec.keys):
        spec.delete(k)
    for g in spec.geoms:
        g.contype = 0
        g.conaffinity = 0
    spec.body("pelvis").pos = [0.0, 0.0, PELVIS_HEIGHT]
    for side in STICKS:
        _add_stick(spec, side, stick)
        if legs:
            _add_foot(spec, side)
    return spec


def actuator_cfgs(gains: PDGains = PDGains(), legs: bool = False) -> tuple[BuiltinPositionActuatorCfg, ...]:
    """One PD actuator config per joint, with the G1 motor's effort limit and armature; the legs' (``legs``)
    with the G1 config's own PD gains (the paper has none for them)."""
    from mjlab.actuator import BuiltinPositionActuatorCfg

    motor_of: dict[str, BuiltinPositionActuatorCfg] = {}
    for act in mjlab_g1().G1_ARTICULATION.actuators:
        if not isinstance(act, BuiltinPositionActuatorCfg):  # mjlab types the tuple as the base ActuatorCfg
            raise TypeError(f"G1 actuator {act.target_names_expr} is a {type(act).__name__}, not a position actuator")
        for expr in act.target_names_expr:
            motor_of[expr] = act
    cfgs = []
    for name in ACTUATED_JOINTS + (LEG_JOINTS if legs else ()):
        motor = next(a for expr, a in motor_of.items() if re.fullmatch(expr, name))
        kp, kd = leg_gains(name) if name in LEG_JOINTS else gains.for_joint(name)
        cfgs.append(
            BuiltinPositionActuatorCfg(
                target_names_expr=(name,),
                stiffness=kp,
                damping=kd,
                effort_limit=motor.effort_limit,
                armature=motor.armature,
            )
        )
    return tuple(cfgs)


def drummer_entity_cfg(cfg: DrummerCfg | None = None, legs: bool = False) -> EntityCfg:
    """mjlab EntityCfg of the drummer (fixed base, 15 PD joints, sticks; ``legs``: + the 6 LEG_JOINTS).

    The initial state is the gravity rest pose of ``default_pose``; actions are
    offsets from ``default_pose`` itself (q_d = β·a + q0), set in the env config.
    """
    from mjlab.entity import EntityArticulationInfoCfg, EntityCfg

    cfg = cfg or DrummerCfg()
    stick = cfg.stick
    return EntityCfg(
        spec_fn=lambda: drummer_spec(stick, legs),
        articulation=EntityArticulationInfoCfg(
            actuators=actuator_cfgs(cfg.gains, legs), soft_joint_pos_limit_factor=0.95
        ),
        init_state=EntityCfg.InitialStateCfg(
            pos=(0.0, 0.0, 0.0),  # the spec already puts the pelvis at PELVIS_HEIGHT
            joint_pos=rest_pose(cfg, legs=legs),  # start at rest, not sagging onto the drums
            joint_vel={".*": 0.0},
        ),
        sort_actuators=True,
    )


def leg_gains(name: str) -> tuple[float, float]:
    """(Kp, Kd) of a leg joint: the G1 config's (mjlab's asset zoo)."""
    from mjlab.actuator import BuiltinPositionActuatorCfg

    motor = next(
        a
        for a in mjlab_g1().G1_ARTICULATION.actuators
        if isinstance(a, BuiltinPositionActuatorCfg) and any(re.fullmatch(e, name) for e in a.target_names_expr)
    )
    return motor.stiffness, motor.damping


def rest_pose(cfg: DrummerCfg | None = None, iterations: int = 100, legs: bool = False) -> dict[str, float]:
    """Joint angles where the PD controller holding ``default_pose`` balances gravity.

    With the paper's gains the arms sag visibly under gravity (≈0.12 rad at the
    wrists), so episodes start in this equilibrium rather than in the commanded
    pose — otherwise every reset would drop the sticks onto the drums. Solved by
    the fixed point q = q0 − τ_gravity(q) / Kp on the plain MuJoCo model. Cached on disk
    (:mod:`robot_drummer.sim.cache`).
    """
    cfg = cfg or DrummerCfg()
    return cached_json("rest_pose", (cfg, iterations, legs), lambda: _solve_rest_pose(cfg, iterations, legs))


def _solve_rest_pose(cfg: DrummerCfg, iterations: int, legs: bool) -> dict[str, float]:
    model = drummer_spec(cfg.stick, legs).compile()
    data = mujoco.MjData(model)
    joints = ACTUATED_JOINTS + (LEG_JOINTS if legs else ())
    adr = np.array([model.joint(j).qposadr[0] for j in joints])
    dof = np.array([model.joint(j).dofadr[0] for j in joints])
    q0 = np.array([(cfg.default_pose | cfg.leg_pose)[j] for j in joints])
    kp = np.array([(leg_gains(j) if j in LEG_JOINTS else cfg.gains.for_joint(j))[0] for j in joints])
    q = q0.copy()
    for _ in range(iterations):
        data.qpos[adr] = q
        mujoco.mj_forward(model, data)
        q = 0.5 * q + 0.5 * (q0 - data.qfrc_bias[dof] / kp)
    return {j: float(v) for j, v in zip(joints, q, strict=True)}
