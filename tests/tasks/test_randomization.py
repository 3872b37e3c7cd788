"""Domain randomization on mjlab: each reset env's model rows are its world's, drawn as on the native backend."""

import mujoco
import numpy as np
import pytest
import torch

from robot_drummer.functional import mdp as F
from robot_drummer.music.song import load_song
from robot_drummer.options.perturb import NUM_WORLDS, draw_worlds
from robot_drummer.options.task import TaskOptions
from robot_drummer.runs import make_env
from robot_drummer.sim.names import ACTUATED_JOINTS, KIT, scoped
from robot_drummer.tasks.drumming import mdp
from robot_drummer.tasks.drumming.drumming_env_cfg import make_drumming_env_cfg

CHAIN = load_song("builtin:rock-beat").chain


@pytest.mark.slow
def test_each_env_simulates_its_worlds_motors_kit_and_sticks_and_senses_its_noise():
    task = TaskOptions(num_envs=6, randomize=1.0)
    env = make_env(CHAIN, task, "cpu", seed=2).unwrapped
    try:
        term = mdp.world_term(env)
        worlds = draw_worlds(1.0, np.random.default_rng(2))
        assert len(worlds) == NUM_WORLDS + 1
        np.testing.assert_allclose(term.world_noise.numpy(), [w.observation_noise for w in worlds], rtol=1e-6)
        env.reset()
        nominal = env.sim.mj_model
        snare = nominal.body(scoped(KIT, "snare")).id
        model = env.sim.model
        d = mujoco.MjData(nominal)
        mujoco.mj_kinematics(nominal, d)
        simulated = env.sim.data.xpos[:, snare].cpu().numpy()  # where each env's snare is, after the reset
        for i, w in enumerate(term.world.tolist()):
            gain = model.actuator_gainprm[i, :, 0].cpu().numpy()
            np.testing.assert_allclose(gain, worlds[w].actuator_strength * nominal.actuator_gainprm[:, 0], rtol=1e-5)
            shift = np.linalg.norm(model.body_pos[i, snare].cpu().numpy() - nominal.body_pos[snare])
            np.testing.assert_allclose(shift, worlds[w].kit_shift_m, atol=1e-6)
            np.testing.assert_allclose(np.linalg.norm(simulated[i] - d.xpos[snare]), worlds[w].kit_shift_m, atol=1e-6)
        assert len(set(term.world.tolist())) > 1
        # The sensed observation rows carry the world's noise (the table's noisy param), the others none.
        obs = env.observation_manager
        joints = obs.get_term_cfg("actor", "joint_pos")
        goals = obs.get_term_cfg("actor", "contact_goals")
        assert joints.params["noisy"] and "noisy" not in goals.params
        clean = joints.func(env, **(joints.params | {"noisy": False}))
        term.noise_std[:] = 0.1
        assert (joints.func(env, **joints.params) - clean).abs().max() > 0.01
        torch.testing.assert_close(goals.func(env, **goals.params), goals.func(env, **goals.params))
        term.noise_std[:] = 0.0
        torch.testing.assert_close(joints.func(env, **joints.params), clean)
    finally:
        env.close()


def test_a_play_env_and_an_unrandomized_one_have_no_randomization_and_no_latency():
    assert mdp.RANDOMIZE_EVENT not in make_drumming_env_cfg(CHAIN, TaskOptions()).events
    assert mdp.RANDOMIZE_EVENT not in make_drumming_env_cfg(CHAIN, TaskOptions(randomize=1.0), play=True).events
    late = TaskOptions(randomize=1.0, randomize_latency=2)
    assert make_drumming_env_cfg(CHAIN, late).actions[mdp.ACTION_NAME].max_latency == 2
    assert make_drumming_env_cfg(CHAIN, late, play=True).actions[mdp.ACTION_NAME].max_latency == 0


@pytest.mark.slow
@pytest.mark.parametrize("guidance", ["none", "residual"])
def test_on_mjlab_a_latency_of_k_steps_delays_the_whole_action_by_exactly_k(guidance):
    """As the native env (tests/native/test_history.py): the motors get the targets of k steps ago, the
    start pose until the first action arrives; each env's latency is its world's."""
    task = TaskOptions(num_envs=3, randomize=1.0, randomize_latency=2, guidance=guidance)
    env = make_env(CHAIN, task, "cpu", seed=2).unwrapped
    try:
        term = mdp.world_term(env)
        worlds = draw_worlds(1.0, np.random.default_rng(2), 2)
        assert {w.action_latency for w in worlds} == {0, 1, 2}
        np.testing.assert_array_equal(term.world_latency.numpy(), [w.action_latency for w in worlds])
        action = env.action_manager.get_term(mdp.ACTION_NAME)
        robot = env.scene["robot"]
        offset = torch.tensor([task.drummer.default_pose[j] for j in ACTUATED_JOINTS])
        for k in (1, 2):
            env.reset()
            term.latency[:] = k
            start = robot.data.joint_pos[:, action.target_ids].clone()
            wanted = []
            for _ in range(5):
                a = torch.rand(3, 15) * 2 - 1
                if guidance == "residual":  # the planner's action of this step, corrected
                    a_applied = F.residual_action(action.planner_action(), a, task.residual_scale)
                else:
                    a_applied = a
                wanted.append(a_applied * task.action_scale + offset)  # q_d = β·a + q0, computed here
                env.step(a)
                got = robot.data.joint_pos_target[:, action.target_ids]
                t = len(wanted) - 1
                torch.testing.assert_close(got, wanted[t - k] if t >= k else start, atol=1e-5, rtol=0)
    finally:
        env.close()
