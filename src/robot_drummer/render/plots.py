"""Drum-roll plots (time × drum), like the paper's Figure 5.

``plot_drumroll`` draws the target contact steps of a chain and, when given,
the executed hits, marking correct, wrong and missed strikes differently.
Given velocities, a marker's area grows with the MIDI velocity: a played
strike is a filled dot of its played velocity inside a ring of the target's.
Files are written atomically (temporary file, then rename).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robot_drummer.atomic import save_figure
from robot_drummer.music.kit import DRUMS, NUM_DRUMS

DRUM_COLORS = ("#2e8b57", "#a0522d", "#8b0000", "#ff8c00", "#6b4226", "#b22222", "#4b0082", "#b8860b")  # + pedals


def _velocities(v: np.ndarray | None, shape: tuple[int, ...], name: str) -> np.ndarray | None:
    if v is None:
        return None
    v = np.asarray(v, dtype=float)
    if v.shape != shape:
        raise ValueError(f"{name} must have the shape of targets {shape}, got {v.shape}")
    return v


def _area(velocities: np.ndarray | None, s: np.ndarray, d: np.ndarray, default: float) -> np.ndarray | float:
    """Marker areas (pt²): from 6 at velocity 1 to 90 at 127, or ``default`` without velocities."""
    if velocities is None:
        return default
    return 6.0 + 84.0 * np.clip(velocities[s, d], 1, 127) / 127.0


def plot_drumroll(
    targets: np.ndarray,
    fps: float,
    path: str | Path,
    executed: np.ndarray | None = None,
    title: str = "",
    target_velocities: np.ndarray | None = None,
    played_velocities: np.ndarray | None = None,
    names: tuple[str, ...] = DRUMS,
) -> Path:
    """Write a drum-roll PNG.

    Args:
        targets: ``[T, D]`` 0/1 target strikes per control step, a column per drum of ``names`` (the six stick
            drums; on the full kit, + the pedals).
        fps: control rate (steps per second), for the time axis.
        path: output PNG path.
        executed: optional ``[T, 6]`` 0/1 executed hits.
        title: figure title.
        target_velocities / played_velocities: optional ``[T, 6]`` MIDI velocities (marker areas).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PathCollection

    targets = np.asarray(targets) > 0
    n = len(names)
    if targets.ndim != 2 or targets.shape[1] != n:
        raise ValueError(f"targets must be [T, {n}], got {targets.shape}")
    t_steps = targets.shape[0]
    tv = _velocities(target_velocities, targets.shape, "target_velocities")
    pv = _velocities(played_velocities, targets.shape, "played_velocities")
    width = float(np.clip(t_steps / fps * 0.6, 6.0, 30.0))
    fig, ax = plt.subplots(figsize=(width, 3.2 * max(1.0, n / NUM_DRUMS)), dpi=100)
    for d in range(n):
        ax.axhline(d, color="#dddddd", lw=0.8, zorder=0)
    if executed is None:
        s, d = np.nonzero(targets)
        ax.scatter(s / fps, d, c=[DRUM_COLORS[i] for i in d], marker="s", s=_area(tv, s, d, 28), label="target")
    else:
        executed = np.asarray(executed) > 0
        if executed.shape != targets.shape:
            raise ValueError("executed must have the same shape as targets")
        correct, wrong, missed = targets & executed, executed & ~targets, targets & ~executed
        if tv is not None and pv is not None:  # the target's velocity as a ring round the played dot
            s, d = np.nonzero(correct)
            ax.scatter(s / fps, d, facecolors="none", edgecolors="#888888", s=_area(tv, s, d, 30), lw=0.6, zorder=2)
        for mask, marker, color, label, face, vel in (
            (correct, "o", "#1f9e3a", "correct", None, pv),
            (missed, "o", "#d62728", "missed", "none", tv),
            (wrong, "x", "#555555", "wrong", None, pv),
        ):
            s, d = np.nonzero(mask)
            text = f"{label} ({mask.sum()})"
            area = _area(vel, s, d, 30)
            if face == "none":
                ax.scatter(s / fps, d, facecolors="none", edgecolors=color, marker=marker, s=area, label=text, zorder=3)
            else:
                ax.scatter(s / fps, d, c=color, marker=marker, s=area, label=text, zorder=3)
        legend = ax.legend(loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
        for handle in legend.legend_handles:  # one size in the legend whatever the velocities
            if isinstance(handle, PathCollection):
                handle.set_sizes([30])
    if tv is not None or pv is not None:
        ax.text(0.0, 1.02, "marker area: MIDI velocity (ring: target)", transform=ax.transAxes, fontsize=7)
    ax.set_yticks(range(n), names)
    ax.set_ylim(-0.7, n - 0.3)
    ax.set_xlim(-0.1, max(t_steps / fps, 1e-3) + 0.1)  # margin: edge strikes stay visible
    ax.set_xlabel("time (s)")
    if title:
        ax.set_title(title)
    return save_figure(fig, path)
