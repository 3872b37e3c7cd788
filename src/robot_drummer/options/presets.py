"""The named configurations of a run (presets): a name and the settings it gives, in plain sight.

A :class:`Preset` is a set of field values (dotted from the run: ``task.tolerance_steps``,
``task.rewards.restrike``, ``ppo.learning_rate``) applied on top of the dataclass defaults,
before the settings the user gives (a ``train`` flag, a spec's ``task``/``ppo`` table: those
win). ``train --preset NAME --help`` shows its values as the flags' defaults, and ``run.json``
records the preset's name (``RunConfig.preset``) beside the values that resulted.

* ``paper`` — the dataclass defaults, nothing changed: the paper's exact-step contact reward
  (the default);
* ``fast`` — strikes within ±1 control step count as correct and re-strikes of a drum within
  ``restrike_window`` steps cost 0.5: learns visibly on a CPU in minutes
  (BENCHMARKS.md, "Time to F1 on both training backends"). Evaluation always uses the paper's metric.

The CLI (``train --preset``), experiment specs (a variant's ``preset``) and the benchmarks share them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from robot_drummer.options.fields import Setting, apply, settings
from robot_drummer.options.ppo import PPOOptions
from robot_drummer.options.task import TaskOptions

PresetName = Literal["paper", "fast"]
PRESET_NAMES: tuple[str, ...] = get_args(PresetName)
DEFAULT_PRESET: PresetName = "paper"


def _known() -> dict[str, Setting]:
    return {s.path: s for s in (*settings(TaskOptions, "task."), *settings(PPOOptions, "ppo."))}


@dataclass(frozen=True)
class Preset:
    """A named configuration: ``values`` (dotted task/PPO settings) on top of the dataclass defaults."""

    name: str
    summary: str  # what it is for, one clause
    values: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        known = _known()
        for path, value in self.values.items():
            if path not in known:
                raise TypeError(f"preset {self.name}: {path} is not a task or PPO setting")
            if known[path].kind is bool:  # the flag is spelled from the dataclass default: it could not undo it
                raise TypeError(f"preset {self.name}: {path} is a switch; a preset sets values, not switches")
            known[path].check(value)

    def task(self, opts: TaskOptions) -> TaskOptions:
        """``opts`` with the preset's task values (its ``task.*`` settings) set."""
        return apply(opts, {k.removeprefix("task."): v for k, v in self.values.items() if k.startswith("task.")})

    def __call__(self, opts: TaskOptions) -> TaskOptions:  # a preset used to be a function TaskOptions -> TaskOptions
        return self.task(opts)

    def describe(self, spell: Any = str) -> str:
        """``name: summary (values)``, each setting spelled by ``spell`` (the CLI: its flag)."""
        shown = " ".join(f"{spell(k)} {_shown(v)}" for k, v in self.values.items()) or "the dataclass defaults"
        return f"{self.name}: {self.summary} ({shown})"


def _shown(value: Any) -> str:
    if isinstance(value, tuple):
        return " ".join(map(_shown, value))
    return f"{value:g}" if isinstance(value, float) else str(value)


PRESETS: dict[str, Preset] = {
    "paper": Preset("paper", "exact-step credit, no re-strike penalty (the default)"),
    "fast": Preset(
        "fast",
        "±1-step credit and a re-strike penalty of 0.5 (learns faster on a CPU)",
        {"task.tolerance_steps": 1, "task.rewards.restrike": -0.5},
    ),
}
if tuple(PRESETS) != PRESET_NAMES or any(k != p.name for k, p in PRESETS.items()):
    raise TypeError("PRESETS and PresetName name different presets")


def preset_values(name: str) -> dict[str, Any]:
    """The settings preset ``name`` gives (a copy)."""
    return dict(PRESETS[name].values)


def preset_help(spell: Any = str) -> str:
    """One line describing every preset and its values (``spell``: how a setting is named)."""
    return "; ".join(p.describe(spell) for p in PRESETS.values())


__all__ = ["DEFAULT_PRESET", "PRESETS", "PRESET_NAMES", "Preset", "PresetName", "preset_help", "preset_values"]
