"""The env cfg factory is cheap and pure: it copies the plan it is given and never simulates.

The plan is computed first (the planner's set-up and its replay); then every simulator entry point
the project uses is patched to raise, and the config is built for every guidance × planner state
initialization × play/train combination, one song and several. The native play env, which no longer
builds a config, must read the same settings as the config says.
"""

from __future__ import annotations

import importlib
import itertools
import pkgutil
import typing

import mujoco
import mujoco.rollout
import numpy as np
import pytest
import torch

import robot_drummer.planner
from robot_drummer.mdp.episode import needs_plan, plan_for_env
from robot_drummer.mdp.layout import LayoutPlan
from robot_drummer.mdp.terms import lookahead_steps, observation_terms
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.plan import Planner
from robot_drummer.sim.robot import ACTUATED_JOINTS
from robot_drummer.tasks.drumming.drumming_env_cfg import make_drumming_env_cfg
from robot_drummer.tasks.drumming.mdp import (
    ACTION_NAME,
    SONG_COMMAND,
    DrummerJointPositionActionCfg,
    ResidualJointPositionActionCfg,
    SongCommandCfg,
)

GUIDANCES = typing.get_args(typing.get_type_hints(TaskOptions)["guidance"])


def _chain(offset_s: float = 0.0, name: str = "groove", fps: float = 50.0) -> ContactChain:
    """Hi-hat eighths with snare backbeats, 3 s."""
    t = np.arange(12) * 0.25 + 0.3 + offset_s
    drums = [DRUM_INDEX["snare"] if i % 4 == 2 else DRUM_INDEX["hihat"] for i in range(12)]
    return ContactChain.from_hits(t, np.array(drums), fps=fps, duration_s=3.5 + offset_s, name=name)


class SimulatorCalledError(AssertionError):
    pass


def _fail(*args, **kwargs):
    raise SimulatorCalledError("a call the test patched out ran")


@pytest.fixture
def no_simulator(monkeypatch):
    """Every way the project steps MuJoCo or runs the planner raises from here on (``mj_forward`` stays:
    the rest pose is a static equilibrium the scene config solves, no time step)."""
    for name in ("mj_step", "mj_step1", "mj_step2"):
        monkeypatch.setattr(mujoco, name, _fail)
    monkeypatch.setattr(mujoco.rollout, "rollout", _fail)
    monkeypatch.setattr(mujoco.rollout, "Rollout", _fail)
    monkeypatch.setattr(Planner, "__init__", _fail)
    patched_replay = 0
    for info in pkgutil.iter_modules(robot_drummer.planner.__path__, "robot_drummer.planner."):
        module = importlib.import_module(info.name)
        for fn in ("replay", "replay_f1"):
            if callable(getattr(module, fn, None)):
                monkeypatch.setattr(module, fn, _fail)
                patched_replay += 1
    assert patched_replay, "found no planner replay to patch"
    # The patches bite: a planner cannot even be built.
    with pytest.raises(SimulatorCalledError):
        plan_for_env(_chain(), TaskOptions(guidance="residual"))


@pytest.fixture(scope="module")
def plans() -> dict[str, LayoutPlan]:
    """The planner data of one song and of two, with states (computed before anything is patched)."""
    opts = TaskOptions(planner_state_init=True)
    return {
        "one": plan_for_env(_chain(), opts),
        "two": plan_for_env([_chain(), _chain(0.5, "groove-late")], opts),
    }


# guidance × planner state init × play × songs (a play env plays one song)
CASES = [
    c
    for c in itertools.product(GUIDANCES, (False, True), (False, True), ("one", "two"))
    if not (c[2] and c[3] == "two")
]


