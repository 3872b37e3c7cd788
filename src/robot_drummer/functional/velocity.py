"""The impact → MIDI velocity model: how loud a simulated strike is, as an electronic kit reads it.

A strike's loudness is measured by the **peak normal force** of the tip/head contact in the hit's
control step — the number both backends' hit detectors already report per hit
(:mod:`robot_drummer.functional.hits`), and what an electronic kit's piezo trigger senses (the
Groove MIDI Dataset was recorded on one, so its velocities are that kind of measurement). Tip
speed at contact was the alternative. It would need a new sensor in both backends, and the sweep
of ``bench/velocity_calibration.py`` shows strokes it cannot tell apart: from the lowest lifts the
tip creeps onto the head at one speed while the PD push, and the force, grow with the strike depth.

The curve is logarithmic, per drum (a kit module's per-pad sensitivity)::

    velocity = clip(round(1 + 126 · ln(F / F_soft[d]) / ln(F_loud[d] / F_soft[d])), 1, 127)

``F_soft[d]`` and ``F_loud[d]`` are the robot's playing range on drum d, measured by
``bench/velocity_calibration.py``: the median peak force of the planner's strikes when it plays
a set of Groove MIDI Dataset train beats with every target at velocity 1 (its softest strokes that
land on time) and at velocity 127 (its loudest). Equal force ratios give equal velocity steps, as
loudness in decibels grows with the log of the impact. The numbers in :data:`CALIBRATED` are that
bench's (BENCHMARKS.md, "Impact → velocity calibration"); they belong to the default drummer and kit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from robot_drummer.music.kit import NUM_DRUMS, PEDALS


@dataclass(frozen=True)
class VelocityCurve:
    """Per-drum log map from peak force (N) to MIDI velocity (see the module docstring)."""

    soft_n: tuple[float, ...]  # F_soft per drum (kit order; the pedals' curve: PEDALS order): velocity 1
    loud_n: tuple[float, ...]  # F_loud per drum: velocity 127

    def __post_init__(self) -> None:
        if len(self.soft_n) != len(self.loud_n) or len(self.soft_n) not in (NUM_DRUMS, len(PEDALS)):
            raise ValueError(f"soft_n and loud_n must have {NUM_DRUMS} forces (kit order) or {len(PEDALS)} (pedals)")
        if not all(0 < a < b for a, b in zip(self.soft_n, self.loud_n, strict=True)):
            raise ValueError(f"need 0 < soft_n < loud_n per drum, got {self.soft_n}, {self.loud_n}")


# bench/velocity_calibration.py on the default drummer and kit (snare, tom1, tom2, hi-hat, crash, ride).
CALIBRATED = VelocityCurve(soft_n=(6.4, 12.0, 14.4, 6.5, 6.9, 6.1), loud_n=(18.9, 30.8, 45.3, 22.5, 15.1, 14.9))
# The full kit's pedals (kick beater on the bass drum head, hi-hat pedal on its stop): the peak force of the feet
# planner's softest and loudest press from rest (``bench/full_kit.py --calibrate``).
PEDAL_CURVE = VelocityCurve(soft_n=(20.9, 12.9), loud_n=(86.9, 35.0))


def force_to_velocity(force: Any, drum: Any, curve: VelocityCurve = CALIBRATED) -> Any:
    """MIDI velocity (1–127, rounded) of strikes with peak force ``force`` (N) on drums ``drum`` (kit
    index), elementwise (NumPy arrays or torch tensors, broadcast; scalars give an int)."""
    if isinstance(force, torch.Tensor):
        soft = torch.tensor(curve.soft_n, dtype=force.dtype, device=force.device)[drum]
        loud = torch.tensor(curve.loud_n, dtype=force.dtype, device=force.device)[drum]
        v = 1 + 126 * torch.log(torch.maximum(force, soft) / soft) / torch.log(loud / soft)
        return torch.clamp(torch.round(v), 1, 127)
    drum = np.asarray(drum)
    soft, loud = np.asarray(curve.soft_n)[drum], np.asarray(curve.loud_n)[drum]
    f = np.maximum(np.asarray(force, dtype=float), soft)
    v = np.clip(np.round(1 + 126 * np.log(f / soft) / np.log(loud / soft)), 1, 127)
    return int(v) if v.ndim == 0 else v.astype(np.int64)


def velocity_to_force(velocity: float, drum: int, curve: VelocityCurve = CALIBRATED) -> float:
    """The peak force (N) the curve maps to ``velocity`` on ``drum`` (its inverse, before rounding)."""
    v = min(127.0, max(1.0, float(velocity)))
    soft, loud = curve.soft_n[drum], curve.loud_n[drum]
    return soft * math.exp((v - 1) / 126 * math.log(loud / soft))
