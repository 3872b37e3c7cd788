"""The term table is the one definition of the MDP's terms: a row added to it is computed by both
backends, every term name is spelled in at most two source files, and the MDP imports no mjlab."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from robot_drummer.mdp.terms import TERMS, RewardTerm, TermTable
from robot_drummer.music.song import load_song
from robot_drummer.options.task import REWARD_TERMS, TaskOptions

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "robot_drummer"


def _registered(v, k: float) -> torch.Tensor:
    """A term of this test: k × the number of target drums of the step being played."""
    return k * v.song.current_targets().sum(-1).float()


TABLE = dataclasses.replace(
    TERMS, rewards=(*TERMS.rewards, RewardTerm("registered", _registered, lambda o: {"k": 2.0}, weight=0.5))
)


def _targets(song) -> torch.Tensor:
    return song.current_targets().sum(-1).float()


@pytest.mark.slow
def test_a_registered_reward_term_is_in_both_backends_rewards():
    from mjlab.envs import ManagerBasedRlEnv

    from robot_drummer.native.env import NativeTrainEnv
    from robot_drummer.tasks.drumming.drumming_env_cfg import make_drumming_env_cfg

    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(num_envs=2, music_state_init=False)
    cfg = make_drumming_env_cfg(chain, task, table=TABLE)
    assert cfg.rewards["registered"].weight == 0.5 and cfg.rewards["registered"].params["k"] == 2.0
    mj = ManagerBasedRlEnv(cfg=cfg, device="cpu")
    native = NativeTrainEnv(chain, task, seed=0, table=TABLE)
    try:
        mj.reset()
        played = 0.0
        for _ in range(40):  # past the lead-in: steps with targets
            expected = 0.5 * 2.0 * _targets(native.song)
            torch.testing.assert_close(expected, 0.5 * 2.0 * _targets(mj.command_manager.get_term("song")))
            native.step(torch.zeros(2, native.num_actions))
            mj.step(torch.zeros(2, native.num_actions))
            torch.testing.assert_close(native.step_rewards["registered"], expected)
            i = mj.reward_manager.active_terms.index("registered")
            torch.testing.assert_close(mj.reward_manager._step_reward[:, i], expected)
            played += float(expected.sum())
        assert played > 0  # the term saw targets
    finally:
        native.close()
        mj.close()


def test_the_table_is_what_the_mjlab_config_is_built_from():
    from robot_drummer.tasks.drumming.drumming_env_cfg import make_drumming_env_cfg

    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions(num_envs=2, observe_velocity=True, observe_sticks=True, tolerance_steps=2)
    cfg = make_drumming_env_cfg(chain, task, table=TABLE)
    assert list(cfg.rewards) == [t.name for t in TABLE.rewards]
    assert list(cfg.observations["actor"].terms) == list(TABLE.observation_terms(task))
    assert cfg.rewards["correct_strikes"].params["tolerance"] == 2
    assert {t.name for t in TERMS.rewards if t.weight is None} == set(REWARD_TERMS)


def test_the_table_can_replace_the_song_terms():
    table = TermTable(song_terms={"goals": ("phase",), "phase": ("phase",), "none": ()})
    assert "contact_goals" not in table.observation_terms(TaskOptions())
    assert table.observation_terms(TaskOptions(guidance="residual"))[-1] == "planner_targets"


def test_every_term_name_is_spelled_in_at_most_two_source_files():
    names = {t.name for t in TERMS.rewards} | {t.name for t in TERMS.observations}
    sources = {p: p.read_text() for p in SRC.rglob("*.py")}
    for name in sorted(names):
        files = [str(p.relative_to(SRC)) for p, text in sources.items() if re.search(rf"[\"']{name}[\"']", text)]
        assert len(files) <= 2, (name, files)


def test_the_mdp_imports_no_mjlab():
    modules = ["robot_drummer.mdp.terms", "robot_drummer.mdp.episode", "robot_drummer.mdp.song"]
    code = f"import json, sys\nimport {', '.join(modules)}\nprint(json.dumps('mjlab' in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.splitlines()[-1]) is False
