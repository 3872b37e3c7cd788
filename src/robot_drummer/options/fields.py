"""Settings read from dataclass fields: the one description of every knob and of its flag.

An option dataclass declares each knob once, with :func:`knob`::

    lookahead_s: float = knob(0.5, "contact-goal lookahead in seconds", flag="lookahead")

:func:`settings` walks a dataclass (nested dataclass fields included, e.g.
``TaskOptions.rewards``) and returns one :class:`Setting` per knob: its dotted
path, flag name, type, choices (from a ``Literal``), default and help. The
command line builds its flags from them (``cli.common.add_settings``), experiment
specs check their tables against them (:func:`table_changes`), and :func:`apply`
writes changes back into a (possibly frozen) dataclass. Fields of other types
(dicts, tuples of dataclasses) are no settings: they keep their defaults unless code sets them.

Why this generator and not tyro (in the lock file, mjlab's CLI): every flag that sets an
option field, of every command, comes from here — the run's options (TaskOptions,
RewardWeights, PPOOptions, RunConfig), the generalist's and the standalone planner's, and
the flags commands share (``cli/options.py``: ``--device``, ``--no-progress``, ``--seed``,
…; ``--backend`` is RunConfig's); only flags that are no option of anything (a song, a run
directory, ``--iterations``) are written by their command. It is ~250 lines the project owns on
plain argparse, and the CLI's contract rests on exactly that: a bad input is one line
on stderr and exit status 2 with no traceback (``cli.common.Parser``), ``--help`` and
every check answer in well under a second because nothing here (nor argparse) imports
a simulator, a flag's value is present only when the user gave it (so a preset, the
guidance or the device can decide what was not given, and ``--resume`` can refuse
setting flags), library errors name a field that the CLI spells as its flag, and
experiment specs check their keys with the same :class:`Setting`. tyro would give
the flags too, but builds a parser from type hints with its own error format, its own
spelling of booleans and nested fields (``--task.rewards.restrike``, not
``--restrike-weight``: every flag of the documented CLI would change), no notion of
"given", and an import (tyro 1.0.17: 0.2–0.4 s on the 2-core CPU, as long as importing the
whole CLI) on top of every ``--help``; re-creating this contract on top of it would cost
more than this module.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import MISSING, dataclass
from typing import Any, TypeVar

from robot_drummer.errors import UsageError

HELP = "help"
FLAG = "flag"  # the flag's name when it is not the field's (lookahead_s → lookahead)
FLAG_FORMAT = "flag_format"  # a nested dataclass field: how its fields' flags are spelled ("{}-weight")
EXPOSE = "expose"  # False: not a setting (derived, or data no flag can spell)
ONLY = "only"  # a nested dataclass field: the names of its fields that are settings (default: all)
SHOWN = "shown"  # --help's text for a default decided elsewhere ("native on --device cpu, mjlab on cuda")
METAVAR = "metavar"  # --help's name of the value (default: the flag in capitals)

SCALARS = (bool, int, float, str)
T = TypeVar("T")


def knob(
    default: Any = MISSING,
    help: str = "",
    *,
    flag: str | None = None,
    default_factory: Any = MISSING,
    flag_format: str | None = None,
    expose: bool = True,
    only: tuple[str, ...] | None = None,
    shown: str | None = None,
    metavar: str | None = None,
) -> Any:
    """A dataclass field with the metadata of its setting (help, flag name, whether it is one).

    A nested dataclass field's settings take their defaults from its default value (so
    ``TaskOptions.planner`` can default to a timing other than ``PlannerParams``'); ``only``
    names the nested fields that are settings (the others are data: in ``run.json``, no flag);
    its ``help`` (if any) heads each of their helps. ``shown``: what ``--help`` says the default
    is, when something else decides it (the device decides the backend); ``metavar``: the
    value's name in ``--help``.
    """
    meta: dict[str, Any] = {HELP: help, EXPOSE: expose}
    if only is not None:
        meta[ONLY] = only
    if shown is not None:
        meta[SHOWN] = shown
    if metavar is not None:
        meta[METAVAR] = metavar
    if flag is not None:
        meta[FLAG] = flag
    if flag_format is not None:
        meta[FLAG_FORMAT] = flag_format
    if default_factory is not MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class Setting:
    """One knob: where it lives (``path`` from the root dataclass) and how it is spelled and checked."""

    path: str  # "task.lookahead_s", "task.rewards.restrike", "ppo.learning_rate"
    flag: str  # "lookahead" (the CLI adds the dashes)
    kind: type  # bool, int, float or str
    default: Any
    help: str
    choices: tuple[Any, ...] | None = None
    many: bool = False  # tuple[kind, ...]
    optional: bool = False  # kind | None
    shown: str | None = None  # --help's text of the default (None: the default itself)
    metavar: str | None = None

    def at(self, path: str) -> Setting:
        """The same knob read into another name (a command's ``kit`` is a baseline task's ``drum_kit``)."""
        return dataclasses.replace(self, path=path)

    def with_default(self, default: Any, shown: str | None = None) -> Setting:
        """The same knob with another default (a preset's value), ``shown`` as ``--help`` says it."""
        return dataclasses.replace(self, default=default, shown=shown)

    def check(self, value: Any) -> Any:
        """A value from a spec or a JSON file, checked against the type (UsageError naming the setting)."""
        if value is None and self.optional:
            return None
        if self.many:
            if not isinstance(value, (list, tuple)) or not value:
                raise UsageError(f"must be a non-empty list, got {value!r}", self.path)
            return tuple(self._one(v) for v in value)
        return self._one(value)

    def _one(self, value: Any) -> Any:
        ok = isinstance(value, self.kind) and (self.kind is bool or not isinstance(value, bool))
        if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok = float(value), True
        if not ok:
            raise UsageError(f"must be {self.kind.__name__}, got {value!r}", self.path)
        if self.choices is not None and value not in self.choices:
            raise UsageError(f"{value!r} is not one of {', '.join(map(str, self.choices))}", self.path)
        return value


def _scalar(hint: Any) -> tuple[type, tuple[Any, ...] | None] | None:
    if typing.get_origin(hint) is typing.Literal:
        choices = typing.get_args(hint)
        return type(choices[0]), choices
    return (hint, None) if hint in SCALARS else None


def _describe(hint: Any) -> tuple[type, tuple[Any, ...] | None, bool, bool] | None:
    """(kind, choices, many, optional) of a field type, or None when no flag can spell it."""
    optional = False
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) != 1:
            return None
        hint, optional = args[0], True
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis and (one := _scalar(args[0])) is not None:
            return one[0], one[1], True, optional
        return None
    one = _scalar(hint)
    return None if one is None else (one[0], one[1], False, optional)


