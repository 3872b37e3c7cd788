"""The named task variants (presets): a preset is a function ``TaskOptions -> TaskOptions``.

The CLI (``train --preset``), experiment specs and the benchmarks share them from here.

* ``paper`` — the paper's exact-step contact reward (the default);
* ``fast`` — strikes within ±1 control step count as correct and re-strikes
  of a drum within 3 steps cost 0.5: learns visibly on a CPU in minutes
  (BENCHMARKS.md, "Time to F1 on both training backends"). Evaluation always uses the paper's metric.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from robot_drummer.options.task import TaskOptions


def paper_preset(opts: TaskOptions) -> TaskOptions:
    """paper: exact-step credit, no re-strike penalty (the default)."""
    return opts.replace(tolerance_steps=0, rewards=dataclasses.replace(opts.rewards, restrike=0.0))


def fast_preset(opts: TaskOptions) -> TaskOptions:
    """fast: ±1-step credit and a re-strike penalty of 0.5 (learns faster on a CPU)."""
    return opts.replace(tolerance_steps=1, rewards=dataclasses.replace(opts.rewards, restrike=-0.5))


PRESETS: dict[str, Callable[[TaskOptions], TaskOptions]] = {"paper": paper_preset, "fast": fast_preset}
DEFAULT_PRESET = "paper"


def preset_help() -> str:
    """One line describing every preset (from their docstrings)."""
    return "; ".join((fn.__doc__ or name).strip().rstrip(".") for name, fn in PRESETS.items())
