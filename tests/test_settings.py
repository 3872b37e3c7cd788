"""Settings do what they say: every task, reward and PPO field with a flag is changed from the CLI and from
an experiment spec, and the run's options (what train passes to training, and its run.json) change by that
field alone, and so does the term table both backends build their MDP from (rewards, observation); presets
are named values on top of the dataclass defaults, shown in ``--help``; every flag of an option field is
generated, and a flag several commands share is one field.

The CLI side goes through :func:`robot_drummer.cli.prepare` (parse and check: the RunConfig train would
train with, no training); the spec side through :func:`~robot_drummer.experiments.spec.load_spec` and a job's
run config. Fields without a flag by design are listed in :data:`NO_FLAG`, with why.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import operator
from pathlib import Path
from typing import Any

import pytest

from robot_drummer.cli import build_parser, prepare
from robot_drummer.cli.common import GENERATED, RUN_SETTINGS
from robot_drummer.errors import UsageError
from robot_drummer.experiments.spec import BUDGET_OWNED, load_spec
from robot_drummer.options.fields import settings
from robot_drummer.options.ppo import PPOOptions
from robot_drummer.options.presets import DEFAULT_PRESET, PRESETS
from robot_drummer.options.task import RewardWeights, TaskOptions
from robot_drummer.planner.params import PlannerParams
from robot_drummer.runs import RunConfig, new_run_config
from robot_drummer.scene_cfg import DrummerCfg, StickCfg
from tests.helpers import other_value

SONG = "builtin:rock-beat"
# Fields of TaskOptions, RewardWeights and PPOOptions with no flag, by design (knob(expose=False), or data
# no flag spells): they keep their defaults unless code sets them.
NO_FLAG = {
    "task.kit": "the drum kit's geometry (KitCfg): data, not a knob",
    "ppo.zero_init_mean": "set by the guidance (residual: the actor starts at the planner), new_run_config",
}
# TaskOptions.planner: only the guide's timing, edge margin and dynamics are flags; the rest is data.
PLANNER_FLAGS = ("timing", "edge_margin", "dynamics")
# TaskOptions.drummer (DrummerCfg): only the stick's grip is a flag; stick geometry, gains and pose are data.
DRUMMER_FLAGS = ("task.drummer.stick.grip",)
# Settings a change of which also changes another by rule (new_run_config): path → {other path: value}.
DERIVED = {
    "task.guidance": {"ppo.zero_init_mean": True},  # the other value of the guidance is "residual"
}
# Settings whose other value no run can train with: the CLI and a spec refuse it, naming the setting.
REFUSED = {
    "task.drum_kit": "training on the full kit is not built",
    "task.plan_lead": "only with --guidance residual",
    "task.observe_tracking": "only with --guidance residual",
}

OPTION_SETTINGS = tuple(s for s in RUN_SETTINGS if s.path.startswith(("task.", "ppo.")))


def _field_paths(cls: type, prefix: str) -> set[str]:
    out = set()
    for f in dataclasses.fields(cls):
        path = f"{prefix}{f.name}"
        if f.name == "rewards" and cls is TaskOptions:
            out |= _field_paths(RewardWeights, f"{path}.")
        elif f.name == "planner" and cls is TaskOptions:
            out |= {f"{path}.{name}" for name in (g.name for g in dataclasses.fields(PlannerParams))}
        elif f.name == "drummer" and cls is TaskOptions:
            out |= {f"{path}.{g.name}" for g in dataclasses.fields(DrummerCfg) if g.name != "stick"}
            out |= {f"{path}.stick.{g.name}" for g in dataclasses.fields(StickCfg)}
        else:
            out.add(path)
    return out


def test_every_field_has_a_flag_or_is_listed_without_one():
    fields = _field_paths(TaskOptions, "task.") | _field_paths(PPOOptions, "ppo.")
    flagged = {s.path for s in OPTION_SETTINGS}
    planner_data = {p for p in fields if p.startswith("task.planner.") and p.rsplit(".", 1)[1] not in PLANNER_FLAGS}
    drummer_data = {p for p in fields if p.startswith("task.drummer.") and p not in DRUMMER_FLAGS}
    assert fields - flagged == set(NO_FLAG) | planner_data | drummer_data
    assert flagged <= fields  # and no flag of a field that is gone


def _argv(s, value) -> list[str]:
    if s.kind is bool:
        return [f"--no-{s.flag}" if s.default else f"--{s.flag}"]
    if s.many:
        return [f"--{s.flag}", *map(str, value)]
    return [f"--{s.flag}={value}"]


def _cli_config(tmp_path: Path, *argv: str) -> RunConfig:
    """The RunConfig ``robot-drummer train`` would train with (parsed and checked, not trained)."""
    cmd = prepare(["train", "--song", SONG, "--run-dir", str(tmp_path / "run"), *argv])
    return cmd.cfg


def _flat(cfg: RunConfig) -> dict[str, Any]:
    """run.json's content, dotted: ``{"task.rewards.restrike": -0.5, …}``."""
    out: dict[str, Any] = {}

    def walk(d: dict, prefix: str) -> None:
        for k, v in d.items():
            if isinstance(v, dict) and k in ("task", "ppo", "rewards", "planner", "drummer", "stick"):
                walk(v, f"{prefix}{k}.")
            else:
                out[f"{prefix}{k}"] = v

    walk(json.loads(json.dumps(cfg.to_json())), "")
    return out


