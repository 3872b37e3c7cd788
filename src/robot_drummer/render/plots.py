"""Drum-roll plots (time × drum), like the paper's Figure 5.

``plot_drumroll`` draws the target contact steps of a chain and, when given,
the executed hits, marking correct, wrong and missed strikes differently.
Files are written atomically (temporary file, then rename).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robot_drummer.atomic import save_figure
from robot_drummer.music.kit import DRUMS, NUM_DRUMS

DRUM_COLORS = ("#2e8b57", "#a0522d", "#8b0000", "#ff8c00", "#6b4226", "#b22222")


def plot_drumroll(
    targets: np.ndarray,
    fps: float,
    path: str | Path,
    executed: np.ndarray | None = None,
    title: str = "",
) -> Path:
    """Write a drum-roll PNG.

    Args:
        targets: ``[T, 6]`` 0/1 target strikes per control step.
        fps: control rate (steps per second), for the time axis.
        path: output PNG path.
        executed: optional ``[T, 6]`` 0/1 executed hits.
        title: figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    targets = np.asarray(targets) > 0
    if targets.ndim != 2 or targets.shape[1] != NUM_DRUMS:
        raise ValueError(f"targets must be [T, {NUM_DRUMS}], got {targets.shape}")
    t_steps = targets.shape[0]
    width = float(np.clip(t_steps / fps * 0.6, 6.0, 30.0))
    fig, ax = plt.subplots(figsize=(width, 3.2), dpi=100)
    for d in range(NUM_DRUMS):
        ax.axhline(d, color="#dddddd", lw=0.8, zorder=0)
    if executed is None:
        s, d = np.nonzero(targets)
        ax.scatter(s / fps, d, c=[DRUM_COLORS[i] for i in d], marker="s", s=28, label="target", zorder=2)
    else:
        executed = np.asarray(executed) > 0
        if executed.shape != targets.shape:
            raise ValueError("executed must have the same shape as targets")
        correct, wrong, missed = targets & executed, executed & ~targets, targets & ~executed
        for mask, marker, color, label, face in (
            (correct, "o", "#1f9e3a", "correct", None),
            (missed, "o", "#d62728", "missed", "none"),
            (wrong, "x", "#555555", "wrong", None),
        ):
            s, d = np.nonzero(mask)
            text = f"{label} ({mask.sum()})"
            if face == "none":
                ax.scatter(s / fps, d, facecolors="none", edgecolors=color, marker=marker, s=30, label=text, zorder=3)
            else:
                ax.scatter(s / fps, d, c=color, marker=marker, s=30, label=text, zorder=3)
        ax.legend(loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
    ax.set_yticks(range(NUM_DRUMS), DRUMS)
    ax.set_ylim(-0.7, NUM_DRUMS - 0.3)
    ax.set_xlim(-0.1, max(t_steps / fps, 1e-3) + 0.1)  # margin: edge strikes stay visible
    ax.set_xlabel("time (s)")
    if title:
        ax.set_title(title)
    return save_figure(fig, path)
