"""Experiment specs (TOML): songs × variants × seeds at a named budget, validated and expanded into jobs.

A spec file (``experiments/*.toml``)::

    name = "reward-ablation"
    title = "Reward ablation (paper Table II, top)"
    songs = ["builtin:rock-beat", "my_songs/lithium.mid"]   # MIDI paths are relative to the spec file
    reference = "full"                                      # the variant the feature–F1 analysis uses

    [budgets.smoke]                                          # every budget of BUDGETS, each complete
    num_envs = 8
    iterations = 2
    seeds = [1]
    rollouts = 1
    save_interval = 1

    [variants.full]                                          # a variant: named overrides of a new run
    label = "correct + wrong + missed"
    [variants.correct-only]
    rewards = { wrong = 0.0, missed = 0.0 }

Variant keys: ``label``, ``preset`` (``train --preset``), ``guidance`` (none, residual,
warm-start), ``multi_song`` (one policy for all the spec's songs instead of one per
song), and tables ``task`` (:class:`TaskOptions` fields), ``rewards``
(:class:`RewardWeights` fields) and ``ppo`` (:class:`PPOOptions` fields). The budget
owns ``num_envs``, the iteration count and the checkpoint interval.

:func:`load_spec` raises :class:`SpecError` naming the file and the key for anything
it cannot run: unknown keys, wrong types, unknown songs or options.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast, get_args

BUDGETS = ("smoke", "cpu", "paper")
BUDGET_KEYS = ("num_envs", "iterations", "seeds", "rollouts", "save_interval")
VARIANT_KEYS = ("label", "preset", "guidance", "multi_song", "task", "rewards", "ppo")
SPEC_KEYS = ("name", "title", "description", "songs", "reference", "budgets", "variants")
# The budget sets these; a variant setting them would make budgets meaningless.
BUDGET_OWNED_TASK = ("num_envs",)
BUDGET_OWNED_PPO = ("save_interval",)
# Nested option objects that a variant cannot set through a spec (the robot and kit stay the paper's).
NOT_SETTABLE_TASK = ("rewards", "kit", "drummer")
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class SpecError(ValueError):
    """A spec that cannot be run; the message names the file and the key."""


@dataclass(frozen=True)
class Budget:
    num_envs: int
    iterations: int
    seeds: tuple[int, ...]
    rollouts: int
    save_interval: int


@dataclass(frozen=True)
class Variant:
    name: str
    label: str
    preset: str = "paper"
    guidance: str = "none"
    multi_song: bool = False
    task: dict[str, Any] = field(default_factory=dict)
    rewards: dict[str, float] = field(default_factory=dict)
    ppo: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Job:
    """One train → evaluate job: its songs (one, or all of a multi-song variant), variant and seed."""

    id: str
    songs: tuple[str, ...]
    variant: str
    seed: int

    def to_json(self) -> dict:
        return {"id": self.id, "songs": list(self.songs), "variant": self.variant, "seed": self.seed}

    @classmethod
    def from_json(cls, d: dict) -> Job:
        return cls(d["id"], tuple(d["songs"]), d["variant"], int(d["seed"]))


@dataclass(frozen=True)
class Spec:
    name: str
    title: str
    description: str
    path: Path
    songs: tuple[str, ...]
    variants: tuple[Variant, ...]
    budgets: dict[str, Budget]
    reference: str
    raw: dict[str, Any]  # the file's content, as parsed (stored with the experiment)

    def variant(self, name: str) -> Variant:
        return next(v for v in self.variants if v.name == name)

    def jobs(self, budget: str) -> list[Job]:
        """Every job of the grid at ``budget``: variants × songs × seeds (a multi-song variant: one job per seed)."""
        b = self.budgets[budget]
        out = []
        for v in self.variants:
            groups = [self.songs] if v.multi_song else [(s,) for s in self.songs]
            for songs in groups:
                who = f"multi{len(songs)}" if v.multi_song else song_label(songs[0])
                out.extend(Job(f"{who}__{v.name}__seed{seed}", songs, v.name, seed) for seed in b.seeds)
        return out

    def run_config(self, job: Job, budget: str, device: str = "cpu"):
        """The :class:`~robot_drummer.runs.RunConfig` of a job (its songs' mapping recorded by the job)."""
        return variant_run_config(self.variant(job.variant), self.budgets[budget], job.songs, job.seed, device)


def song_label(spec: str) -> str:
    """A song's short name in job ids and tables: the built-in's name or the MIDI file's stem."""
    name = spec.split(":", 1)[1] if spec.startswith("builtin:") else Path(spec).stem
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name)