def _changed(cfg: RunConfig, base: RunConfig) -> dict[str, Any]:
    new, old = _flat(cfg), _flat(base)
    skip = {"command", "mapping"}  # the command line, and the mapping train records (the same song)
    return {k: new[k] for k in new if new[k] != old.get(k) and k not in skip}


def _json(value: Any) -> Any:
    return json.loads(json.dumps(list(value) if isinstance(value, tuple) else value))


@pytest.mark.parametrize("s", OPTION_SETTINGS, ids=lambda s: s.path)
def test_the_cli_changes_the_field_and_nothing_else(s, tmp_path):
    value = other_value(s)
    base = _cli_config(tmp_path)
    if s.path in REFUSED:
        with pytest.raises(UsageError, match=REFUSED[s.path]) as err:
            _cli_config(tmp_path, *_argv(s, value))
        assert err.value.setting == s.path
        return
    cfg = _cli_config(tmp_path, *_argv(s, value))
    assert operator.attrgetter(s.path)(cfg) == value
    want = {s.path: _json(value)} | DERIVED.get(s.path, {})
    assert _changed(cfg, base) == want  # run.json: this setting (and what it decides by rule) changed, alone
    assert RunConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg  # and reads back as trained


def _toml(value: Any) -> str:
    return json.dumps(_json(value))  # a TOML inline value: numbers, strings, booleans, lists


def _table(path: str, value: Any) -> str:
    """``task.rewards.restrike`` = -0.5 → ``task = { rewards = { restrike = -0.5 } }``."""
    *heads, key = path.split(".")
    text = f"{key} = {_toml(value)}"
    for head in reversed(heads):
        text = f"{head} = {{ {text} }}"
    return text


def _spec(tmp_path: Path, variant: str) -> Path:
    path = tmp_path / "spec.toml"
    budget = "num_envs = 8\niterations = 1\nseeds = [1]\nrollouts = 1\nsave_interval = 1\n"
    budgets = "".join(f"[budgets.{b}]\n{budget}" for b in ("smoke", "cpu", "paper"))
    path.write_text(
        f'name = "settings"\nsongs = ["{SONG}"]\nreference = "base"\n[variants.base]\n'
        f"[variants.changed]\n{variant}\n{budgets}"
    )
    return path


def _spec_configs(tmp_path: Path, variant: str) -> tuple[RunConfig, RunConfig]:
    spec = load_spec(_spec(tmp_path, variant), check_songs=False)
    jobs = {j.variant: j for j in spec.jobs("smoke")}
    return spec.run_config(jobs["changed"], "smoke"), spec.run_config(jobs["base"], "smoke")


