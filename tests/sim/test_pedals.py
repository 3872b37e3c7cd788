"""The full kit's scene: legs, pedals and their hits (plain MuJoCo, the native backend's physics)."""

import mujoco
import numpy as np
import pytest

from robot_drummer.music.kit import PEDALS
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.feet import ANKLE, FeetParams, FootSim
from robot_drummer.scene_cfg import DrummerCfg, KitCfg
from robot_drummer.sim.names import KIT, ROBOT, scoped
from robot_drummer.sim.pedals import STOP_ANGLE, hihat_closed, striker_geom_name
from robot_drummer.sim.robot import ACTUATED_JOINTS, FOOT_GEOMS, LEG_JOINTS, rest_pose
from robot_drummer.sim.scene import compile_scene

KICK, CHICK = PEDALS.index("kick"), PEDALS.index("hihat_pedal")


@pytest.fixture(scope="module")
def cfg():
    return TaskOptions(drum_kit="full").planner_cfg()


def test_full_scene_adds_legs_and_pedals_only():
    paper = compile_scene(DrummerCfg(), KitCfg(), 0.005)
    full = compile_scene(DrummerCfg(), KitCfg(), 0.005, full_kit=True)
    assert paper.nu == len(ACTUATED_JOINTS) and full.nu == len(ACTUATED_JOINTS) + len(LEG_JOINTS)
    assert full.nq == paper.nq + len(LEG_JOINTS) + len(PEDALS)  # + one hinge per pedal
    for g in (striker_geom_name(p) for p in PEDALS):
        assert mujoco.mj_name2id(paper, mujoco.mjtObj.mjOBJ_GEOM, scoped(KIT, g)) == -1
    # The arms and stick drums are the paper's: same bodies at the same place.
    for name in ("snare", "hihat", "cymbal2"):
        assert np.allclose(paper.body(scoped(KIT, name)).pos, full.body(scoped(KIT, name)).pos)
    assert np.allclose(paper.opt.timestep, full.opt.timestep)


def test_rest_pose_balances_the_legs_where_the_feet_rest_on_the_footboards(cfg):
    rest = rest_pose(cfg.drummer, legs=True)
    assert rest["right_ankle_pitch_joint"] == pytest.approx(-0.50, abs=0.02)
    assert rest["right_hip_pitch_joint"] == pytest.approx(-0.35, abs=0.02)
    sim = FootSim(cfg)
    for _ in range(25):  # half a second at rest: no kick, no chick, the hi-hat open
        assert not sim.advance(sim.pose).any()
    contacts = {(sim.model.geom(c.geom1).name, sim.model.geom(c.geom2).name) for c in sim.data.contact[: sim.data.ncon]}
    for foot, pedal in zip(FOOT_GEOMS, ("hihat_pedal", "kick"), strict=True):
        assert (scoped(ROBOT, foot), scoped(KIT, f"{pedal}_footboard")) in contacts
    assert not sim.closed(sim.data)


def _press(sim, pedal, amp, steps):
    q = sim.pose.copy()
    q[ANKLE[pedal]] += amp
    return np.array([sim.advance(q) for _ in range(steps)])


@pytest.mark.slow
def test_a_kick_press_is_one_beater_hit_and_louder_when_harder(cfg):
    peaks = []
    for amp in (0.3, 0.5):
        sim = FootSim(cfg)
        onsets = _press(sim, "kick", amp, 8)
        assert onsets[:, KICK].sum() == 1 and not onsets[:, CHICK].any()
        peaks.append(sim.hits.peak[0, 0, KICK])
        assert not _press(sim, "kick", 0.0, 10).any()  # the release is no hit
    assert peaks[1] > 2 * peaks[0]


@pytest.mark.slow
def test_hihat_gentle_hold_closes_without_a_chick_and_a_hard_press_chicks(cfg):
    sim = FootSim(cfg)
    onsets = _press(sim, "hihat_pedal", FeetParams().hihat_hold, 12)
    assert not onsets.any() and sim.closed(sim.data)
    sim = FootSim(cfg)
    onsets = _press(sim, "hihat_pedal", 0.55, 8)
    assert onsets[:, CHICK].sum() == 1 and sim.closed(sim.data)
    assert hihat_closed(STOP_ANGLE) and not hihat_closed(0.0)
