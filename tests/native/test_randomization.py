"""Domain randomization in training (``train --randomize``): each episode in a world of its own."""

import numpy as np
import pytest
import torch

from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativeTrainEnv
from robot_drummer.options.perturb import NUM_WORLDS, RANDOMIZATION_SPAN, Perturbation, draw_worlds, randomized_world
from robot_drummer.options.task import TaskOptions
from robot_drummer.sim.names import KIT, scoped


def _env(randomize=1.0, seed=3, num_envs=16, latency=1):
    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(num_envs=num_envs, randomize=randomize, randomize_latency=latency)
    return NativeTrainEnv(chain, task, seed=seed)


def test_a_randomized_world_stays_within_its_span_and_scale_zero_is_nominal():
    rng = np.random.default_rng(0)
    assert randomized_world(0.0, rng) == Perturbation()
    worlds = [randomized_world(1.0, rng, max_latency=1) for _ in range(200)]
    a = np.array([w.actuator_strength for w in worlds])
    assert a.min() >= 0.85 and a.max() <= 1.15 and a.min() < 0.9 and a.max() > 1.1
    assert {w.action_latency for w in worlds} == {0, 1}
    assert {randomized_world(1.0, rng).action_latency for _ in range(50)} == {0}
    assert {randomized_world(0.0, rng, max_latency=2).action_latency for _ in range(100)} == {0, 1, 2}
    for field in ("kit_shift_m", "observation_noise"):
        v = np.array([getattr(w, field) for w in worlds])
        assert v.min() >= 0 and v.max() <= RANDOMIZATION_SPAN[field] and v.max() > 0.8 * RANDOMIZATION_SPAN[field]


@pytest.mark.slow
def test_each_world_has_its_own_model_the_nominal_one_untouched_and_the_same_seed_the_same_worlds():
    env, same, nominal = _env(), _env(), _env(randomize=0.0, latency=0)
    try:
        assert len(env.worlds) == NUM_WORLDS + 1 and env.worlds[0] == Perturbation()
        assert set(env.latency.tolist()) == {0, 1} and set(nominal.latency.tolist()) == {0}
        base = nominal.sim.models[0]
        assert len(nominal.sim.models) == 1
        np.testing.assert_array_equal(env.sim.models[0].actuator_gainprm, base.actuator_gainprm)
        np.testing.assert_array_equal(env.sim.models[0].body_pos, base.body_pos)
        drum = base.body(scoped(KIT, "snare")).id
        for w, m in zip(env.worlds[1:], env.sim.models[1:], strict=True):
            np.testing.assert_allclose(m.actuator_gainprm[:, 0], w.actuator_strength * base.actuator_gainprm[:, 0])
            np.testing.assert_allclose(np.linalg.norm(m.body_pos[drum] - base.body_pos[drum]), w.kit_shift_m)
        np.testing.assert_allclose(env.sim.env_drums()[:, 0], env.sim.world_drums[env.sim.world, 0])
        assert len(set(env.sim.world.tolist())) > 4  # the envs play in many worlds
        assert env.worlds == same.worlds and np.array_equal(env.sim.world, same.sim.world)
        assert draw_worlds(1.0, np.random.default_rng(4), 1) != env.worlds  # another seed, other worlds
        assert draw_worlds(1.0, np.random.default_rng(3), 1) == env.worlds  # the env's seed, its worlds
    finally:
        for e in (env, same, nominal):
            e.close()


@pytest.mark.slow
def test_a_world_with_latency_sends_the_previous_action_and_noise_reaches_only_what_the_robot_senses():
    env = _env()
    try:
        env.latency[:] = 1  # every world one step late
        env.sent = torch.zeros(2, *env.sent[0].shape)
        env.noise_std[:] = 0.1
        a1, a2 = torch.full((16, 15), 0.2), torch.full((16, 15), -0.1)
        env.step(a1)
        env.step(a2)
        q_d = env.sim._ctrl[:, 0, env.sim.act]
        np.testing.assert_allclose(q_d, np.broadcast_to(0.2 * env.scale + env.offset.numpy(), q_d.shape), atol=1e-6)
        values = env.term_values()
        assert not torch.allclose(
            values["joint_pos"],
            (torch.from_numpy(env.sim.joint_pos) - torch.from_numpy(env.sim.q_rest)).float(),
            atol=1e-3,
        )
        torch.testing.assert_close(values["contact_goals"], env.song.command.float())
    finally:
        env.close()
