"""The native training env is the mjlab training env's MDP: in lockstep from the same state.

As in tests/native/test_equivalence.py, Warp (float32) and MuJoCo C (float64)
drift apart through contacts over long horizons, so before every step the
mjlab env's state is copied into the native env — joint positions and
velocities, hit engagement, the song state (step, episode start and end,
recent hits) and the last two actions — both take the same action, and what
comes out is compared: observations, each weighted reward term, terminations
and hits. Envs that reset in the step start where mjlab's sampled (the draws
of the two backends' generators differ), so the observation after a reset,
music state and planner state initialization included, is compared too.
"""

import numpy as np
import pytest
import torch

from robot_drummer.mdp.episode import plan_for_env
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativeTrainEnv
from robot_drummer.options.task import RewardWeights, TaskOptions
from robot_drummer.planner.plan import Planner
from robot_drummer.runs import make_env
from robot_drummer.sim.names import HIT_SENSOR
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND

OBS_TOL = 1e-3  # float32 Warp vs float64 MuJoCo through contacts (tests/native/test_equivalence.py)
REWARD_TOL = 2e-3  # per weighted term and env, relative to max(1, |term|)


def copy_state(ref, nat) -> None:
    """Put the native env in the mjlab env's state (physics, hits, song, actions)."""
    sim, sensor = ref.sim, ref.scene[HIT_SENSOR]
    song, nsong = ref.command_manager.get_term(SONG_COMMAND), nat.song
    ids = np.arange(nat.num_envs)
    nat.sim.set_state(ids, sim.data.qpos.cpu().double().numpy(), sim.data.qvel.cpu().double().numpy())
    nat.sim.hit_state.engaged[:] = sensor.state.engaged.cpu().numpy()
    for name in ("step", "start_step", "end_step", "hit_history"):
        getattr(nsong, name)[:] = getattr(song, name)
    nat.action[:] = ref.action_manager.action
    nat.prev_action[:] = ref.action_manager.prev_action


def lockstep(task, chain, steps, plan=None, planner=None, seed=0):
    """Per step: (max |obs diff|, max weighted reward-term diff, dones equal, hits equal, resets, hits)."""
    torch.manual_seed(seed)
    ref = make_env(chain, task, "cpu", seed=seed, plan=plan).unwrapped
    nat = NativeTrainEnv(chain, task, plan=plan, seed=seed)
    gen = torch.Generator().manual_seed(seed)
    try:
        with torch.inference_mode():  # as rsl_rl's rollouts
            ref.reset()
            return [one_step(ref, nat, k, planner, gen) for k in range(steps)]
    finally:
        ref.close()
        nat.close()


def one_step(ref, nat, k, planner, gen):
    song, n = ref.command_manager.get_term(SONG_COMMAND), nat.num_envs
    copy_state(ref, nat)
    if planner is not None and k % 2 == 0:  # strokes that hit the drums
        a = torch.tensor(np.asarray(planner(song.step.numpy())), dtype=torch.float32)
    else:  # a residual's correction is small, a policy's action is anything
        a = (torch.rand(n, 15, generator=gen) * 2 - 1) * (0.1 if nat.residual else 1.0)
    obs_ref, _, terminated, truncated, _ = ref.step(a)
    hits_ref = ref.scene[HIT_SENSOR].data.hits.cpu().numpy()
    obs_nat, _, done_nat, _ = nat.step(a)
    done_ref = terminated | truncated
    reset = done_ref.nonzero().flatten()
    if len(reset):  # start where mjlab started (planner state included), then observe again
        nat.reset_envs(reset, song.step[reset].clone())
        nat.song.advance(reset)
        obs_nat = nat.get_observations()
    reward_diff = 0.0
    for i, name in enumerate(ref.reward_manager._term_names):
        theirs = ref.reward_manager._step_reward[:, i]
        mine = nat.step_rewards.get(name, torch.zeros(n))
        reward_diff = max(reward_diff, float(((theirs - mine).abs() / theirs.abs().clamp(min=1.0)).max()))
    return (
        float((obs_ref["actor"] - obs_nat["actor"]).abs().max()),
        reward_diff,
        bool((done_ref.long() == done_nat).all()),
        bool((hits_ref == nat.sim.hit_state.hits).all()),
        len(reset),
        int(hits_ref.sum()),
    )


