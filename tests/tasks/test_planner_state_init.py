"""Planner state initialization: training episodes start where the planner drummer's performance is."""

import numpy as np
import pytest
import torch

from robot_drummer.mdp.episode import song_layout
from robot_drummer.mdp.layout import plan_layout
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.plan import Planner
from robot_drummer.planner.scene import Scene, replay
from robot_drummer.runs import make_env
from robot_drummer.sim.robot import ACTUATED_JOINTS, rest_pose
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND
from tests.floors import at_least

NUM_ENVS = 12
STEPS = 30


def _chain() -> ContactChain:
    # Hi-hat eighths at 120 BPM with snare backbeats, 6 s: both sticks busy from the first beat.
    t = np.arange(24) * 0.25 + 0.3
    drums = [DRUM_INDEX["snare"] if i % 4 == 2 else DRUM_INDEX["hihat"] for i in range(24)]
    return ContactChain.from_hits(t, np.array(drums), fps=50, duration_s=6.5)


def _play_plan(task: TaskOptions):
    """Reset a training env, play the planner's table for STEPS steps: (start steps, start states, hits)."""
    chain = _chain()
    plan = plan_layout(song_layout(chain, task), task.planner_cfg(), states=True)
    env = make_env(chain, task, "cpu", seed=1, plan=plan).unwrapped
    try:
        env.reset()
        song = env.command_manager.get_term(SONG_COMMAND)
        robot = env.scene["robot"]
        ids, _ = robot.find_joints(list(ACTUATED_JOINTS), preserve_order=True)
        start = song.step.clone()
        qpos, qvel = robot.data.joint_pos[:, ids].clone(), robot.data.joint_vel[:, ids].clone()
        hits = []
        with torch.inference_mode():
            for _ in range(STEPS):
                a = torch.tensor(plan.action_at(song.step.numpy()), dtype=torch.float32)
                env.step(a)
                hits.append(env.scene["drum_hits"].data.hits.any(dim=1).clone())  # [B, 6]
        return plan, start.numpy(), qpos.numpy(), qvel.numpy(), torch.stack(hits, 1).numpy()
    finally:
        env.close()


@pytest.fixture(scope="module")
def played():
    task = TaskOptions(num_envs=NUM_ENVS, segment_seconds=2.0, planner=PlannerParams(timing="closed-loop"))
    return {psi: _play_plan(task.replace(planner_state_init=psi)) for psi in (False, True)}


@pytest.mark.slow
def test_episodes_start_in_the_planners_state(played):
    plan, start, qpos, qvel, _ = played[True]
    want_q, want_v = plan.states()
    i = start - plan.start_step
    assert len(set(start.tolist())) > 3  # music state initialization: many start steps
    np.testing.assert_allclose(qpos, want_q[i], atol=1e-4)
    np.testing.assert_allclose(qvel, want_v[i], atol=1e-3)
    # Mid-song the planner's arms are not in the default pose (else the test proves nothing).
    _, _, q_default, _, _ = played[False]
    assert np.abs(qpos - q_default).max() > 0.05


def test_states_are_the_planners_own_replay():
    task = TaskOptions(planner=PlannerParams(timing="closed-loop"))
    chain = _chain()
    p = Planner(chain, task.planner_cfg())
    qpos, qvel = p.states()
    assert qpos.shape == qvel.shape == p.commands.shape
    rest = rest_pose(task.drummer)
    np.testing.assert_allclose(qpos[0], [rest[j] for j in ACTUATED_JOINTS])  # the performance starts at rest
    np.testing.assert_allclose(qvel[0], 0.0)
    _, q2, _ = replay(Scene(task.planner_cfg()), p.commands, chain.num_steps, p.start_step)
    np.testing.assert_array_equal(q2, qpos)  # plain MuJoCo is deterministic


@pytest.mark.slow
def test_from_the_planners_state_the_table_strikes_as_the_planner_does(played):
    """Mid-song episodes, playing the planner's table, hit what the planner's own performance hits."""
    _, start, _, _, hits = played[True]
    p = Planner(
        _chain(), TaskOptions(planner=PlannerParams(timing="closed-loop")).planner_cfg()
    )  # the plan's own planner
    ref, _, _ = replay(Scene(p.task), p.commands, p.chain.num_steps, p.start_step)  # [T, 6]

    def agreement(start, hits) -> float:
        steps = start[:, None] + np.arange(STEPS)[None]
        inside = (steps >= 0) & (steps < len(ref))
        want = ref[np.clip(steps, 0, len(ref) - 1)] & inside[..., None]
        got = hits & inside[..., None]
        both = (want & got).sum()
        return 2 * both / max(1, want.sum() + got.sum())

    with_psi = agreement(start, hits)
    without = agreement(*(played[False][i] for i in (1, 4)))
    at_least("planner-state-init/hit-agreement", with_psi)
    at_least("planner-state-init/hit-agreement-gain", with_psi - without)
    assert with_psi > without + 0.05, (with_psi, without)
