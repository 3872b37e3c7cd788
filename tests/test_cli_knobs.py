"""No knob is spelled twice: every task, reward, PPO and run flag of the CLI is a dataclass field.

The parser is built and read back: each train flag that is not one of the command's own
parameters names a setting (:func:`robot_drummer.options.fields.settings`), has that
field's type, choices and default, and sets that field; experiment specs accept the same
settings by field name. Nested dataclass fields (``TaskOptions.rewards``, a frozen one below)
become flags without any code of their own.
"""

from __future__ import annotations

import argparse
import dataclasses
import operator
from dataclasses import dataclass

import pytest

from robot_drummer.cli import build_parser
from robot_drummer.cli.common import FLAGS, GENERATED, RUN_SETTINGS, add_settings, given
from robot_drummer.cli.train import TRAIN_SETTINGS
from robot_drummer.errors import UsageError
from robot_drummer.experiments.spec import variant_settings
from robot_drummer.options.fields import apply, knob, settings, table_changes
from robot_drummer.options.ppo import PPOOptions
from robot_drummer.options.presets import PRESETS
from robot_drummer.options.task import GUIDE_EDGE_MARGIN, GUIDE_PLANNER_TIMING, RewardWeights, TaskOptions
from robot_drummer.planner.params import TIMINGS, PlannerParams
from robot_drummer.runs import RunConfig, new_run_config
from tests.helpers import other_value

# train's own parameters: what to train on and how to run, not settings of the run's options.
TRAIN_PARAMETERS = {
    "help", "song", "mapping", "merge_articulations", "iterations", "max_minutes", "device", "gpu_ids",
    "run_dir", "resume", "preset", "disable_reward", "no_progress",
}  # fmt: skip


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _knob_fields(cls, prefix="") -> set[str]:
    """Every field path of an option dataclass that is a setting (recursing into nested dataclasses)."""
    return {s.path for s in settings(cls, prefix)}


def test_every_train_flag_is_a_field_or_a_command_parameter():
    settings_by_path = {s.path: s for s in RUN_SETTINGS}
    seen = set()
    for action in _subparser("train")._actions:
        if action.dest in TRAIN_PARAMETERS:
            continue
        s = settings_by_path.get(action.dest)
        assert s is not None, f"{action.option_strings}: neither a setting nor one of train's parameters"
        seen.add(s.path)
        flag = f"--no-{s.flag}" if s.kind is bool and s.default else f"--{s.flag}"
        assert action.option_strings == [flag]
        assert action.default is argparse.SUPPRESS  # the value comes from the field when the flag is absent
        if s.kind is not bool:
            assert action.type is s.kind and action.choices == s.choices
            shown = " ".join(map(str, s.default)) if s.many else s.default
            text = (
                f"(default {s.shown})"  # a default something else decides (the device: the backend)
                if s.shown is not None
                else f"(default {shown:g})"
                if isinstance(shown, float)
                else f"(default {'unset' if shown is None else shown})"
            )
            assert text in action.help, (flag, action.help)
    # Every setting of the task, its rewards and PPO has its flag (nothing left unexposed by accident).
    assert _knob_fields(TaskOptions, "task.") | _knob_fields(PPOOptions, "ppo.") <= seen
    assert {f"task.rewards.{f.name}" for f in dataclasses.fields(RewardWeights)} <= seen


# Flags of other commands named like a task/PPO setting, and why they are not that setting.
NOT_THE_SETTING = {
    ("bench", "--num-envs"): "the env counts to time (several), not one run's",
    ("evaluate", "--kit"): "the kit a baseline policy plays and its song is read on (a run plays its own)",
    ("play", "--kit"): "the kit a baseline policy plays and its song is read on (a run plays its own)",
    ("view", "--kit"): "the kit a baseline policy plays and its song is read on (a run plays its own)",
    ("evaluate", "--grip"): "the grip a baseline policy plays with (a run plays with its own)",
    ("play", "--grip"): "the grip a baseline policy plays with (a run plays with its own)",
    ("view", "--grip"): "the grip a baseline policy plays with (a run plays with its own)",
}


def test_no_command_spells_a_setting_by_hand():
    """A flag of another command named like a task/PPO setting is a different knob, with the setting's vocabulary."""
    task_flags = {FLAGS[s.path]: s for s in RUN_SETTINGS if s.path.startswith(("task.", "ppo."))}
    found = set()
    for name in ("evaluate", "play", "view", "export", "experiment", "report", "bench", "analyze", "songs"):
        for action in _subparser(name)._actions:
            for flag in action.option_strings:
                if flag in task_flags:
                    assert (name, flag) in NOT_THE_SETTING, (name, flag)
                    assert action.choices == task_flags[flag].choices and (action.type or str) is task_flags[flag].kind
                    found.add((name, flag))
    assert found == set(NOT_THE_SETTING)
    assert task_flags["--guide-timing"].choices == TIMINGS


def _argv(s, value) -> list[str]:
    if s.kind is bool:
        return [f"--no-{s.flag}" if s.default else f"--{s.flag}"]
    if s.many:
        return [f"--{s.flag}", *map(str, value)]
    return [f"--{s.flag}={value}"]  # "=": argparse reads "-2.5e-07" after a space as a flag


@pytest.mark.parametrize("s", TRAIN_SETTINGS, ids=lambda s: s.path)
def test_each_flag_sets_its_field(s):
    value = other_value(s)
    args = _subparser("train").parse_args(["--song", "builtin:rock-beat", *_argv(s, value)])
    changes = given(args, TRAIN_SETTINGS)
    assert changes == {s.path: value}
    if s.path == "task.drum_kit":  # training on the full kit is not built: refused, naming the setting
        with pytest.raises(UsageError, match="task.drum_kit full: training on the full kit"):
            new_run_config("builtin:rock-beat", changes=changes)
        return
    if s.path in ("task.plan_lead", "task.observe_tracking"):  # they read the planner: refused without one
        with pytest.raises(UsageError, match=f"{s.path.split('.')[1]} .*only with --guidance residual"):
            new_run_config("builtin:rock-beat", changes=changes)
        changes["task.guidance"] = "residual"
    cfg = new_run_config("builtin:rock-beat", changes=changes)
    assert operator.attrgetter(s.path)(cfg) == value


