"""The zero / random / planner baselines (one home for rollouts and the viewer)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.plan import Planner
from robot_drummer.tasks.drumming.baselines import BASELINES, baseline_policy

ACTION_DIM = TaskOptions().action_dim  # 15: the joints (with a plan lead, 16: test below)


def _chain() -> ContactChain:
    t = np.arange(12) * 0.25 + 0.3
    drums = [DRUM_INDEX["snare"] if i % 4 == 2 else DRUM_INDEX["hihat"] for i in range(12)]
    return ContactChain.from_hits(t, np.array(drums), fps=50, duration_s=3.5)


class FakeEnv:
    """Three rollouts at song steps the test sets (what a baseline reads of a play env)."""

    num_envs = 3

    def __init__(self, chain: ContactChain, task: TaskOptions):
        self.start_step = int(chain.steps[0]) - task.lead_in_steps
        self.end_step = int(chain.steps[-1]) + task.tail_steps
        self.steps = np.full(self.num_envs, self.start_step)

    @property
    def song_step(self) -> np.ndarray:
        return self.steps


def test_zero_and_random():
    chain, task = _chain(), TaskOptions()
    env = FakeEnv(chain, task)
    zero, plan = baseline_policy("zero", chain, task, env, torch.Generator())
    assert plan is None and torch.equal(zero(None), torch.zeros(3, ACTION_DIM))
    a, _ = baseline_policy("random", chain, task, env, torch.Generator().manual_seed(7))
    b, _ = baseline_policy("random", chain, task, env, torch.Generator().manual_seed(7))
    first, second = a(None), a(None)
    assert first.shape == (3, ACTION_DIM) and first.min() >= -1 and first.max() <= 1
    assert first.std() > 0.3 and not torch.equal(first, second)  # uniform in [-1, 1], fresh every step
    assert torch.equal(first, b(None)) and torch.equal(second, b(None))  # the seed decides
    led = TaskOptions(guidance="residual", plan_lead=2)  # the guide of a plan-lead run: zero correction, no lead
    zero, _ = baseline_policy("zero", chain, led, FakeEnv(chain, led), torch.Generator())
    assert torch.equal(zero(None), torch.zeros(3, 16))


def test_planner_plays_its_table_at_the_envs_song_step():
    chain, task = _chain(), TaskOptions()
    env = FakeEnv(chain, task)
    policy, plan = baseline_policy("planner", chain, task, env, torch.Generator())
    assert isinstance(plan, Planner)
    assert (plan.start_step, plan.end_step) == (env.start_step, env.end_step)  # the play episode's window
    reference = Planner(chain, task.planner_cfg(), start_step=env.start_step, end_step=env.end_step)
    seen = []
    for steps in ([env.start_step] * 3, [5, 15, 40], [env.end_step + 5] * 3):
        env.steps = np.array(steps)
        a = policy(None)
        assert a.dtype == torch.float32 and a.shape == (3, ACTION_DIM)
        np.testing.assert_allclose(a.numpy(), reference.action_at(env.steps), rtol=0, atol=1e-6)
        seen.append(a)
    assert not torch.equal(seen[1][0], seen[1][2])  # the table moves through the song


def test_unknown_baseline_names_the_known_ones():
    chain, task = _chain(), TaskOptions()
    assert set(BASELINES) == {"zero", "random", "planner"}
    with pytest.raises(ValueError, match="zero.*random.*planner"):
        baseline_policy("planer", chain, task, FakeEnv(chain, task), torch.Generator())
