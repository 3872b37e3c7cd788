"""The drum roll with velocities: marker areas from the velocities, shapes checked."""

import numpy as np
import pytest

from robot_drummer.render.plots import plot_drumroll


def test_drumroll_with_velocities(tmp_path):
    targets = np.zeros((100, 6), bool)
    targets[[10, 30, 50], [0, 3, 0]] = True
    executed = targets.copy()
    executed[50, 0], executed[60, 1] = False, True  # a miss and a wrong hit
    tv = np.where(targets, 100, 0)
    pv = np.where(executed, 40, 0)
    path = plot_drumroll(targets, 50.0, tmp_path / "roll.png", executed, "t", tv, pv)
    assert path.stat().st_size > 1000
    with pytest.raises(ValueError, match="target_velocities"):
        plot_drumroll(targets, 50.0, tmp_path / "bad.png", executed, target_velocities=tv[:10])
    assert not (tmp_path / "bad.png").exists()
