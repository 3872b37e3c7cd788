"""The stick schedule (``TaskOptions.observe_sticks``): the planner's stick assignment as target rows per
stick, shown over the lookahead window of the steps the env is at, and the assignment the corrective
teacher keeps."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robot_drummer.errors import UsageError
from robot_drummer.export import observation_layout
from robot_drummer.mdp.sticks import stick_assignment, stick_targets
from robot_drummer.mdp.terms import lookahead_steps
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.task import TaskOptions

TASK = TaskOptions(num_envs=1, observe_sticks=True)


@pytest.fixture(scope="module")
def chain():
    return load_song("builtin:fill-groove").chain


def test_the_schedule_gives_each_played_target_one_stick(chain):
    rows = stick_targets(chain, TASK).reshape(chain.num_steps, 2, 6)
    a = stick_assignment(chain, TASK)
    targets = chain.targets > 0
    assert (rows.sum(axis=2) <= 1).all()  # a stick strikes one drum per step
    assert not (rows.astype(bool) & ~targets[:, None, :]).any()  # only targets are scheduled
    assert {(s.step, s.stick, s.drum) for s in a.strikes} == set(zip(*np.nonzero(rows), strict=True))
    left_out = {*a.dropped, *a.skipped}
    for t, d in zip(*np.nonzero(targets), strict=True):
        assert rows[t, :, d].sum() == (0 if (t, d) in left_out else 1)
    assert len({s.stick for s in a.strikes}) == 2  # the groove is played with both sticks


def test_the_play_env_shows_the_schedule_of_the_steps_ahead(chain):
    rows = stick_targets(chain, TASK)
    term = next(t for t in observation_layout(TASK) if t["name"] == "stick_goals")
    n = lookahead_steps(TASK) + 1
    assert term["size"] == n * 12
    env = NativePlayEnv(chain, TASK, 1)
    try:
        obs = env.reset()["actor"]
        seen = 0
        for _ in range(60):
            t = int(env.song_step[0])
            shown = obs[0, term["start"] : term["start"] + term["size"]].numpy().reshape(n, 12)
            want = np.zeros((n, 12), dtype=np.float32)
            for k in range(n):
                if 0 <= t + k < chain.num_steps:
                    want[k] = rows[t + k]
            np.testing.assert_array_equal(shown, want)
            seen += int(want.any())
            obs = env.step(torch.zeros(1, 15))["actor"]
        assert seen > 40  # the windows checked held strikes
    finally:
        env.close()


def test_the_schedule_is_shown_with_the_contact_goals():
    with pytest.raises(UsageError, match="stick schedule"):
        TaskOptions(observation="phase", observe_sticks=True).validate()