def variant_run_config(variant: Variant, budget: Budget, songs: tuple[str, ...], seed: int, device: str):
    """A new run's config: the variant's overrides on the defaults, at the budget's scale."""
    from robot_drummer.runs import GuidanceMode, new_run_config
    from robot_drummer.tasks.drumming.config.g1.rl_cfg import PPOOptions
    from robot_drummer.tasks.drumming.drumming_env_cfg import RewardWeights, TaskOptions

    task = TaskOptions(num_envs=budget.num_envs, **variant.task)
    ppo_kw = dict(variant.ppo)
    if "hidden_dims" in ppo_kw:
        ppo_kw["hidden_dims"] = tuple(ppo_kw["hidden_dims"])
    ppo = PPOOptions(**ppo_kw, save_interval=budget.save_interval)
    cfg = new_run_config(
        songs[0],
        task,
        ppo,
        preset=variant.preset,
        guidance=cast(GuidanceMode, variant.guidance),  # checked against GUIDANCE_MODES on loading
        seed=seed,
        device=device,
        songs=list(songs),
    )
    if variant.rewards:  # after the preset, so a variant's weights win
        cfg.task = cfg.task.replace(
            rewards=RewardWeights(**{**dataclasses.asdict(cfg.task.rewards), **variant.rewards})
        )
    cfg.task.validate()
    return cfg


