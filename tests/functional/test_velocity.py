"""The impact → MIDI velocity curve: its ends, its monotonicity, NumPy and torch alike, its inverse."""

import numpy as np
import pytest
import torch

from robot_drummer.functional.velocity import CALIBRATED, VelocityCurve, force_to_velocity, velocity_to_force
from robot_drummer.music.kit import NUM_DRUMS

CURVE = VelocityCurve(soft_n=(6.0,) * NUM_DRUMS, loud_n=(24.0, 48.0, 48.0, 24.0, 12.0, 12.0))


def test_the_playing_range_spans_the_midi_range():
    for d in range(NUM_DRUMS):
        assert force_to_velocity(CURVE.soft_n[d], d, CURVE) == 1
        assert force_to_velocity(CURVE.loud_n[d], d, CURVE) == 127
        assert force_to_velocity(0.0, d, CURVE) == 1  # below the range: the softest
        assert force_to_velocity(10 * CURVE.loud_n[d], d, CURVE) == 127  # above: clipped
    # Log curve: the geometric mean of the ends is the middle velocity (64).
    assert force_to_velocity(12.0, 0, CURVE) == 64


def test_monotone_in_force_per_drum():
    f = np.geomspace(1.0, 200.0, 400)
    for d in range(NUM_DRUMS):
        v = force_to_velocity(f, np.full(f.shape, d))
        assert np.all(np.diff(v) >= 0) and v.min() == 1 and v.max() == 127


def test_numpy_and_torch_agree():
    rng = np.random.default_rng(0)
    f = rng.uniform(0.0, 80.0, (50, 2, NUM_DRUMS))
    drums = np.broadcast_to(np.arange(NUM_DRUMS), f.shape)
    a = force_to_velocity(f, drums)
    b = force_to_velocity(torch.tensor(f), torch.tensor(drums.copy()))
    assert np.array_equal(a, b.numpy().astype(np.int64))


def test_inverse():
    for d in range(NUM_DRUMS):
        for v in (1, 30, 64, 100, 127):
            assert force_to_velocity(velocity_to_force(v, d), d) == v


def test_curve_validated():
    with pytest.raises(ValueError):
        VelocityCurve(soft_n=(6.0,) * NUM_DRUMS, loud_n=(5.0,) * NUM_DRUMS)
    with pytest.raises(ValueError):
        VelocityCurve(soft_n=(6.0,) * 5, loud_n=(12.0,) * 5)
    assert all(s < loud for s, loud in zip(CALIBRATED.soft_n, CALIBRATED.loud_n, strict=True))
