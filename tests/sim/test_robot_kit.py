"""The drummer model (15 PD joints, sticks) and the kit around it."""

import mujoco
import numpy as np
import pytest
from mjlab.entity import Entity

from robot_drummer.music.kit import DRUMS
from robot_drummer.scene_cfg import DEFAULT_POSE, KitCfg
from robot_drummer.sim.ik import solve_tip_ik
from robot_drummer.sim.kit import HEAD_THICKNESS, kit_spec
from robot_drummer.sim.robot import ACTUATED_JOINTS, drummer_entity_cfg, drummer_spec, rest_pose

PAPER_GAINS = {
    "waist_yaw_joint": (100, 2),
    "shoulder_pitch": (90, 2),
    "shoulder_roll": (60, 1),
    "shoulder_yaw": (20, 0.4),
    "elbow": (60, 1),
    "wrist_roll": (20, 0.1),
    "wrist_pitch": (4, 0.2),
    "wrist_yaw": (4, 0.2),
}


@pytest.fixture(scope="module")
def model():
    return drummer_spec().compile()


def test_15_actuated_joints_with_paper_gains():
    ent = Entity(drummer_entity_cfg())
    m = ent.spec.compile()
    assert m.nq == 15 and m.nv == 15 and m.nu == 15  # fixed base, everything else locked
    assert sorted(m.joint(i).name for i in range(m.njnt)) == sorted(ACTUATED_JOINTS)
    for i in range(m.nu):
        joint = m.joint(m.actuator_trnid[i, 0]).name
        key = next(k for k in PAPER_GAINS if k in joint)
        kp, kd = PAPER_GAINS[key]
        assert m.actuator_gainprm[i, 0] == pytest.approx(kp), joint
        assert m.actuator_biasprm[i, 1] == pytest.approx(-kp), joint
        assert m.actuator_biasprm[i, 2] == pytest.approx(-kd), joint
        assert m.actuator_forcerange[i, 1] > 0  # G1 effort limit
        assert m.dof_armature[m.jnt_dofadr[m.actuator_trnid[i, 0]]] > 0


def test_sticks_and_collisions(model):
    for side in ("left", "right"):
        shaft = model.geom(f"{side}_stick_shaft")
        assert 2 * shaft.size[0] == pytest.approx(0.014)
        body = model.body(f"{side}_stick")
        assert body.mass[0] == pytest.approx(0.05, rel=0.01)
    # Only the two stick tips can collide.
    colliding = [model.geom(i).name for i in range(model.ngeom) if model.geom_contype[i] or model.geom_conaffinity[i]]
    assert sorted(colliding) == ["left_stick_tip", "right_stick_tip"]


def _tips_at(model, q: dict) -> tuple[np.ndarray, np.ndarray]:
    d = mujoco.MjData(model)
    for n, v in q.items():
        d.qpos[model.joint(n).qposadr[0]] = v
    mujoco.mj_kinematics(model, d)
    return d.site("left_stick_tip_site").xpos.copy(), d.site("right_stick_tip_site").xpos.copy()


def test_rest_pose_tips_hover_above_snare_and_hihat(model):
    left, right = _tips_at(model, rest_pose())
    heads = KitCfg().heads()
    for tip, drum in ((right, "snare"), (left, "hihat")):
        centre, radius, _ = heads[drum]
        gap = tip[2] - 0.012 - centre[2]  # tip sphere bottom above the head surface
        assert 0.02 < gap < 0.08, (drum, gap)
        assert np.linalg.norm(tip[:2] - centre[:2]) < 0.7 * radius, drum


def test_every_drum_reachable_by_either_arm_with_the_waist_straight(model):
    """Each arm alone (waist at 0) reaches every head from 2 cm into it to 7 cm above it, within limits.

    The waist is shared by both sticks: a kit that needs it turned makes one stick pull the other off.
    """
    from robot_drummer.sim.kit import head_normal

    rest = rest_pose()
    rng = np.random.default_rng(0)
    for side in ("left", "right"):
        joints = tuple(j for j in ACTUATED_JOINTS if j.startswith(side))
        lo, hi = model.jnt_range[[model.joint(j).id for j in joints]].T
        q_rest = np.array([rest[j] for j in joints])
        for drum, (centre, _, tilt) in KitCfg().heads().items():
            for height in (-0.02, 0.07):
                target = centre + head_normal(tilt) * height
                for k in range(8):  # a few starts: DLS IK can stall in a local minimum
                    q_init = q_rest if k == 0 else np.clip(q_rest + rng.normal(0, 0.4, len(q_rest)), lo, hi)
                    res = solve_tip_ik(model, f"{side}_stick_tip_site", target, q_init, joints=joints, max_iters=400)
                    if res.converged:
                        break
                assert res.converged, (side, drum, height, res.error)
                assert np.all(res.qpos >= lo) and np.all(res.qpos <= hi)


def test_kit_keeps_barsky_arrangement():
    heads = KitCfg().heads()
    c = {d: heads[d][0] for d in DRUMS}
    assert c["snare"][1] < 0 < c["hihat"][1]  # snare on the right, hi-hat on the left
    assert c["cymbal1"][2] > c["tom1"][2] > c["snare"][2]
    assert c["tom1"][0] > c["snare"][0]  # toms further away
    assert heads["tom1"][2] > 0 and heads["snare"][2] == 0  # toms tilted


def test_8_m_per_s_tip_cannot_tunnel_through_a_head():
    """A tip-sized sphere shot at 8 m/s onto every head, at the env's 5 ms physics step, makes contact."""
    for drum, (centre, _, _) in KitCfg().heads().items():
        spec = kit_spec()
        ball = spec.worldbody.add_body(name="ball", pos=centre + np.array([0, 0, 0.05]))
        ball.add_freejoint()
        ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.012, 0, 0], contype=2, conaffinity=0, mass=0.05)
        spec.option.timestep = 0.005
        spec.option.gravity = [0, 0, 0]
        m = spec.compile()
        d = mujoco.MjData(m)
        d.qvel[2] = -8.0
        head = m.geom(f"{drum}_head").id
        seen = False
        for _ in range(6):
            mujoco.mj_step(m, d)
            seen |= any({d.contact[i].geom[0], d.contact[i].geom[1]} >= {head} for i in range(d.ncon))
        assert seen, drum
        assert HEAD_THICKNESS + 2 * 0.012 > 8.0 * 0.005


def test_arms_sag_under_gravity_with_the_paper_gains(model):
    """Why episodes start at the rest pose: holding q0, the tips settle well below where q0 puts them."""
    q0_left, q0_right = _tips_at(model, DEFAULT_POSE)
    rest_left, rest_right = _tips_at(model, rest_pose())
    for before, after in ((q0_left, rest_left), (q0_right, rest_right)):
        drop = np.linalg.norm(before - after)
        assert 0.05 < drop < 0.12, drop  # ≈8 cm (docs/training.md)
    rest = rest_pose()
    assert abs(rest["left_wrist_pitch_joint"] - DEFAULT_POSE["left_wrist_pitch_joint"]) > 0.08  # ≈0.12 rad