def test_without_flags_the_run_is_the_dataclass_defaults():
    args = _subparser("train").parse_args(["--song", "builtin:rock-beat"])
    assert given(args, TRAIN_SETTINGS) == {}
    cfg = new_run_config("builtin:rock-beat", changes={})
    assert cfg.task == PRESETS["paper"](TaskOptions()) == TaskOptions() and cfg.ppo == PPOOptions()
    assert (cfg.seed, cfg.eval_every, cfg.bc_steps) == (RunConfig(song="x").seed, RunConfig(song="x").eval_every, 48)


def test_spec_keys_are_the_same_settings():
    flagged = {s.path for s in TRAIN_SETTINGS if s.path.startswith(("task.", "ppo."))}
    assert {s.path for s in variant_settings()} == flagged - {"task.num_envs", "ppo.save_interval"}
    changes = table_changes(variant_settings(), {"task": {"lookahead_s": 0.3, "rewards": {"wrong": 0}}})
    assert changes == {"task.lookahead_s": 0.3, "task.rewards.wrong": 0.0}
    assert table_changes(variant_settings(), {"task": {"planner": {"timing": "best"}}}) == {
        "task.planner.timing": "best"
    }
    with pytest.raises(UsageError) as err:  # the planner's other fields are data, no spec keys
        table_changes(variant_settings(), {"task": {"planner": {"repair": False}}})
    assert err.value.setting == "task.planner.repair"
    with pytest.raises(UsageError) as err:
        table_changes(variant_settings(), {"task": {"lookahead": 0.3}})  # the flag's name is not the field's
    assert err.value.setting == "task.lookahead"


@dataclass(frozen=True)
class Inner:
    depth: int = knob(3, "search depth")
    mode: str = knob("fast", "how")


@dataclass(frozen=True)
class Outer:
    inner: Inner = knob(default_factory=Inner)  # like TaskOptions.planner: a nested frozen dataclass
    scale: float = knob(1.0, "scale", flag="size")
    table: tuple[Inner, ...] = knob((Inner(),), "not a flag: no flag can spell a tuple of dataclasses")


def test_a_nested_frozen_dataclass_becomes_prefixed_flags():
    found = settings(Outer)
    assert [(s.path, s.flag) for s in found] == [("inner.depth", "inner-depth"), ("inner.mode", "inner-mode"),
                                                 ("scale", "size")]  # fmt: skip
    p = argparse.ArgumentParser()
    add_settings(p, found, "outer")
    changes = given(p.parse_args(["--inner-depth", "5"]), found)
    assert apply(Outer(), changes) == Outer(inner=Inner(depth=5))
    with pytest.raises(UsageError, match="must be int"):
        table_changes(found, {"inner": {"depth": "deep"}})


@dataclass(frozen=True)
class Clash:
    inner: Inner = knob(default_factory=Inner)
    inner_depth: int = knob(1, "the same flag as inner.depth")


def test_two_settings_with_one_flag_are_refused():
    with pytest.raises(TypeError, match="inner.depth and inner_depth would both be --inner-depth"):
        settings(Clash)


def _deep_inner() -> Inner:
    return Inner(depth=7)


@dataclass(frozen=True)
class Chosen:
    inner: Inner = knob(default_factory=_deep_inner, only=("depth",))  # like TaskOptions.planner


def test_a_nested_field_names_its_settings_and_gives_their_defaults():
    assert [(s.path, s.default) for s in settings(Chosen)] == [("inner.depth", 7)]


def test_the_guide_is_one_field_with_its_timing_edge_margin_and_dynamics_flags():
    """train's --guide-* set the planner that guides RL (TaskOptions.planner, its own defaults); evaluate's and
    play's --planner-* the standalone planner (PlannerParams' defaults): one default per flag."""
    planner = [s for s in RUN_SETTINGS if s.path.startswith("task.planner.")]
    assert [(s.path, s.flag, s.default) for s in planner] == [
        ("task.planner.timing", "guide-timing", GUIDE_PLANNER_TIMING),
        ("task.planner.edge_margin", "guide-edge-margin", GUIDE_EDGE_MARGIN),
        ("task.planner.dynamics", "guide-dynamics", True),
    ]
    for setting in planner:  # the help is the field's own, after the guide's
        field = next(f for f in dataclasses.fields(PlannerParams) if f.name == setting.path.rsplit(".", 1)[1])
        assert setting.help.startswith("the guide") and setting.help.endswith(field.metadata["help"])
    # The baseline's flag: the same field's help and choices, the standalone planner's default.
    for command in ("evaluate", "play"):
        flag = next(a for a in _subparser(command)._actions if "--planner-timing" in a.option_strings)
        assert getattr(flag, GENERATED).default == PlannerParams().timing != GUIDE_PLANNER_TIMING
        field_help = next(f for f in dataclasses.fields(PlannerParams) if f.name == "timing").metadata["help"]
        assert field_help in flag.help and f"(default {PlannerParams().timing})" in flag.help
    for command in ("train", "evaluate", "play"):  # each flag is one command's or has one default
        flags = {f for a in _subparser(command)._actions for f in a.option_strings}
        assert ("--guide-timing" in flags) == (command == "train") and ("--planner-timing" in flags) != (
            command == "train"
        )
