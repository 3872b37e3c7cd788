"""The drumming env: scripted strikes, the hit sensor, the song command, observation variants."""

import numpy as np
import pytest
import torch

from robot_drummer.functional.hits import advance_hits
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.options.task import TaskOptions
from robot_drummer.runs import make_env
from robot_drummer.scene_cfg import DEFAULT_POSE, KitCfg
from robot_drummer.sim.ik import solve_tip_ik
from robot_drummer.sim.robot import ACTUATED_JOINTS, drummer_spec

SN = DRUM_INDEX["snare"]


def _chain():
    # Snare every 0.5 s (25 steps) for 4 s, hi-hat in between.
    t = np.arange(8) * 0.5 + 0.4
    return ContactChain.from_hits(
        np.concatenate([t, t + 0.25]), np.array([SN] * 8 + [DRUM_INDEX["hihat"]] * 8), fps=50, duration_s=5.0
    )


@pytest.fixture(scope="module")
def env():
    e = make_env(_chain(), TaskOptions(num_envs=2, music_state_init=False, segment_seconds=2.0), "cpu").unwrapped
    yield e
    e.close()


def _strike_action(target_offset_z: float) -> torch.Tensor:
    m = drummer_spec().compile()
    q0 = np.array([DEFAULT_POSE[j] for j in ACTUATED_JOINTS])
    centre = KitCfg().heads()["snare"][0]
    ik = solve_tip_ik(m, "right_stick_tip_site", centre + np.array([0, 0, target_offset_z]), q0)
    assert ik.converged
    return torch.tensor((ik.qpos - q0) / TaskOptions().action_scale, dtype=torch.float32)


@pytest.mark.slow
def test_one_swing_into_the_snare_is_one_hit_and_resting_adds_none(env):
    env.reset()
    a = _strike_action(-0.03).expand(2, -1)  # aim 3 cm below the head: press and stay
    hits = []
    for _ in range(40):
        env.step(a)
        d = env.scene["drum_hits"].data
        hits.append((d.hits[0].clone(), d.peak_force[0].clone()))
    snare_right = [i for i, (h, _) in enumerate(hits) if h[1, SN]]
    assert len(snare_right) == 1, snare_right
    step = snare_right[0]
    assert 1 <= step <= 15
    assert hits[step][1][1, SN] > 5.0  # peak force above the threshold
    total = sum(int(h.sum()) for h, _ in hits)
    assert total == 1  # nothing else was hit, and resting on the head is no new hit
    assert env.scene["drum_hits"].engaged[0, 1, SN]  # still resting on it


def test_hit_state_machine_sees_one_substep_tap_and_ignores_wobble():
    engaged = torch.zeros(1, dtype=torch.bool)
    seq = [  # (touching, force) per substep
        (False, 0.0),
        (True, 20.0),
        (False, 0.0),  # one-substep tap → 1 hit
        (True, 2.0),
        (True, 8.0),
        (True, 3.0),
        (True, 9.0),
        (False, 0.0),  # wobble around 5 N → 1 hit
        (True, 1.0),
        (True, 1.0),  # light rest → no hit
    ]
    onsets = []
    for touching, force in seq:
        onset, engaged = advance_hits(engaged, torch.tensor([touching]), torch.tensor([force]), 5.0)
        onsets.append(bool(onset))
    assert onsets == [False, True, False, False, True, False, False, False, False, False]


@pytest.mark.slow
def test_song_command_segments_and_lookahead(env):
    env.reset()
    song = env.command_manager.get_term("song")
    chain = _chain()
    assert song.num_segments >= 2
    # Without music state init every episode starts lead-in steps before its segment's first contact.
    for i in range(2):
        seg = int(song.segment[i])
        assert int(song.step[i]) == int(song.contact_steps[song.seg_first[seg]]) - 10
    goals = song.goals(song.lookahead)  # [B, L+1, 6]
    assert goals.shape == (2, 26, 6)
    s0 = int(song.step[0])
    expected = chain.targets[max(s0, 0) : s0 + 26]
    expected = np.pad(expected, ((max(0, -s0), 0), (0, 0)))[:26]
    end = int(song.seg_end_step[song.segment[0]])
    expected[np.arange(s0, s0 + 26) > end] = 0  # zero-padded past the segment end
    np.testing.assert_array_equal(goals[0].numpy(), expected)
    obs = env.observation_manager.compute()["actor"]
    assert obs.shape[-1] == 45 + 24 + 26 * 6


def test_music_state_init_and_phase_variant():
    chain = _chain()
    e = make_env(chain, TaskOptions(num_envs=16, observation="phase", segment_seconds=10.0), "cpu").unwrapped
    try:
        e.reset()
        song = e.command_manager.get_term("song")
        starts = set((song.step + 10).tolist())
        assert len(starts) > 3 and starts <= set(chain.steps.tolist())  # random contact steps
        obs = e.observation_manager.compute()["actor"]
        assert obs.shape[-1] == 45 + 24 + 1
        assert torch.all(song.phase == 0)
        for _ in range(5):
            e.step(torch.zeros(16, 15))
        assert torch.all(song.phase > 0)
    finally:
        e.close()
