"""Latency that can be observed: ``--history K`` shows the joint positions and actions of the last K steps,
and a world's action latency of k steps delays the whole action by exactly k.

The history is mjlab's term history (oldest first; after a reset every slot holds the first value); the
lockstep test (tests/native/test_equivalence.py) checks both backends give the same observation with it.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robot_drummer.mdp.terms import TERMS
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativeTrainEnv
from robot_drummer.options.task import TaskOptions

CHAIN = load_song("builtin:rock-beat").chain
J = 15


def _slices(task: TaskOptions) -> dict[str, slice]:
    out, start = {}, 0
    for name in TERMS.observation_terms(task):
        w = TERMS.observation(name).width(task)
        out[name] = slice(start, start + w)
        start += w
    return out


def test_the_history_widens_exactly_the_joint_positions_and_the_last_action():
    plain, hist = TaskOptions(), TaskOptions(history_steps=2)
    widths = {n: TERMS.observation(n).width(plain) for n in TERMS.observation_terms(plain)}
    widths3 = {n: TERMS.observation(n).width(hist) for n in TERMS.observation_terms(hist)}
    assert widths3 == {**widths, "joint_pos": 3 * J, "last_action": 3 * J}
    guided = TaskOptions(history_steps=2, guidance="residual", plan_lead=1)  # + the planner's targets, the lead
    got = {n: TERMS.observation(n).width(guided) for n in TERMS.observation_terms(guided)}
    assert got == {**widths, "joint_pos": 3 * J, "last_action": 3 * (J + 1), "planner_targets": 3 * 2 * J}


@pytest.mark.slow
def test_history_holds_the_last_k_values_oldest_first_and_a_reset_env_backfills():
    task = TaskOptions(num_envs=4, history_steps=2)
    env = NativeTrainEnv(CHAIN, task, seed=1)
    try:
        sl = _slices(task)
        obs = env.get_observations()["actor"]
        assert obs.shape[1] == sum(s.stop - s.start for s in sl.values())
        acts = obs[:, sl["last_action"]].view(4, 3, J)
        assert torch.equal(acts, torch.zeros_like(acts))  # after the reset: every slot the first value (a = 0)
        a = [torch.full((4, J), v) for v in (0.1, -0.2, 0.3)]
        q = []
        for k in range(3):
            obs = env.step(a[k])[0]["actor"]
            q.append(torch.from_numpy(env.sim.joint_pos - env.sim.q_rest).float())
            hist = obs[:, sl["last_action"]].view(4, 3, J)
            want = [torch.zeros(4, J)] * (2 - k) + a[: k + 1]
            torch.testing.assert_close(hist, torch.stack(want[-3:], dim=1))
        torch.testing.assert_close(obs[:, sl["joint_pos"]].view(4, 3, J), torch.stack(q, dim=1), atol=1e-6, rtol=0)
        # get_observations between steps does not push (as mjlab's): the same history.
        torch.testing.assert_close(env.get_observations()["actor"][:, sl["last_action"]], obs[:, sl["last_action"]])

        env.reset_envs(torch.tensor([0]))  # env 0 starts a new episode: its next observation fills every slot
        obs = env.step(torch.full((4, J), 0.5))[0]["actor"]
        h0, h1 = obs[0, sl["joint_pos"]].view(3, J), obs[1, sl["joint_pos"]].view(3, J)
        torch.testing.assert_close(h0, h0[-1:].expand(3, J))
        assert not torch.allclose(h1, h1[-1:].expand(3, J))
        torch.testing.assert_close(obs[0, sl["last_action"]].view(3, J), torch.full((3, J), 0.5))
    finally:
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("k", [1, 2])
def test_a_latency_of_k_steps_delays_the_whole_action_by_exactly_k(k):
    task = TaskOptions(num_envs=3, randomize=1.0, randomize_latency=2)
    env = NativeTrainEnv(CHAIN, task, seed=2)
    try:
        assert {w.action_latency for w in env.worlds} == {0, 1, 2} and len(env.sent) == 3
        env.latency[:] = k  # every world k steps late
        start = env.sent[0].clone()  # [N, J] what the motors hold until the first action arrives: the start pose
        sent = []
        acts = [torch.rand(3, J) * 2 - 1 for _ in range(6)]
        for a in acts:
            env.step(a)
            q_d = env.sim._ctrl[:, 0, env.sim.act]  # the joint targets of this step's substeps
            sent.append((torch.from_numpy(q_d) - env.offset) / env.scale)
        for t in range(6):
            want = acts[t - k] if t >= k else start
            np.testing.assert_allclose(sent[t].numpy(), want.numpy(), atol=1e-5)
    finally:
        env.close()
