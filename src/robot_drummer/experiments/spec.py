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
    [budgets.cpu.songs]                                      # a budget's own songs (else the spec's): a list,
    gmd = "../../shared/gmd"                                 # or a rule (SongRule): the first `count` GMD
    split = "validation"                                     # performances of the split and kind within the
    kind = "beat"                                            # duration range, in info.csv's order
    min_seconds = 8
    max_seconds = 20
    count = 3

    [variants.full]                                          # a variant: named overrides of a new run
    label = "correct + wrong + missed"
    [variants.correct-only]
    task = { rewards = { wrong = 0.0, missed = 0.0 } }
    [variants.residual]
    task = { guidance = "residual" }

Variant keys: ``label``, ``preset`` (``train --preset``: a named set of values on the
dataclass defaults, :mod:`robot_drummer.options.presets`; the variant's own ``task`` and
``ppo`` settings win over them, and ``run.json`` records its name), ``multi_song`` (one policy
for all the spec's songs instead of one per song), and the tables of the run's
option dataclasses: ``task`` (:class:`~robot_drummer.options.task.TaskOptions`
fields, its ``rewards`` a table of :class:`~robot_drummer.options.task.RewardWeights`
fields) and ``ppo`` (:class:`~robot_drummer.options.ppo.PPOOptions` fields) — the
settings ``train`` has flags for, checked by the same code
(:mod:`robot_drummer.options.fields`). The budget owns ``task.num_envs``, the
iteration count and ``ppo.save_interval``.

:func:`load_spec` raises :class:`SpecError` naming the file and the key for anything
it cannot run: unknown keys, wrong types, unknown songs or options.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robot_drummer.errors import UsageError
from robot_drummer.music.arguments import song_label
from robot_drummer.options.fields import Setting, settings, table_changes
from robot_drummer.options.presets import DEFAULT_PRESET, PRESETS

BUDGETS = ("smoke", "cpu", "paper")
BUDGET_KEYS = ("num_envs", "iterations", "seeds", "rollouts", "save_interval", "eval_every", "songs")
RULE_KEYS = ("gmd", "split", "kind", "min_seconds", "max_seconds", "count")
VARIANT_KEYS = ("label", "preset", "multi_song", "task", "ppo")
MOVED_INTO_TASK = ("guidance", "rewards")  # variant keys of older specs, now fields of the task table
SPEC_KEYS = ("name", "title", "description", "songs", "reference", "target_f1", "budgets", "variants")
# The budget sets these; a variant setting them would make budgets meaningless.
BUDGET_OWNED = ("task.num_envs", "ppo.save_interval")
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class SpecError(UsageError, ValueError):
    """A spec that cannot be run; the message names the file and the key."""


def variant_settings() -> tuple[Setting, ...]:
    """What a variant's ``task`` and ``ppo`` tables may set: the run's task and PPO settings, minus the budget's."""
    from robot_drummer.runs import RunConfig

    return tuple(
        s for s in settings(RunConfig) if s.path.split(".")[0] in ("task", "ppo") and s.path not in BUDGET_OWNED
    )


@dataclass(frozen=True)
class SongRule:
    """The first ``count`` performances of the Groove MIDI Dataset at ``root`` of one split and kind within a
    duration range, in its info.csv's order: a budget's songs chosen by a stated rule, not by hand."""

    root: Path
    split: str
    kind: str
    min_seconds: float
    max_seconds: float
    count: int

    def resolve(self, where: str) -> tuple[str, ...]:
        from robot_drummer.music.gmd import GmdError, read_info, select

        try:
            files = select(read_info(self.root), self.split, self.kind, self.min_seconds, self.max_seconds)
        except GmdError as exc:
            raise SpecError(f"{where}.gmd: {exc}") from None
        if len(files) < self.count:
            raise SpecError(
                f"{where}: {self.root} has {len(files)} {self.split} {self.kind}s of {self.min_seconds:g}–"
                f"{self.max_seconds:g} s, fewer than count = {self.count}"
            )
        return tuple(str(f.path) for f in files[: self.count])


@dataclass(frozen=True)
class Budget:
    num_envs: int
    iterations: int
    seeds: tuple[int, ...]
    rollouts: int
    save_interval: int
    # Full-song validation every N iterations (train --eval-every; 0: none): the learning curve in
    # progress.csv, from which the report reads the wall clock to each of the spec's target_f1. Jobs still score
    # their last iteration.
    eval_every: int = 0
    songs: tuple[str, ...] | SongRule | None = None  # None: the spec's songs

    def to_json(self) -> dict:
        songs = self.songs
        if isinstance(songs, SongRule):
            songs = {**vars(songs), "root": str(songs.root)}
        return {**vars(self), "seeds": list(self.seeds), "songs": list(songs) if isinstance(songs, tuple) else songs}


@dataclass(frozen=True)
class Variant:
    name: str
    label: str
    preset: str = DEFAULT_PRESET
    multi_song: bool = False
    changes: dict[str, Any] = field(default_factory=dict)  # dotted RunConfig settings: {"task.observation": "none"}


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
    target_f1: tuple[float, ...] = ()  # the report's wall clock to each of these full-song validation F1s

    def variant(self, name: str) -> Variant:
        return next(v for v in self.variants if v.name == name)

    def songs_for(self, budget: str) -> tuple[str, ...]:
        """The songs of the grid at ``budget``: the budget's own (a list or a :class:`SongRule`), else the spec's."""
        songs = self.budgets[budget].songs
        if isinstance(songs, SongRule):
            return songs.resolve(f"{self.path}: budgets.{budget}.songs")
        return songs if songs is not None else self.songs

    def jobs(self, budget: str) -> list[Job]:
        """Every job of the grid at ``budget``: variants × songs × seeds (a multi-song variant: one job per seed)."""
        b = self.budgets[budget]
        every = self.songs_for(budget)
        out = []
        for v in self.variants:
            groups = [every] if v.multi_song else [(s,) for s in every]
            for songs in groups:
                who = f"multi{len(songs)}" if v.multi_song else song_label(songs[0])
                out.extend(Job(f"{who}__{v.name}__seed{seed}", songs, v.name, seed) for seed in b.seeds)
        return out

    def run_config(self, job: Job, budget: str, device: str = "cpu"):
        """The :class:`~robot_drummer.runs.RunConfig` of a job (its songs' mapping recorded by the job)."""
        return variant_run_config(self.variant(job.variant), self.budgets[budget], job.songs, job.seed, device)


def variant_run_config(variant: Variant, budget: Budget, songs: tuple[str, ...], seed: int, device: str):
    """A new run's config: the variant's settings on the defaults, at the budget's scale.

    Grid jobs score their last iteration (the paper's protocol), whether or not the budget validates
    (``eval_every``) during training.
    """
    from robot_drummer.options.ppo import PPOOptions
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.runs import new_run_config

    return new_run_config(
        songs[0],
        TaskOptions(num_envs=budget.num_envs),
        PPOOptions(save_interval=budget.save_interval),
        preset=variant.preset,
        changes=variant.changes,
        seed=seed,
        device=device,
        songs=list(songs),
        eval_every=budget.eval_every,
    )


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
    songs = _song_list(err, err.typed(raw, "songs", list, ""), "songs")

    budgets_raw = err.typed(raw, "budgets", dict, "")
    missing = [b for b in BUDGETS if b not in budgets_raw]
    if missing:
        err.fail("budgets", f"missing budget(s) {', '.join(missing)} (every spec defines {', '.join(BUDGETS)})")
    err.keys(budgets_raw, BUDGETS, "budgets")
    budgets = {b: _budget(err, budgets_raw[b], f"budgets.{b}") for b in BUDGETS}
    for b in budgets.values():
        if isinstance(b.songs, tuple) and check_songs:
            _check_songs(err, b.songs)

    variants_raw = err.typed(raw, "variants", dict, "")
    if not variants_raw:
        err.fail("variants", "at least one variant is needed")
    variants = tuple(_variant(err, n, v) for n, v in variants_raw.items())
    reference = raw.get("reference", next((v.name for v in variants if not v.multi_song), variants[0].name))
    if reference not in variants_raw:
        err.fail("reference", f"{reference!r} is not a variant ({', '.join(variants_raw)})")
    target = raw.get("target_f1", [])
    if not isinstance(target, list) or not all(
        isinstance(t, int | float) and not isinstance(t, bool) and 0 < t <= 1 for t in target
    ):
        err.fail("target_f1", "must be a list of F1 values in (0, 1]")
    spec = Spec(
        name=name,
        target_f1=tuple(sorted(float(t) for t in target)),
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
            except UsageError as exc:
                err.fail(f"variants.{v.name}" + (f".{exc.setting}" if exc.setting else ""), exc.problem)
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


def _song_list(err: _Errors, songs: list, where: str) -> tuple[str, ...]:
    """Song arguments with MIDI paths made relative to the spec file; each song once, each name once."""
    if not songs or not all(isinstance(s, str) for s in songs):
        err.fail(where, "must be a non-empty list of song arguments (MIDI paths or builtin:NAME)")
    songs = [s if s.startswith("builtin:") or Path(s).is_absolute() else str(err.path.parent / s) for s in songs]
    if len(set(songs)) != len(songs):
        err.fail(where, "a song is listed twice")
    labels = [song_label(s) for s in songs]
    if len(set(labels)) != len(labels):
        err.fail(where, "two songs have the same name (job ids and tables use it)")
    return tuple(songs)


def _song_rule(err: _Errors, table: dict, where: str) -> SongRule:
    err.keys(table, RULE_KEYS, where)
    root = err.typed(table, "gmd", str, where)
    rule = SongRule(
        root=Path(root) if Path(root).is_absolute() else err.path.parent / root,
        split=err.typed(table, "split", str, where),
        kind=err.typed(table, "kind", str, where),
        min_seconds=err.typed(table, "min_seconds", float, where),
        max_seconds=err.typed(table, "max_seconds", float, where),
        count=err.typed(table, "count", int, where),
    )
    if rule.count < 1:
        err.fail(f"{where}.count", "must be >= 1")
    if not 0 <= rule.min_seconds <= rule.max_seconds:
        err.fail(f"{where}.max_seconds", "must be >= min_seconds >= 0")
    return rule


def _budget(err: _Errors, table, where: str) -> Budget:
    if not isinstance(table, dict):
        err.fail(where, "must be a table")
    err.keys(table, BUDGET_KEYS, where)
    songs = table.get("songs")
    if isinstance(songs, dict):
        songs = _song_rule(err, songs, f"{where}.songs")
    elif songs is not None:
        songs = _song_list(err, songs if isinstance(songs, list) else [], f"{where}.songs")
    ints = {k: err.typed(table, k, int, where) for k in ("num_envs", "iterations", "rollouts", "save_interval")}
    for k, v in ints.items():
        if v < 1:
            err.fail(f"{where}.{k}", "must be >= 1")
    if "eval_every" in table:
        ints["eval_every"] = err.typed(table, "eval_every", int, where)
        if ints["eval_every"] < 0:
            err.fail(f"{where}.eval_every", "must be >= 0 (0: no validation)")
    seeds = err.typed(table, "seeds", list, where)
    if (
        not seeds
        or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
        or len(set(seeds)) != len(seeds)
    ):
        err.fail(f"{where}.seeds", "must be a non-empty list of distinct integers")
    return Budget(seeds=tuple(seeds), songs=songs, **ints)


def _variant(err: _Errors, name: str, table) -> Variant:
    where = f"variants.{name}"
    if not NAME_RE.match(name) or "__" in name:
        err.fail(where, "variant names are letters, digits, . _ - (no '__')")
    if not isinstance(table, dict):
        err.fail(where, "must be a table")
    for key in MOVED_INTO_TASK:
        if key in table:
            err.fail(f"{where}.{key}", f"unknown key (moved into task = {{ {key} = … }})")
    err.keys(table, VARIANT_KEYS, where)
    label = table.get("label", name)
    preset = table.get("preset", DEFAULT_PRESET)
    if preset not in PRESETS:
        err.fail(f"{where}.preset", f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    multi = table.get("multi_song", False)
    if not isinstance(multi, bool):
        err.fail(f"{where}.multi_song", "must be true or false")
    groups = {k: table[k] for k in ("task", "ppo") if k in table}
    for k, v in groups.items():
        if not isinstance(v, dict):
            err.fail(f"{where}.{k}", "must be a table")
    known = variant_settings()
    for path in BUDGET_OWNED:
        head, _, key = path.partition(".")
        if key in groups.get(head, {}):
            err.fail(f"{where}.{path}", "is set by the budget ([budgets.*]), not by a variant")
    try:
        changes = table_changes(known, groups)
    except UsageError as exc:
        err.fail(f"{where}.{exc.setting}" if exc.setting else where, exc.problem)
    return Variant(name, str(label), preset, multi, changes)


def _check_songs(err: _Errors, songs) -> None:
    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import load_song

    for s in songs:
        try:
            load_song(s)
        except MidiError as exc:
            err.fail("songs", str(exc))
