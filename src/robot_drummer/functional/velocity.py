"""The impact → MIDI velocity model: how loud a simulated strike is, as an electronic kit reads it.

A strike's loudness is measured by the **peak normal force** of the tip/head contact in the hit's
control step — the number both backends' hit detectors already report per hit
(:mod:`robot_drummer.functional.hits`), and what an electronic kit's piezo trigger senses (the
Groove MIDI Dataset was recorded on one, so its velocities are that kind of measurement). Tip
speed at contact was the alternative. It would need a new sensor in both backends, and the sweep
of ``bench/velocity_calibration.py`` shows strokes it cannot tell apart: from the lowest lifts the
tip creeps onto the head at one speed while the PD push, and the force, grow with the strike depth.

The curve is logarithmic, per drum (a kit module's per-pad sensitivity)::

    velocity = clip(round(1 + 126 · ln(F / F_min) / ln(F_full[d] / F_min)), 1, 127)

``F_min`` is the hit threshold (the softest strike that counts is velocity 1) and ``F_full[d]`` the
hardest stroke the planner's poses play on drum d in that sweep (velocity 127): equal force ratios
give equal velocity steps, as loudness in decibels grows with the log of the impact. The numbers
in :data:`CALIBRATED` are the sweep's (BENCHMARKS.md, "Impact → velocity calibration"); they
belong to the default drummer and kit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from robot_drummer.music.kit import NUM_DRUMS


@dataclass(frozen=True)
class VelocityCurve:
    """Per-drum log map from peak force (N) to MIDI velocity (see the module docstring)."""

    threshold_n: float  # F_min: the hit threshold (TaskOptions.force_threshold's default)
    full_scale_n: tuple[float, ...]  # F_full per drum (kit order): velocity 127

    def __post_init__(self) -> None:
        if len(self.full_scale_n) != NUM_DRUMS or min(self.full_scale_n) <= self.threshold_n:
            raise ValueError(f"full_scale_n must be {NUM_DRUMS} forces above threshold_n, got {self.full_scale_n}")


# bench/velocity_calibration.py on the default drummer and kit (snare, tom1, tom2, hi-hat, crash, ride).
CALIBRATED = VelocityCurve(threshold_n=5.0, full_scale_n=(19.3, 51.9, 46.9, 22.2, 10.3, 9.1))


def force_to_velocity(force: Any, drum: Any, curve: VelocityCurve = CALIBRATED) -> Any:
    """MIDI velocity (1–127, rounded) of strikes with peak force ``force`` (N) on drums ``drum`` (kit
    index), elementwise (NumPy arrays or torch tensors, broadcast; scalars give an int)."""
    if isinstance(force, torch.Tensor):
        full = torch.tensor(curve.full_scale_n, dtype=force.dtype, device=force.device)[drum]
        f = torch.clamp(force, min=curve.threshold_n)
        v = 1 + 126 * torch.log(f / curve.threshold_n) / torch.log(full / curve.threshold_n)
        return torch.clamp(torch.round(v), 1, 127)
    f = np.maximum(np.asarray(force, dtype=float), curve.threshold_n)
    full = np.asarray(curve.full_scale_n)[np.asarray(drum)]
    v = np.clip(np.round(1 + 126 * np.log(f / curve.threshold_n) / np.log(full / curve.threshold_n)), 1, 127)
    return int(v) if v.ndim == 0 else v.astype(np.int64)


def velocity_to_force(velocity: float, drum: int, curve: VelocityCurve = CALIBRATED) -> float:
    """The peak force (N) the curve maps to ``velocity`` on ``drum`` (its inverse, before rounding)."""
    v = min(127.0, max(1.0, float(velocity)))
    full = curve.full_scale_n[drum]
    return curve.threshold_n * math.exp((v - 1) / 126 * math.log(full / curve.threshold_n))