@pytest.mark.parametrize(("guidance", "psi", "play", "songs"), CASES)
def test_factory_builds_every_combination_without_simulating(no_simulator, plans, guidance, psi, play, songs):
    chains = _chain() if songs == "one" else [_chain(), _chain(0.5, "groove-late")]
    opts = TaskOptions(num_envs=3, guidance=guidance, planner_state_init=psi, segment_seconds=1.0)
    plan = plans[songs]
    if needs_plan(opts, play):
        with pytest.raises(ValueError, match="plan"):
            make_drumming_env_cfg(chains, opts, play=play)
    cfg = make_drumming_env_cfg(chains, opts, play=play, plan=plan)

    action = cfg.actions[ACTION_NAME]
    song = cfg.commands[SONG_COMMAND]
    assert isinstance(song, SongCommandCfg)
    if guidance == "residual":
        assert isinstance(action, ResidualJointPositionActionCfg)
        assert action.plan is plan.actions() and action.plan_start_step == plan.start_step
        assert "planner_targets" in cfg.observations["actor"].terms
    else:
        assert type(action) is DrummerJointPositionActionCfg and action.max_latency == 0
        assert "planner_targets" not in cfg.observations["actor"].terms
    if psi and not play:
        qpos, qvel = plan.states()
        assert song.start_qpos is qpos and song.start_qvel is qvel and song.start_states_step == plan.start_step
    else:
        assert song.start_qpos is None and song.start_qvel is None
    if not needs_plan(opts, play):  # the plan is not needed at all
        again = make_drumming_env_cfg(chains, opts, play=play)
        assert list(again.observations["actor"].terms) == list(cfg.observations["actor"].terms)


def test_plan_without_states_is_refused_for_planner_state_init(no_simulator, plans):
    actions_only = LayoutPlan(plans["one"].start_step, plans["one"].actions())
    opts = TaskOptions(planner_state_init=True)
    with pytest.raises(ValueError, match="no states"):
        make_drumming_env_cfg(_chain(), opts, plan=actions_only)
    make_drumming_env_cfg(_chain(), opts, play=True, plan=actions_only)  # play envs start at rest


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"observation": "phase", "lookahead_s": 0.3, "tolerance_steps": 1},
        {"observation": "none", "guidance": "residual", "action_scale": 0.4, "residual_scale": 0.1},
        {"lead_in_steps": 6, "tail_steps": 14, "decimation": 5},
    ],
)
def test_native_env_reads_what_the_config_says(changes):
    task = TaskOptions(**changes)
    chain = _chain(fps=task.fps)
    plan = plan_for_env(chain, task, play=True)
    cfg = make_drumming_env_cfg(chain, task, play=True, plan=plan)
    env = NativePlayEnv(chain, task, 2, nthread=1, plan=plan)
    try:
        assert env.terms == list(cfg.observations["actor"].terms)
        assert env.decimation == cfg.decimation
        action = cfg.actions[ACTION_NAME]
        assert isinstance(action, DrummerJointPositionActionCfg) and isinstance(action.offset, dict)
        assert env.scale == action.scale
        torch.testing.assert_close(env.offset, torch.tensor([action.offset[j] for j in ACTUATED_JOINTS]).double())
        assert env.residual == isinstance(action, ResidualJointPositionActionCfg)
        if isinstance(action, ResidualJointPositionActionCfg):
            np.testing.assert_array_equal(env.plan.numpy(), np.asarray(action.plan, dtype=np.float32))
            assert env.plan_start == action.plan_start_step and env.residual_scale == action.residual_scale
        song = cfg.commands[SONG_COMMAND]
        assert isinstance(song, SongCommandCfg)
        assert env.song.lookahead == song.lookahead_steps == lookahead_steps(task)
        assert env.song.pad == song.lead_in_steps + 1
        assert env.start_step == int(chain.steps[0]) - song.lead_in_steps
        assert env.end_step == int(chain.steps[-1]) + song.tail_steps
    finally:
        env.close()


def test_native_env_viewer_and_export_build_no_env_config(monkeypatch):
    """They read the settings from the options (and the plan), not from a config built for the purpose."""
    from mjlab.envs import ManagerBasedRlEnvCfg

    from robot_drummer.export import observation_layout
    from robot_drummer.viewer import Playback

    task = TaskOptions(guidance="residual", observation="phase")
    plan = plan_for_env(_chain(), task, play=True)
    monkeypatch.setattr(ManagerBasedRlEnvCfg, "__init__", _fail)
    with pytest.raises(SimulatorCalledError):
        make_drumming_env_cfg(_chain(), task, play=True, plan=plan)  # the patch bites
    env = NativePlayEnv(_chain(), task, 1, nthread=1, plan=plan)
    env.close()
    playback = Playback(_chain(), task, "zero")
    try:
        assert playback.cfg.viewer.distance > 0  # the camera mjlab's viewer loop reads
        assert playback.play.terms == list(observation_terms(task))
    finally:
        playback.close()
    assert [t["name"] for t in observation_layout(task)] == list(observation_terms(task))
