"""A play env's observation noise: the sensed rows only, the draws of a generator seeded by ``seed`` from the
caller's reset on (the robustness suite's noisy worlds are reproducible by their seed)."""

from __future__ import annotations

import torch

from robot_drummer.mdp.terms import TERMS
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.perturb import Perturbation
from robot_drummer.options.task import TaskOptions


def test_play_noise_is_the_seeded_stream_on_the_sensed_rows_from_the_first_reset():
    chain, task, sigma, seed = load_song("builtin:rock-beat").chain, TaskOptions(), 0.05, 3
    noisy = NativePlayEnv(chain, task, 2, nthread=1, perturbation=Perturbation(observation_noise=sigma), seed=seed)
    clean = NativePlayEnv(chain, task, 2, nthread=1, seed=seed)
    try:
        gen = torch.Generator().manual_seed(seed)
        for obs_noisy, obs_clean in ((noisy.reset(), clean.reset()), (noisy.step(torch.zeros(2, 15)), None)):
            if obs_clean is None:
                obs_clean = clean.step(torch.zeros(2, 15))
            start = 0
            for name in noisy.terms:
                row = TERMS.observation(name)
                width = row.size(task)
                got = obs_noisy["actor"][:, start : start + width] - obs_clean["actor"][:, start : start + width]
                want = sigma * torch.randn((2, width), generator=gen) if row.sensed else torch.zeros(2, width)
                torch.testing.assert_close(got, want, atol=1e-5, rtol=0)
                start += width
    finally:
        noisy.close()
        clean.close()