SPEC_SETTINGS = tuple(s for s in OPTION_SETTINGS if s.path not in BUDGET_OWNED)


@pytest.mark.parametrize("s", SPEC_SETTINGS, ids=lambda s: s.path)
def test_a_spec_changes_the_field_and_nothing_else(s, tmp_path):
    value = other_value(s)
    if s.path in REFUSED:
        with pytest.raises(UsageError, match=REFUSED[s.path]) as err:
            _spec_configs(tmp_path, _table(s.path, value))
        assert f"variants.changed.{s.path}" in str(err.value)
        return
    cfg, base = _spec_configs(tmp_path, _table(s.path, value))
    assert operator.attrgetter(s.path)(cfg) == value
    assert _changed(cfg, base) == {s.path: _json(value)} | DERIVED.get(s.path, {})


def test_the_budget_owns_num_envs_and_save_interval(tmp_path):
    """The two settings a variant may not set (BUDGET_OWNED) are the budget's: [budgets.*] changes them."""
    assert set(BUDGET_OWNED) == {"task.num_envs", "ppo.save_interval"}
    cfg, _ = _spec_configs(tmp_path, "")
    assert (cfg.task.num_envs, cfg.ppo.save_interval) == (8, 1)
    assert (TaskOptions().num_envs, PPOOptions().save_interval) != (8, 1)


# The settings the term table (robot_drummer.mdp.terms: what both backends build their MDP from) reads: each
# reward weight, and the options its rows' params and the observation's terms are read from.
TERM_SETTINGS = (
    *(s.path for s in OPTION_SETTINGS if s.path.startswith("task.rewards.")),
    "task.tolerance_steps",
    "task.restrike_window",
    "task.lookahead_s",
    "task.observation",
    "task.observe_velocity",
    "task.observe_sticks",
    "task.history_steps",
    "task.guidance",
)


def _mdp(task: TaskOptions):
    from robot_drummer.mdp.terms import TERMS

    rewards = {t.name: (weight, params) for t, weight, params in TERMS.rewards_of(task)}
    sizes = {t.name: t.width(task) for t in TERMS.observations}
    return rewards, TERMS.observation_terms(task), sizes


@pytest.mark.parametrize("path", TERM_SETTINGS)
def test_the_cli_setting_reaches_the_env_config(path, tmp_path):
    """The run's task, as train builds it from the flag, changes the term table's rewards or observation."""
    from robot_drummer.options.task import REWARD_TERMS

    s = next(s for s in OPTION_SETTINGS if s.path == path)
    value = other_value(s)
    base, cfg = _cli_config(tmp_path), _cli_config(tmp_path, *_argv(s, value))
    assert _mdp(cfg.task) != _mdp(base.task)
    if path.startswith("task.rewards."):  # the weight of its term, exactly, and nothing else
        (term,) = (t for t, f in REWARD_TERMS.items() if f == path.rsplit(".", 1)[1])
        rewards, old = _mdp(cfg.task)[0], _mdp(base.task)[0]
        assert rewards[term][0] == value
        assert {n for n in rewards if rewards[n] != old[n]} == {term}


# ---------------------------------------------------------------------------- presets
def test_paper_is_the_dataclass_defaults():
    assert PRESETS["paper"].values == {} and DEFAULT_PRESET == "paper"
    cfg = new_run_config(SONG)
    assert cfg.task == TaskOptions() and cfg.ppo == PPOOptions() and cfg.preset == "paper"
    assert new_run_config(SONG, preset="paper") == cfg


def test_every_preset_value_is_a_setting_and_differs_from_the_default():
    by_path = {s.path: s for s in OPTION_SETTINGS}
    for preset in PRESETS.values():
        for path, value in preset.values.items():
            assert path in by_path and by_path[path].default != value, (preset.name, path)