def _default(f: dataclasses.Field) -> Any:
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return MISSING


def settings(cls: type, prefix: str = "", flag_format: str = "{}") -> tuple[Setting, ...]:
    """Every setting of dataclass ``cls`` (nested dataclass fields walked), in field order.

    ``prefix`` heads every path, ``flag_format`` spells every flag (``"planner-{}"``: ``--planner-timing``).

    Raises TypeError when two settings would have the same flag (a nested field's flag, e.g.
    ``planner-timing`` of a ``planner`` field's ``timing``, against a field of that name):
    give one of them a ``flag`` of its own.
    """
    found = _settings(cls, prefix, flag_format, None, None)
    paths: dict[str, str] = {}
    for s in found:
        if s.flag in paths:
            raise TypeError(f"{cls.__name__}: {paths[s.flag]} and {s.path} would both be --{s.flag}")
        paths[s.flag] = s.path
    return found


def pick(found: tuple[Setting, ...], *paths: str) -> tuple[Setting, ...]:
    """The settings of ``found`` at ``paths``, in that order (KeyError for a path that is none)."""
    by_path = {s.path: s for s in found}
    return tuple(by_path[p] for p in paths)


def _settings(
    cls: type, prefix: str, flag_format: str, base: Any, only: tuple[str, ...] | None, head: str = ""
) -> tuple[Setting, ...]:
    """``base``: the default value of the field that holds ``cls`` (None: ``cls``' own field defaults);
    ``head``: the help of that field, which heads its settings' helps."""
    hints = typing.get_type_hints(cls)
    out: list[Setting] = []
    for f in dataclasses.fields(typing.cast(Any, cls)):
        if not f.metadata.get(EXPOSE, True) or (only is not None and f.name not in only):
            continue
        hint = hints[f.name]
        path = f"{prefix}{f.name}"
        default = _default(f) if base is None else getattr(base, f.name)
        if dataclasses.is_dataclass(hint):
            inner = f.metadata.get(FLAG_FORMAT, f"{f.name.replace('_', '-')}-{{}}")
            nested = None if default is MISSING else default
            hint_cls = typing.cast(type, hint)
            inner_head = ": ".join(filter(None, (head, f.metadata.get(HELP, ""))))
            out.extend(
                _settings(hint_cls, f"{path}.", flag_format.format(inner), nested, f.metadata.get(ONLY), inner_head)
            )
            continue
        kind = _describe(hint)
        if kind is None:
            continue
        flag = flag_format.format(f.metadata.get(FLAG, f.name.replace("_", "-")))
        text = ": ".join(filter(None, (head, f.metadata.get(HELP, ""))))
        out.append(
            Setting(path, flag, kind[0], default, text, *kind[1:], f.metadata.get(SHOWN), f.metadata.get(METAVAR))
        )
    return tuple(out)


def apply(obj: T, changes: Mapping[str, Any]) -> T:
    """A copy of dataclass ``obj`` with the dotted ``changes`` made (nested and frozen dataclasses too)."""
    direct: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for path, value in changes.items():
        head, _, rest = path.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            direct[head] = value
    for head, sub in nested.items():
        try:
            direct[head] = apply(getattr(obj, head), sub)
        except UsageError as exc:  # a nested dataclass's own check names its field: seen from here
            raise exc.within(head) from None
    return dataclasses.replace(typing.cast(Any, obj), **direct) if direct else obj


def table_changes(known: tuple[Setting, ...], table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested table (a spec's ``task = {...}``) → dotted changes, each key and value checked.

    ``known``: the settings allowed here (paths with ``prefix``). UsageError names the setting.
    """
    by_path = {s.path: s for s in known}
    groups = {p.rsplit(".", k)[0] for p in by_path for k in range(1, p.count(".") + 1)}  # every nested table
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if path in groups and isinstance(value, Mapping):
            out.update(table_changes(known, value, f"{path}."))
        elif path in by_path:
            out[path] = by_path[path].check(value)
        else:
            here = sorted({p[len(prefix) :].split(".")[0] for p in by_path if p.startswith(prefix)})
            raise UsageError(f"unknown setting (one of {', '.join(here)})", path)
    return out
