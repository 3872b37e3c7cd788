"""Temporally correlated (coloured) exploration noise for PPO: ``train --noise-beta B``.

rsl_rl's Gaussian head draws each step's action noise independently (white noise, β = 0). A strike is
a motion over several control steps, and independent noise on every step shakes it without moving it;
noise with a power spectrum ∝ 1/f^β (β > 0: more power at low frequencies) keeps its direction for a
few steps, so a whole stroke is explored earlier or later, deeper or shallower. Hollenstein et al.
(2024, "Colored noise in PPO") found β ≈ 0.5 best for PPO across tasks.

:class:`ColouredGaussianDistribution` is rsl_rl's :class:`~rsl_rl.modules.distribution.GaussianDistribution`
with one change: :meth:`sample` adds ``std × ε_t`` where ε is, per env and action dimension, a sequence
of unit-variance power-law noise drawn ``horizon`` steps at a time (Timmer & König 1995). Each ε_t is
marginally N(0, 1), so the log-probabilities, the entropy and PPO's update are the Gaussian's.
"""

from __future__ import annotations

import torch
from rsl_rl.modules.distribution import GaussianDistribution


def powerlaw_noise(beta: float, steps: int, shape: tuple[int, ...], generator: torch.Generator) -> torch.Tensor:
    """``[steps, *shape]`` Gaussian noise, unit variance, power spectral density ∝ 1/f^β along the first axis
    (β = 0: white). Random Fourier amplitudes and phases (Timmer & König 1995), then the inverse real FFT,
    normalized by the exact standard deviation of that sum."""
    freqs = torch.fft.rfftfreq(steps)
    scale = freqs.clamp_min(1.0 / steps) ** (-beta / 2.0)  # the zero frequency as the lowest one
    shape_f = (len(freqs), *shape)
    real = torch.randn(shape_f, generator=generator)
    imag = torch.randn(shape_f, generator=generator)
    imag[0] = 0.0  # the mean is real
    if steps % 2 == 0:
        imag[-1] = 0.0  # and so is the Nyquist component
    view = (-1, *([1] * len(shape)))
    spectrum = torch.complex(real, imag) * scale.view(view)
    x = torch.fft.irfft(spectrum, n=steps, dim=0)
    # Var x_t = (s_0² + 4 Σ_{0<k<n/2} s_k² + s_{n/2}²) / n² for the irfft of n points (s_{n/2}: n even).
    inner = scale[1:-1] if steps % 2 == 0 else scale[1:]
    var = scale[0] ** 2 + 4.0 * (inner**2).sum() + (scale[-1] ** 2 if steps % 2 == 0 else 0.0)
    return x / (var.sqrt() / steps)


class ColouredGaussianDistribution(GaussianDistribution):
    """rsl_rl's Gaussian head whose samples carry power-law noise in time (module docstring)."""

    def __init__(self, output_dim: int, beta: float = 0.5, horizon: int = 1024, seed: int = 0, **kwargs) -> None:
        super().__init__(output_dim, **kwargs)
        if beta < 0 or horizon < 2:
            raise ValueError("beta must be >= 0 and horizon >= 2")
        self.beta, self.horizon = beta, horizon
        self._generator = torch.Generator().manual_seed(seed)
        self._noise: torch.Tensor | None = None  # [horizon, N, D]
        self._t = 0

    def sample(self) -> torch.Tensor:
        """The mean plus std × the next step of each env's coloured noise (a batch of another size starts anew)."""
        dist = self._distribution
        assert dist is not None, "update() first"
        n = dist.mean.shape[0]
        if self._noise is None or self._noise.shape[1] != n or self._t >= self.horizon:
            self._noise = powerlaw_noise(self.beta, self.horizon, (n, self.output_dim), self._generator)
            self._t = 0
        eps = self._noise[self._t].to(dist.mean.device, dist.mean.dtype)
        self._t += 1
        with torch.no_grad():  # as Normal.sample()
            return dist.mean + dist.stddev * eps