def test_fast_is_its_values_on_the_defaults_and_explicit_settings_win(tmp_path):
    fast = _cli_config(tmp_path, "--preset", "fast")
    assert fast.preset == "fast" and json.loads(json.dumps(fast.to_json()))["preset"] == "fast"  # run.json
    assert _changed(fast, _cli_config(tmp_path)) == {"preset": "fast"} | {
        path: _json(v) for path, v in PRESETS["fast"].values.items()
    }
    mine = _cli_config(tmp_path, "--preset", "fast", "--tolerance", "0")
    assert (mine.task.tolerance_steps, mine.task.rewards.restrike) == (0, -0.5)
    # A spec: the variant's preset, then its task table.
    cfg, _ = _spec_configs(tmp_path, 'preset = "fast"\ntask = { tolerance_steps = 0 }')
    assert cfg.preset == "fast" and cfg.task.tolerance_steps == 0 and cfg.task.rewards.restrike == -0.5


def _help_of(argv: list[str], flag: str) -> str:
    parser = build_parser(argv)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return next(a.help for a in sub.choices["train"]._actions if flag in a.option_strings)


def test_train_help_shows_the_presets_values_as_defaults():
    assert "(default 0)" in _help_of(["train", "--preset", "paper", "--help"], "--tolerance")
    assert "(default 0)" in _help_of(["train", "--help"], "--restrike-weight")
    assert "(default 1: preset fast)" in _help_of(["train", "--preset", "fast", "--help"], "--tolerance")
    assert "(default -0.5: preset fast)" in _help_of(["train", "--preset=fast", "--help"], "--restrike-weight")
    text = _help_of([], "--preset")
    assert "fast:" in text and "--tolerance 1 --restrike-weight -0.5" in text and "paper:" in text


def test_train_preset_help_prints_the_values(capsys):
    from robot_drummer.cli import main

    assert main(["train", "--preset", "fast", "--help"]) == 0
    out = capsys.readouterr().out
    assert "(default 1: preset fast)" in " ".join(out.split())


# ---------------------------------------------------------------------------- flags made once
SHARED = ("--device", "--gpu-ids", "--no-progress", "--backend", "--seed", "--checkpoint", "--kit", "--mapping")


def _actions():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        for action in p._actions:
            yield name, action


def test_every_flag_of_an_option_field_is_generated():
    """No command spells a dataclass field's flag by hand: each such action was made by add_settings."""
    from robot_drummer.cli import options as cli_options
    from robot_drummer.options.evaluate import BaselineOptions
    from robot_drummer.options.generalist import GeneralistOptions

    classes = [RunConfig, BaselineOptions, GeneralistOptions]
    classes += [c for c in vars(cli_options).values() if dataclasses.is_dataclass(c)]
    flags = set()
    for cls in classes:
        for s in settings(cls):
            flags |= {f"--{s.flag}", f"--no-{s.flag}"}
    hand_made = [
        (name, action.option_strings)
        for name, action in _actions()
        if set(action.option_strings) & flags and not hasattr(action, GENERATED)
    ]
    # Other knobs named like a field: bench's env counts to time (several, not one run's), evaluate's rollouts
    # per run (GeneralistOptions.rollouts: per song and round of demonstrations).
    allowed = {("bench", "--num-envs"), ("evaluate", "--rollouts")}
    assert {(n, f) for n, fs in hand_made for f in fs if f in flags} == allowed, hand_made


def test_shared_flags_are_declared_once():
    """A flag several commands have is one field: the same help, choices and default everywhere."""
    seen: dict[str, set] = {}
    for name, action in _actions():
        for flag in set(action.option_strings) & set(SHARED):
            s = getattr(action, GENERATED, None)
            assert s is not None, (name, flag)
            seen.setdefault(flag, set()).add((s.help, s.choices, s.default, s.kind))
    assert set(seen) == set(SHARED)
    different = {flag: v for flag, v in seen.items() if len(v) > 1}
    # --seed: train's is the run's (RunConfig.seed, PPO and envs), the others the rollouts'; --backend: bench times
    # several (the same field, many=True and its help extended).
    assert set(different) <= {"--seed", "--backend"}, different
