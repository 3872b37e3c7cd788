"""Perturbed worlds (``evaluate --perturb``): the model edits, the action latency, the suite on the CLI."""

import json

import numpy as np
import pytest

from robot_drummer.cli import main
from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.kit import DRUMS
from robot_drummer.music.song import load_song
from robot_drummer.options.evaluate import baseline_task
from robot_drummer.options.perturb import ALL_TOGETHER, SUITES, Perturbation
from robot_drummer.options.task import TaskOptions
from robot_drummer.sim.names import KIT, ROBOT, scoped
from robot_drummer.sim.perturb import perturb_model
from robot_drummer.sim.scene import compile_scene


def _model():
    t = TaskOptions()
    return compile_scene(t.drummer, t.kit, t.physics_dt, t.force_threshold, t.decimation)


def test_perturb_model_scales_motors_damping_sticks_and_moves_every_drum_by_the_distance():
    nominal, m = _model(), _model()
    perturb_model(m, ALL_TOGETHER, seed=3)
    s, d = ALL_TOGETHER.actuator_strength, ALL_TOGETHER.joint_damping
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], s * nominal.actuator_gainprm[:, 0])
    np.testing.assert_allclose(m.actuator_biasprm[:, 1], s * nominal.actuator_biasprm[:, 1])
    np.testing.assert_allclose(m.actuator_biasprm[:, 2], s * d * nominal.actuator_biasprm[:, 2])
    for stick in ("left", "right"):
        b = m.body(scoped(ROBOT, f"{stick}_stick")).id
        assert m.body_mass[b] == nominal.body_mass[b] * ALL_TOGETHER.stick_mass
    shifts = [np.linalg.norm(m.body_pos[m.body(scoped(KIT, x)).id] - nominal.body_pos[m.body(scoped(KIT, x)).id])
              for x in DRUMS]  # fmt: skip
    np.testing.assert_allclose(shifts, ALL_TOGETHER.kit_shift_m)
    same = _model()
    perturb_model(same, Perturbation(), seed=3)  # the nominal world changes nothing
    np.testing.assert_array_equal(same.actuator_gainprm, nominal.actuator_gainprm)
    np.testing.assert_array_equal(same.body_pos, nominal.body_pos)


@pytest.mark.slow
def test_one_step_of_latency_plays_the_planners_performance_one_step_late():
    chain = load_song("builtin:rock-beat").chain
    task = baseline_task()
    hits = {}
    for name, p in (("nominal", None), ("late", Perturbation(action_latency=1))):
        ro = rollout(chain, task, "planner", num_rollouts=1, perturbation=p)
        hits[name] = ro.executed(0)
    assert hits["nominal"].sum() > 20
    np.testing.assert_array_equal(hits["late"][1:], hits["nominal"][:-1])


@pytest.mark.slow
def test_evaluate_perturb_prints_and_records_every_world_of_the_suite(tmp_path, capsys):
    out = tmp_path / "p.json"
    argv = ["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "1", "--perturb"]
    assert main([*argv, "robustness", "--seed", "5", "--json", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    rep = json.loads(out.read_text())
    assert rep["perturb"] == {"suite": "robustness", "seed": 5, "rollouts": 1}
    names = [name for name, _ in SUITES["robustness"]]
    assert [r["perturbation"] for r in rep["rows"]] == names
    assert (
        rep["rows"][0]["settings"] == Perturbation().to_dict() and rep["rows"][-1]["settings"] == ALL_TOGETHER.to_dict()
    )
    assert all(name in printed for name in names) and all(r["f1"] == 0.0 for r in rep["rows"])  # zero: no hits


@pytest.mark.slow
def test_a_perturbed_world_is_reproducible_by_its_seed():
    p = Perturbation(kit_shift_m=0.015)
    a, b, c = _model(), _model(), _model()
    perturb_model(a, p, seed=7)
    perturb_model(b, p, seed=7)
    perturb_model(c, p, seed=8)
    np.testing.assert_array_equal(a.body_pos, b.body_pos)
    assert not np.array_equal(a.body_pos, c.body_pos)


@pytest.mark.slow
def test_latency_delays_a_residual_runs_whole_action_not_only_its_correction():
    """With one step of latency the motors get the previous step's planner action plus correction."""
    import torch

    from robot_drummer.mdp.episode import plan_for_env
    from robot_drummer.native.env import NativePlayEnv

    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(guidance="residual")
    plan = plan_for_env(chain, task, play=True)
    envs = {
        "now": NativePlayEnv(chain, task, 1, nthread=1, plan=plan),
        "late": NativePlayEnv(chain, task, 1, nthread=1, plan=plan, perturbation=Perturbation(action_latency=1)),
    }
    try:
        ctrl = {}
        for name, env in envs.items():
            env.reset()
            ctrl[name] = []
            for _ in range(40):
                env.step(torch.zeros(1, 15))  # no correction: the planner's action
                ctrl[name].append(env.sim._ctrl[0, 0, env.sim.act].copy())
        now, late = np.array(ctrl["now"]), np.array(ctrl["late"])
        assert np.abs(np.diff(now, axis=0)).max() > 0  # the planner moves
        np.testing.assert_array_equal(late[1:], now[:-1])
    finally:
        for env in envs.values():
            env.close()
