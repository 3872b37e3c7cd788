"""Coloured exploration noise (``train --noise-beta B``): unit variance, spectrum ∝ 1/f^β, a Gaussian head otherwise."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch.distributions import Normal

from robot_drummer.options.ppo import PPOOptions
from robot_drummer.tasks.drumming.rl.noise import ColouredGaussianDistribution, powerlaw_noise


def _lag1(x: torch.Tensor) -> float:
    """Mean lag-1 autocorrelation of ``[T, M]`` sequences."""
    x = x - x.mean(0)
    return float(((x[1:] * x[:-1]).mean(0) / x.var(0, unbiased=False)).mean())


@pytest.mark.parametrize("steps", [512, 511])
def test_power_law_noise_has_unit_variance_and_the_spectrum_it_is_asked_for(steps):
    gen = torch.Generator().manual_seed(0)
    for beta in (0.0, 0.5, 1.0):
        x = powerlaw_noise(beta, steps, (400,), gen)  # 400 sequences
        assert x.shape == (steps, 400)
        assert float(x.var()) == pytest.approx(1.0, abs=0.06), beta
        psd = (torch.fft.rfft(x, dim=0).abs() ** 2).mean(1)[1:]
        f = torch.fft.rfftfreq(steps)[1:]
        slope = np.polyfit(np.log(f.numpy()), np.log(psd.numpy()), 1)[0]
        assert slope == pytest.approx(-beta, abs=0.1), (beta, slope)
    white, pink = powerlaw_noise(0.0, steps, (400,), gen), powerlaw_noise(1.0, steps, (400,), gen)
    assert abs(_lag1(white)) < 0.02 and _lag1(pink) > 0.3


def test_the_coloured_head_samples_correlated_noise_with_gaussian_log_probabilities():
    head = ColouredGaussianDistribution(3, beta=1.0, horizon=256, seed=4, init_std=0.3)
    mean = torch.zeros(500, 3)
    head.update(mean)
    samples = torch.stack([head.sample() for _ in range(200)])  # [T, N, D]
    assert float(samples.std()) == pytest.approx(0.3, rel=0.1)
    assert _lag1(samples.reshape(200, -1)) > 0.3  # white noise: ≈ 0
    a = samples[5]
    want = Normal(mean, torch.full_like(mean, 0.3)).log_prob(a).sum(-1)
    torch.testing.assert_close(head.log_prob(a), want)
    head.update(torch.zeros(7, 3))  # another batch size (e.g. a validation or a clone) starts its own noise
    assert head.sample().shape == (7, 3)
    with pytest.raises(ValueError):
        ColouredGaussianDistribution(3, beta=-1.0)


def test_noise_beta_chooses_the_actors_head():
    from robot_drummer.runs import make_actor

    white = make_actor(PPOOptions(), 10, 15)
    coloured = make_actor(PPOOptions(noise_beta=0.5), 10, 15)
    assert type(white.distribution).__name__ == "GaussianDistribution"
    assert isinstance(coloured.distribution, ColouredGaussianDistribution) and coloured.distribution.beta == 0.5
    assert white.state_dict().keys() == coloured.state_dict().keys()  # the same checkpoint layout
    assert float(coloured.distribution.std_param[0]) == pytest.approx(PPOOptions().init_std)


@pytest.mark.slow
def test_ppo_trains_and_resumes_with_coloured_noise(tmp_path):
    import csv

    from robot_drummer.cli import main

    run = tmp_path / "run"
    new = ["--song", "builtin:rock-beat", "--noise-beta", "0.5", "--num-envs", "8", "--eval-every", "0"]
    assert main(["train", *new, "--iterations", "2", "--run-dir", str(run), "--no-progress"]) == 0
    assert main(["train", "--resume", str(run), "--iterations", "2", "--no-progress"]) == 0
    with open(run / "progress.csv", newline="") as fh:
        assert [int(r["iteration"]) for r in csv.DictReader(fh)] == [0, 1, 2, 3]
