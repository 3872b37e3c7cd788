"""The plan lead and the tracking observation on the native backend: a lead of k undoes a latency of k, and
the tracking term is the joints against the planner's performance (the mjlab backend computes both with the
same functions, lockstep-tested in tests/native/test_equivalence.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robot_drummer.mdp.layout import LayoutPlan
from robot_drummer.mdp.terms import TERMS
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativeTrainEnv
from robot_drummer.options.task import TaskOptions

CHAIN = load_song("builtin:rock-beat").chain
J = 15


def _env(k_max: int, **task_kw) -> tuple[NativeTrainEnv, LayoutPlan]:
    rows = 400
    table = 0.3 * np.sin(np.arange(rows)[:, None] * 0.37 + np.arange(J)[None, :])  # a plan that moves every step
    qpos = 0.2 * np.cos(np.arange(rows)[:, None] * 0.21 + np.arange(J)[None, :])  # … and its "performance"
    plan = LayoutPlan(-20, table.astype(np.float32), qpos.astype(np.float32), np.zeros_like(qpos, np.float32))
    task = TaskOptions(
        num_envs=3, guidance="residual", plan_lead=k_max, randomize=1.0, randomize_latency=k_max, **task_kw
    )
    return NativeTrainEnv(CHAIN, task, seed=2, plan=plan), plan


def _sent(env: NativeTrainEnv) -> np.ndarray:
    """The motors' targets of this step as actions: (q_d − q0) / β."""
    return ((torch.from_numpy(env.sim._ctrl[:, 0, env.sim.act]) - env.offset) / env.scale).numpy()


@pytest.mark.parametrize("k", [1, 2])
def test_a_lead_of_k_steps_undoes_a_latency_of_k(k):
    env, plan = _env(2)
    try:
        assert env.num_actions == 16
        env.latency[:] = k
        lead = torch.zeros(3, 16)
        lead[:, J] = k / 2  # λ = 2·clip(k/2, 0, 1) = k
        for t in range(8):
            step = env.song.step.numpy().copy()
            env.step(lead)
            if t >= k:  # sent k steps ago, for step t − k + k: the plan of this step
                np.testing.assert_allclose(_sent(env), plan.action_at(step), atol=1e-5)
        widths = {n: TERMS.observation(n).width(env.task) for n in env.terms}
        assert widths["last_action"] == 16
        with pytest.raises(ValueError, match="width 16"):  # a policy of another action size, as mjlab refuses it
            env.step(torch.zeros(3, 15))
    finally:
        env.close()


def test_the_tracking_term_is_the_joints_against_the_planners_performance_oldest_first():
    env, plan = _env(0, history_steps=2, observe_tracking=True)
    try:
        env.noise_std[:] = 0.0  # the randomized worlds' observation noise would blur the comparison
        start = 0
        for name in env.terms:
            if name == "plan_tracking":
                break
            start += TERMS.observation(name).width(env.task)
        for _ in range(4):
            obs = env.step(torch.zeros(3, J))[0]["actor"]
            q = torch.from_numpy(env.sim.joint_pos).float()
            t = env.song.step.numpy()
            qpos, _ = plan.states()
            rows = [qpos[np.clip(t - j - plan.start_step, 0, len(qpos) - 1)] for j in (2, 1, 0)]
            want = torch.cat([q - torch.from_numpy(r) for r in rows], dim=-1)
            torch.testing.assert_close(obs[:, start : start + 3 * J], want, atol=1e-5, rtol=0)
    finally:
        env.close()


def test_the_tracking_terms_noise_is_one_draw_per_reading_of_q():
    row = TERMS.observation("plan_tracking")
    gen = torch.Generator().manual_seed(0)
    noise = row.noise((4, 3 * J), lambda s: torch.randn(s, generator=gen))
    assert noise.shape == (4, 3 * J) and noise.std() > 0.5
    torch.testing.assert_close(noise[:, :J], noise[:, 2 * J :])  # every frame: the same reading's noise
    assert not torch.equal(noise[0, :J], noise[1, :J])
    assert TERMS.observation("joint_pos").noise((4, 3 * J), lambda s: torch.randn(s, generator=gen)).std() > 0.5


@pytest.mark.slow
def test_with_the_real_plan_the_tracking_term_shows_on_time_and_one_step_late():
    """No correction, the nominal world: the joints follow the planner's performance, the newest frame ~0;
    one step late, the frame a step back is the nearest."""
    from robot_drummer.native.env import NativePlayEnv
    from robot_drummer.options.perturb import Perturbation

    task = TaskOptions(guidance="residual", history_steps=2, observe_tracking=True)
    for latency, nearest in ((0, 2), (1, 1)):  # frames oldest first: index 2 is j = 0
        env = NativePlayEnv(CHAIN, task, 1, perturbation=Perturbation(action_latency=latency))
        try:
            start = sum(TERMS.observation(n).width(task) for n in env.terms[: env.terms.index("plan_tracking")])
            obs, errs = env.reset()["actor"], []
            for _ in range(120):
                obs = env.step(torch.zeros(1, J))["actor"]
                frames = obs[0, start : start + 3 * J].view(3, J)
                errs.append(frames.abs().max(dim=1).values)
            errs = torch.stack(errs[10:])  # past the first frames (before the first action arrives)
            assert int(errs.mean(0).argmin()) == nearest, errs.mean(0)
            if latency == 0:
                assert float(errs[:, 2].max()) < 1e-3, float(errs[:, 2].max())
        finally:
            env.close()