# ---------------------------------------------------------------------------- loading
def load_spec(path: str | Path, check_songs: bool = True) -> Spec:
    """Parse and validate a spec file (``check_songs``: load every song, as a run would)."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: no such spec file")
    try:
        raw = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: not valid TOML ({exc})") from None
    err = _Errors(path)
    err.keys(raw, SPEC_KEYS, "")
    name = err.typed(raw, "name", str, "")
    if not NAME_RE.match(name):
        err.fail("name", f"{name!r} is not a file-name-safe name (letters, digits, . _ -)")
    songs = err.typed(raw, "songs", list, "")
    if not songs or not all(isinstance(s, str) for s in songs):
        err.fail("songs", "must be a non-empty list of song arguments (MIDI paths or builtin:NAME)")
    songs = [s if s.startswith("builtin:") or Path(s).is_absolute() else str(path.parent / s) for s in songs]
    if len(set(songs)) != len(songs):
        err.fail("songs", "a song is listed twice")
    labels = [song_label(s) for s in songs]
    if len(set(labels)) != len(labels):
        err.fail("songs", "two songs have the same name (job ids and tables use it)")

    budgets_raw = err.typed(raw, "budgets", dict, "")
    missing = [b for b in BUDGETS if b not in budgets_raw]
    if missing:
        err.fail("budgets", f"missing budget(s) {', '.join(missing)} (every spec defines {', '.join(BUDGETS)})")
    err.keys(budgets_raw, BUDGETS, "budgets")
    budgets = {b: _budget(err, budgets_raw[b], f"budgets.{b}") for b in BUDGETS}

    variants_raw = err.typed(raw, "variants", dict, "")
    if not variants_raw:
        err.fail("variants", "at least one variant is needed")
    variants = tuple(_variant(err, n, v) for n, v in variants_raw.items())
    reference = raw.get("reference", next((v.name for v in variants if not v.multi_song), variants[0].name))
    if reference not in variants_raw:
        err.fail("reference", f"{reference!r} is not a variant ({', '.join(variants_raw)})")
    spec = Spec(
        name=name,
        title=str(raw.get("title", name)),
        description=str(raw.get("description", "")),
        path=path,
        songs=tuple(songs),
        variants=variants,
        budgets=budgets,
        reference=reference,
        raw=raw,
    )
    # Every variant must build a valid run config (the options' own checks), at every budget.
    for v in variants:
        for b in BUDGETS:
            try:
                variant_run_config(v, budgets[b], spec.songs, 1, "cpu")
            except (TypeError, ValueError) as exc:
                err.fail(f"variants.{v.name}", str(exc))
    if check_songs:
        _check_songs(err, spec.songs)
    return spec


class _Errors:
    """SpecError messages that name the file and the key."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, problem: str):
        raise SpecError(f"{self.path}: {key}: {problem}")

    def keys(self, table: dict, allowed, where: str) -> None:
        for k in table:
            if k not in allowed:
                self.fail(f"{where}.{k}" if where else k, f"unknown key (one of {', '.join(allowed)})")

    def typed(self, table: dict, key: str, kind, where: str):
        full = f"{where}.{key}" if where else key
        if key not in table:
            self.fail(full, "missing")
        value = table[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            self.fail(full, f"must be {kind.__name__}, got {type(value).__name__}")
        return value


def _budget(err: _Errors, table, where: str) -> Budget:
    if not isinstance(table, dict):
        err.fail(where, "must be a table")
    err.keys(table, BUDGET_KEYS, where)
    ints = {k: err.typed(table, k, int, where) for k in ("num_envs", "iterations", "rollouts", "save_interval")}
    for k, v in ints.items():
        if v < 1:
            err.fail(f"{where}.{k}", "must be >= 1")
    seeds = err.typed(table, "seeds", list, where)
    if (
        not seeds
        or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
        or len(set(seeds)) != len(seeds)
    ):
        err.fail(f"{where}.seeds", "must be a non-empty list of distinct integers")
    return Budget(seeds=tuple(seeds), **ints)


def _variant(err: _Errors, name: str, table) -> Variant:
    from robot_drummer.runs import GUIDANCE_MODES
    from robot_drummer.tasks.drumming.config.g1.env_cfgs import PRESETS
    from robot_drummer.tasks.drumming.config.g1.rl_cfg import PPOOptions
    from robot_drummer.tasks.drumming.drumming_env_cfg import (
        GUIDANCES,
        OBSERVATIONS,
        PlannerTiming,
        RewardWeights,
        TaskOptions,
    )

    where = f"variants.{name}"
    if not NAME_RE.match(name) or "__" in name:
        err.fail(where, "variant names are letters, digits, . _ - (no '__')")
    if not isinstance(table, dict):
        err.fail(where, "must be a table")
    err.keys(table, VARIANT_KEYS, where)
    label = table.get("label", name)
    preset = table.get("preset", "paper")
    if preset not in PRESETS:
        err.fail(f"{where}.preset", f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    guidance = table.get("guidance", "none")
    if guidance not in GUIDANCE_MODES:
        err.fail(f"{where}.guidance", f"unknown guidance {guidance!r} (one of {', '.join(GUIDANCE_MODES)})")
    multi = table.get("multi_song", False)
    if not isinstance(multi, bool):
        err.fail(f"{where}.multi_song", "must be true or false")
    task_defaults = dataclasses.asdict(TaskOptions())
    settable_task = {k: v for k, v in task_defaults.items() if k not in NOT_SETTABLE_TASK + BUDGET_OWNED_TASK}
    task = _options(err, table.get("task", {}), settable_task, f"{where}.task", owned=BUDGET_OWNED_TASK)
    if "guidance" in task:
        err.fail(f"{where}.task.guidance", "set guidance on the variant (guidance = ...), not in its task table")
    choices = {
        "observation": OBSERVATIONS,
        "guidance": GUIDANCES,
        "planner_timing": get_args(PlannerTiming),
    }
    for k, allowed in choices.items():
        if k in task and task[k] not in allowed:
            err.fail(f"{where}.task.{k}", f"{task[k]!r} is not one of {', '.join(allowed)}")
    rewards = _options(err, table.get("rewards", {}), dataclasses.asdict(RewardWeights()), f"{where}.rewards")
    ppo_defaults = {k: v for k, v in dataclasses.asdict(PPOOptions()).items() if k not in BUDGET_OWNED_PPO}
    ppo = _options(err, table.get("ppo", {}), ppo_defaults, f"{where}.ppo", owned=BUDGET_OWNED_PPO)
    if "schedule" in ppo and ppo["schedule"] not in ("adaptive", "fixed"):
        err.fail(f"{where}.ppo.schedule", "must be adaptive or fixed")
    return Variant(name, str(label), preset, guidance, multi, task, rewards, ppo)


def _options(err: _Errors, table, defaults: dict, where: str, owned: tuple[str, ...] = ()) -> dict:
    """Option overrides checked against the option dataclass's fields and their default values' types."""
    if not isinstance(table, dict):
        err.fail(where, "must be a table")
    out = {}
    for k, v in table.items():
        if k in owned:
            err.fail(f"{where}.{k}", "is set by the budget ([budgets.*]), not by a variant")
        if k not in defaults:
            err.fail(f"{where}.{k}", f"unknown option (one of {', '.join(defaults)})")
        d = defaults[k]
        if isinstance(d, bool) or isinstance(v, bool):
            ok = isinstance(v, bool) and isinstance(d, bool)
        elif isinstance(d, float):
            ok = isinstance(v, (int, float))
            v = float(v) if ok else v
        elif isinstance(d, int):
            ok = isinstance(v, int)
        elif isinstance(d, (tuple, list)):
            ok = isinstance(v, list) and all(isinstance(x, type(d[0])) for x in v) and bool(v)
        elif d is None:  # optional ints (num_segments)
            ok = isinstance(v, int)
        else:
            ok = isinstance(v, type(d))
        if not ok:
            err.fail(f"{where}.{k}", f"must be like the default {d!r}, got {v!r}")
        out[k] = v
    return out


def _check_songs(err: _Errors, songs) -> None:
    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import load_song

    for s in songs:
        try:
            load_song(s)
        except MidiError as exc:
            err.fail("songs", str(exc))
