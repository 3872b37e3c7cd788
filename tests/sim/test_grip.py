"""The compliant grip (StickCfg.grip): a passive spring-damper pivot per hand that lets the stick rebound."""

import mujoco
import numpy as np
import pytest

from robot_drummer.options.task import TaskOptions
from robot_drummer.scene_cfg import DEFAULT_POSE, DrummerCfg, KitCfg, StickCfg
from robot_drummer.sim.names import ACTUATED_JOINTS, GRIP_JOINTS, ROBOT, TIP_SITES, scoped
from robot_drummer.sim.robot import rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene
from tests.helpers import fake_run_dir

COMPLIANT = DrummerCfg(stick=StickCfg(grip="compliant"))


def test_the_compliant_grip_adds_one_passive_pivot_per_hand_and_no_actuator():
    rigid = compile_scene(DrummerCfg(), KitCfg(), 0.005)
    m = compile_scene(COMPLIANT, KitCfg(), 0.005)
    assert m.nv == rigid.nv + 2 and m.nu == rigid.nu
    for name in GRIP_JOINTS:
        j = m.joint(scoped(ROBOT, name))
        assert m.jnt_stiffness[j.id] == StickCfg().grip_stiffness and m.dof_damping[m.jnt_dofadr[j.id]] > 0
        assert j.id not in m.actuator_trnid[:, 0]
    # The policy's joints and their order are the rigid scene's.
    assert [m.joint(m.actuator_trnid[a, 0]).name for a in actuated_joint_indices(m)[2]] == [
        scoped(ROBOT, j) for j in ACTUATED_JOINTS
    ]


def _tip_heights(drummer: DrummerCfg, press: float = 0.35, steps: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """The right tip's height (m) and its contacts per physics step while the right wrist is commanded
    ``press`` rad down from the default pose and held there (never lifted), from rest."""
    m = compile_scene(drummer, KitCfg(), 0.005)
    d = mujoco.MjData(m)
    qadr, _, act = actuated_joint_indices(m)
    rest = rest_pose(drummer)
    d.qpos[qadr] = [rest[j] for j in ACTUATED_JOINTS]
    cmd = np.array([DEFAULT_POSE[j] for j in ACTUATED_JOINTS])
    d.ctrl[act] = cmd
    for _ in range(200):  # settle at rest
        mujoco.mj_step(m, d)
    cmd[ACTUATED_JOINTS.index("right_wrist_pitch_joint")] += press
    d.ctrl[act] = cmd
    tip = m.site(scoped(ROBOT, TIP_SITES[1])).id
    z, touching = np.zeros(steps), np.zeros(steps, bool)
    for k in range(steps):
        mujoco.mj_step(m, d)
        z[k], touching[k] = d.site_xpos[tip][2], d.ncon > 0
    return z, touching


def test_a_compliant_stick_rebounds_off_the_head_without_a_commanded_lift():
    window = 16  # physics steps (4 control steps) after the first contact, the hand still pressing down
    seen = {}
    for grip in ("rigid", "compliant"):
        z, touching = _tip_heights(DrummerCfg(stick=StickCfg(grip=grip)))
        first = int(np.argmax(touching))
        assert touching.any() and first > 0, grip
        seen[grip] = (z[first : first + window].max() - z[first], touching[first : first + window])
    assert seen["rigid"][1].all()  # the rigid hand holds the tip on the head
    rise, touching = seen["compliant"]
    assert not touching.all() and rise > seen["rigid"][0] + 0.002  # the compliant stick leaves it, by itself


def test_grip_is_a_task_setting_kept_in_run_json():
    from robot_drummer.options.fields import settings

    by_flag = {s.flag: s for s in settings(TaskOptions)}
    assert by_flag["grip"].path == "drummer.stick.grip" and by_flag["grip"].choices == ("rigid", "compliant")
    task = TaskOptions(drummer=COMPLIANT)
    assert TaskOptions.from_dict(task.to_dict()).drummer.stick.grip == "compliant"
    assert TaskOptions.from_dict(TaskOptions().to_dict()).drummer.stick.grip == "rigid"


def test_the_generalist_refuses_another_grip(tmp_path, capsys, monkeypatch):
    from robot_drummer.cli import main

    monkeypatch.chdir(tmp_path)
    for command in ("play", "evaluate"):
        assert main([command, "--policy", "generalist", "--song", "builtin:rock-beat", "--grip", "compliant"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--grip compliant: a trained policy plays with the grip" in err[0], command
        assert err[0].endswith("(rigid, the generalist's run.json)"), err[0]
        assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("trained", "given"), [("rigid", "compliant"), ("compliant", "rigid")], ids=["rigid-run", "compliant-run"]
)
def test_a_run_refuses_a_grip_it_was_not_trained_with(tmp_path, capsys, trained, given):
    from robot_drummer.cli import main

    run = fake_run_dir(tmp_path / "run", trained)
    for argv in (
        ["view", str(run), "--viewer", "web"],
        ["evaluate", str(run)],
        ["play", str(run), "--out", str(tmp_path / "out")],
    ):
        assert main([*argv, "--grip", given]) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"--grip {given}: a trained policy plays with the grip it was trained with" in err[0]
        assert err[0].endswith(f"({trained}, {run / 'run.json'})"), err[0]
    assert not (tmp_path / "out").exists()
    # Several runs: the one with the other grip is named.
    other = fake_run_dir(tmp_path / "other", given)
    assert main(["evaluate", str(other), str(run), "--grip", given]) == 2
    assert capsys.readouterr().err.strip().endswith(f"({trained}, {run / 'run.json'})")