def check(rows) -> None:
    obs, rew, dones, hits, _, _ = zip(*rows, strict=True)
    assert max(obs) < OBS_TOL, f"observations differ by {max(obs):.2e}"
    assert max(rew) < REWARD_TOL, f"a reward term differs by {max(rew):.2e}"
    assert all(dones), "terminations differ"
    assert sum(hits) >= len(hits) - 1, f"hits differ in {len(hits) - sum(hits)} steps"


@pytest.mark.slow
def test_lockstep_random_and_planner_actions_with_resets_and_music_state_init():
    """Also the dynamics terms: target velocities in the observation, the velocity reward on."""
    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(
        num_envs=6,
        segment_seconds=1.0,
        tail_steps=2,
        tolerance_steps=1,
        observe_velocity=True,
        rewards=RewardWeights(restrike=-0.5, velocity=-1.0),
    )
    plan = Planner(chain, task.planner_cfg(), start_step=-task.lead_in_steps, end_step=chain.num_steps + 5)
    rows = lockstep(task, chain, 120, planner=plan.action_at)
    check(rows)
    assert sum(r[4] for r in rows) >= 6, "the run should cross several episode ends"
    assert sum(r[5] for r in rows) >= 20, "the planner's strokes should hit drums"


@pytest.mark.slow
def test_lockstep_residual_guidance_with_planner_state_init_and_the_phase_observation():
    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(
        num_envs=4,
        segment_seconds=1.0,
        tail_steps=2,
        guidance="residual",
        planner_state_init=True,
        observation="phase",
    )
    plan = plan_for_env(chain, task)
    rows = lockstep(task, chain, 80, plan=plan)
    check(rows)
    assert sum(r[4] for r in rows) >= 4
    assert sum(r[5] for r in rows) >= 10


@pytest.mark.slow
def test_reset_starts_at_the_sampled_step_in_both_backends():
    """An auto-reset env plays its first step (start) next, with the planner's state of that step."""
    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(num_envs=2, num_segments=4, tail_steps=0, music_state_init=False)
    nat = NativeTrainEnv(chain, task)
    try:
        first = nat.song.step.clone()
        assert (first == nat.song.start_step).all()
        seen = []
        for _ in range(400):
            nat.step(torch.zeros(2, 15))
            seen.append(nat.song.step.clone())
        steps = torch.stack(seen)
        # After each episode end the env is back at its segment's start, not one step past it.
        assert ((steps == first).sum(0) >= 2).all()
        assert ((steps - first) >= 0).all()
    finally:
        nat.close()


def test_the_env_config_rsl_rls_loggers_store_is_a_plain_dict():
    chain = load_song("builtin:rock-beat").chain
    nat = NativeTrainEnv(chain, TaskOptions(num_envs=1))
    try:
        stored = nat.cfg.to_dict()  # what W&B and Neptune upload
        assert stored["backend"] == "native" and stored["task"]["num_envs"] == 1
    finally:
        nat.close()


def test_a_diverged_env_comes_out_with_a_nan_joint_state_the_guard_sees(tmp_path, monkeypatch):
    """MuJoCo C resets a diverged env and goes on; the native sim reports it as NaN (as Warp propagates it)."""
    from robot_drummer.native.sim import NativeSim

    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working directory
    sim = NativeSim(TaskOptions(), 2, nthread=1)
    try:
        ids = np.arange(2)
        sim.reset(ids)
        qvel = np.zeros((2, sim.model.nv))
        qvel[1] = 1e30  # env 1 blows up
        sim.set_state(ids, sim.qpos.copy(), qvel)
        sim.step(np.tile(sim.q_rest, (2, 1)))
        assert np.isfinite(sim.joint_pos[0]).all() and np.isnan(sim.joint_pos[1]).all()
    finally:
        sim.close()


@pytest.mark.slow
def test_an_auto_reset_mjlab_env_also_plays_its_start_step_next():
    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(num_envs=2, num_segments=4, tail_steps=0, music_state_init=False)
    env = make_env(chain, task, "cpu").unwrapped
    try:
        song = env.command_manager.get_term(SONG_COMMAND)
        reset_seen = 0
        with torch.inference_mode():
            for _ in range(200):
                _, _, terminated, truncated, _ = env.step(torch.zeros(2, 15))
                done = terminated | truncated
                assert (song.step[done] == song.start_step[done]).all()
                reset_seen += int(done.sum())
        assert reset_seen >= 2
    finally:
        env.close()
