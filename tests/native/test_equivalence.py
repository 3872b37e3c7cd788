"""The native MuJoCo backend steps as the mjlab env does: in lockstep from the same state.

Warp (float32) and MuJoCo C (float64) drift apart through contacts over long
horizons, so the step-wise test copies the mjlab state (joint positions,
velocities, hit engagement, song step, last action) into the native env
before every step, applies the same action to both and compares what comes
out: the next observation and the step's hits.

Documented tolerances (docs/evaluation.md): observations within 1e-4 in steps
without any tip/head contact, within 1e-3 through contacts; hits identical.
Over a whole song the backends are compared once, on a trained residual run
(tests/native/test_run_backends.py).
"""

import numpy as np
import pytest
import torch

from robot_drummer.evaluate.rollout import MjlabPlayEnv
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.plan import Planner
from robot_drummer.scene_cfg import DrummerCfg, StickCfg
from robot_drummer.sim.names import GRIP_JOINTS, HIT_SENSOR, ROBOT, scoped
from robot_drummer.sim.scene import compile_scene

FREE_TOL = 1e-4  # no contact in the step
CONTACT_TOL = 1e-3  # through contacts


def lockstep(chain, task, steps, planner_every=2, seed=0, plan_task=None, qpos=None):
    """Per step: (max |obs diff|, contact in the step, hits equal) of mjlab vs native from the same state
    (the actions: every ``planner_every``-th the planner's of ``plan_task``, default ``task``; ``qpos``: a
    list that gets the native env's whole qpos after each step)."""
    ref = MjlabPlayEnv(chain, task, 1)
    nat = NativePlayEnv(chain, task, 1)
    try:
        obs_ref = ref.reset()["actor"]
        obs_nat = nat.reset()["actor"]
        assert obs_ref.shape == obs_nat.shape
        reset_diff = float((obs_ref - obs_nat).abs().max())
        plan_cfg = (plan_task or task).planner_cfg()
        plan = Planner(chain, plan_cfg, start_step=ref.start_step, end_step=ref.end_step)
        gen = torch.Generator().manual_seed(seed)
        sim, sensor = ref.env.sim, ref.env.scene[HIT_SENSOR]
        out = []
        for k in range(steps):
            nat.set_state(sim.data.qpos.cpu().numpy(), sim.data.qvel.cpu().numpy(), sensor.state.engaged.cpu().numpy())
            nat.song_step[:] = ref.song_step
            nat.last_action = ref.env.action_manager.action.clone()
            if k % planner_every == 0:
                a = torch.tensor(plan.action_at(ref.song_step), dtype=torch.float32)
            else:
                a = torch.rand(1, 15, generator=gen) * 2 - 1
            if task.action_dim > 15:  # the plan lead's action, anywhere in [0, K] and past both ends
                a = torch.cat([a, torch.rand(1, task.action_dim - 15, generator=gen) * 1.6 - 0.3], dim=-1)
            with torch.inference_mode():
                o_ref = ref.step(a)["actor"]
                o_nat = nat.step(a)["actor"]
            if qpos is not None:
                qpos.append(nat.qpos[0].copy())
            hits_ref, force_ref, _ = ref.step_hits()
            hits_nat, force_nat, _ = nat.step_hits()
            contact = bool(force_ref.any() or force_nat.any() or sensor.state.engaged.any())
            out.append((float((o_ref - o_nat).abs().max()), contact, bool((hits_ref == hits_nat).all())))
        return reset_diff, out
    finally:
        ref.close()
        nat.close()


@pytest.mark.slow
def test_lockstep_native_env_steps_as_the_mjlab_env():
    """Default observations and actions on rock-beat; the phase observation and the residual action on fill-groove.

    Rock-beat's 200 steps cover free flight and contacts (planner strokes every other step, random actions
    between); fill-groove's six drums, the phase term, the planner targets (and their history) in the observation
    and the residual on the planner's action, led by the plan lead's action, are the other code paths of the
    native env.
    """
    chain = load_song("builtin:rock-beat").chain
    reset_diff, out = lockstep(chain, TaskOptions(num_envs=1), steps=200)
    assert reset_diff < 1e-5
    diffs = np.array([d for d, _, _ in out])
    contact = np.array([c for _, c, _ in out])
    assert contact.sum() >= 10 and (~contact).sum() >= 100  # both regimes were exercised
    assert diffs[~contact].max() <= FREE_TOL, diffs[~contact].max()
    assert diffs.max() <= CONTACT_TOL, diffs.max()
    assert all(same for _, _, same in out), [k for k, (_, _, same) in enumerate(out) if not same]

    # The dynamics terms, and the history of the joint positions and actions (mjlab's term history).
    dynamics = TaskOptions(num_envs=1, observe_velocity=True, observe_sticks=True, history_steps=3)
    reset_diff, out = lockstep(chain, dynamics, steps=40)
    assert reset_diff < 1e-5 and max(d for d, _, _ in out) <= CONTACT_TOL

    # … with the plan lead's action, the planner targets' history and the tracking term.
    variant = TaskOptions(
        num_envs=1, observation="phase", guidance="residual", plan_lead=2, history_steps=1, observe_tracking=True
    )
    reset_diff, out = lockstep(load_song("builtin:fill-groove").chain, variant, steps=60)
    assert reset_diff < 1e-5
    assert max(d for d, _, _ in out) <= CONTACT_TOL
    assert all(same for _, _, same in out)


@pytest.mark.slow
def test_lockstep_with_the_compliant_grip():
    """The grip's passive pivots and lively tips (StickCfg.grip) step alike on both backends, strikes included."""
    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(num_envs=1, drummer=DrummerCfg(stick=StickCfg(grip="compliant")))
    # The rigid drummer's plan drives the strokes (its table is the first test's: no set-up here).
    qpos = []
    reset_diff, out = lockstep(chain, task, steps=80, plan_task=TaskOptions(num_envs=1), qpos=qpos)
    assert reset_diff < 1e-5
    # Both backends stepped the two pivots (the whole qpos is copied in), and the pivots swung.
    model = compile_scene(task.drummer, task.kit, task.physics_dt)
    adr = [model.jnt_qposadr[model.joint(scoped(ROBOT, j)).id] for j in GRIP_JOINTS]
    assert len(qpos[0]) == model.nq and np.abs(np.array(qpos)[:, adr]).max() > 0.01
    assert sum(c for _, c, _ in out) >= 5  # strikes, and the rebounds after them
    assert max(d for d, _, _ in out) <= CONTACT_TOL, max(d for d, _, _ in out)
    assert all(same for _, _, same in out), [k for k, (_, _, same) in enumerate(out) if not same]
