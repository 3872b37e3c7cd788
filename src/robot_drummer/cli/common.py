"""What the commands share: the one-line-error parser, flags generated from settings, songs, devices, runs.

Everything here is light (no torch, mjlab, warp or MuJoCo): a command checks its
arguments with these helpers before it imports the simulator.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import sys
import typing
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from robot_drummer.cli.options import (
    CheckpointOptions,
    DeviceOptions,
    ProgressOptions,
    RolloutOptions,
    RunDirOptions,
    SongOptions,
)
from robot_drummer.errors import UsageError
from robot_drummer.options.evaluate import GENERALIST, Backend, BaselineOptions, check_backend, default_backend
from robot_drummer.options.fields import Setting, pick, settings
from robot_drummer.options.task import TaskOptions
from robot_drummer.runs import RUN_FILE, RunConfig
from robot_drummer.scene_cfg import Grip

EXIT_USAGE = UsageError.exit_status
# Every setting of a run (task, rewards, PPO, run), as train spells it: path → "--flag".
RUN_SETTINGS: tuple[Setting, ...] = settings(RunConfig)
FLAGS: dict[str, str] = {s.path: f"--{s.flag}" for s in RUN_SETTINGS}
GENERATED = "setting"  # the attribute of an argparse action made by add_settings: its Setting
# Flags train spelled otherwise before each flag had one default: the old spelling → the new.
RENAMED = {
    "--planner-timing": "--guide-timing",
    "--planner-edge-margin": "--guide-edge-margin",
    "--no-planner-dynamics": "--no-guide-dynamics",
}


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not usage + message
        if message.startswith("unrecognized arguments:") and (old := _renamed(message)):
            message = (
                f"{old}: the guide's planner is {RENAMED[old]} on train (--planner-timing and"
                " --no-planner-dynamics are the standalone planner's, on evaluate and play)"
            )
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _renamed(message: str) -> str | None:
    words = {w.split("=", 1)[0] for w in message.split()}
    return next((old for old in RENAMED if old in words), None)


class Command:
    """One subcommand: ``check`` (light: every argument, file and run directory) then ``run``.

    ``simulator``: the command imports warp/mjlab when it runs (main initialises warp first).
    """

    name = ""
    help = ""
    simulator = False

    def __init__(self, args: argparse.Namespace):
        self.args = args

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        """The command's flags (``argv``: what will be parsed, for a default that depends on it)."""
        raise NotImplementedError

    def check(self) -> None:
        """Refuse bad input (UsageError) without importing the simulator."""

    def run(self) -> int:
        raise NotImplementedError


def fail(message: str) -> None:
    print(f"robot-drummer: error: {message}", file=sys.stderr)


def flag_of(setting: str) -> str:
    """The flag that sets ``setting`` (a dotted field path, or a command's parameter name)."""
    for path in (setting, f"task.{setting}", f"ppo.{setting}"):
        if path in FLAGS:
            return FLAGS[path]
    return "--" + setting.rsplit(".", 1)[-1].replace("_", "-")


def shown_value(value: Any) -> str:
    """A value as --help shows it (a tuple: its values; a float: %g; None: unset)."""
    if isinstance(value, tuple):
        return " ".join(shown_value(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return "unset" if value is None else str(value)


def add_settings(
    p: argparse.ArgumentParser, chosen: Iterable[Setting], title: str | None = None, defaults: bool = False
) -> None:
    """One flag per setting: type, choices, help and the shown default all read from the field.

    The one place a flag of an option field is made (every command's: tests/test_cli_knobs.py).
    Without ``defaults`` the parsed value is only present when the user gave the flag (``given``):
    the option object is built from the dataclass defaults plus what was given, never from a copy
    of a default. With ``defaults`` (a command's own options: ``--device``, ``--no-progress``, …)
    the field's default is the parsed value when the flag is absent. A bool setting's flag is
    spelled from its default (``--no-x`` when on). ``title``: the flags' group in ``--help``
    (None: the command's own options).
    """
    group = p.add_argument_group(title) if title else p
    for s in chosen:
        text = s.help.replace("%", "%%")
        kw: dict[str, Any] = {"dest": s.path, "default": s.default if defaults else argparse.SUPPRESS}
        if s.kind is bool:
            on = bool(s.default)
            name = f"--no-{s.flag}" if on else f"--{s.flag}"
            kw.update(action="store_false" if on else "store_true")
            kw["help"] = f"turn off: {text}" if on else text
        else:
            name = f"--{s.flag}"
            shown = shown_value(s.default) if s.shown is None else s.shown
            kw.update(type=s.kind, help=f"{text} (default {shown.replace('%', '%%')})")
            if s.choices is not None:
                kw["choices"] = s.choices
            else:
                kw["metavar"] = s.metavar or s.flag.upper().replace("-", "_")
            if s.many:
                kw["nargs"] = "+"
        setattr(group.add_argument(name, **kw), GENERATED, s)  # the field the flag is (tests read it back)


def add_options(p: argparse.ArgumentParser, chosen: Iterable[Setting]) -> None:
    """A command's own options (shared ones: :data:`DEVICE`, :data:`PROGRESS`, …), parsed with their defaults."""
    add_settings(p, chosen, defaults=True)


def given(args: argparse.Namespace, chosen: Iterable[Setting]) -> dict[str, Any]:
    """The settings the user gave on the command line: ``{"task.lookahead_s": 0.3, …}``."""
    values = vars(args)
    return {s.path: _value(s, values[s.path]) for s in chosen if s.path in values}


def _value(s: Setting, value: Any) -> Any:
    return tuple(value) if s.many and value is not None else value


# ---------------------------------------------------------------------------- shared options
# The flags several commands have, each one field (cli/options.py, or the run's own): pick what a command has.
DEVICE = settings(DeviceOptions)  # --device, --gpu-ids
PROGRESS = settings(ProgressOptions)  # --no-progress
ROLLOUT = settings(RolloutOptions)  # --seed, --stochastic (of rollouts: train's --seed is the run's)
CHECKPOINT = settings(CheckpointOptions)  # --checkpoint
# --planner-timing, --no-planner-dynamics, --grip: a baseline policy's (PlannerParams' and StickCfg's defaults).
BASELINE = settings(BaselineOptions, "baseline.", "{}")
GRIP = pick(BASELINE, "baseline.stick.grip")  # a run plays with its own grip (check_run_grip)
RUN_DIR = settings(RunDirOptions)  # --run-dir, --resume
BACKEND = pick(RUN_SETTINGS, "backend")  # --backend: RunConfig.backend, unset → the device's default
# --mapping, --merge-articulations (RunConfig's); --kit: TaskOptions.drum_kit, read as ``kit`` (a baseline's)
SONG = (*settings(SongOptions), *pick(RUN_SETTINGS, "merge_articulations"))
KIT = pick(RUN_SETTINGS, "task.drum_kit")[0].at("kit")


def add_song_loading(p: argparse.ArgumentParser, kit: bool = True) -> None:
    """--mapping, --merge-articulations and --kit: how MIDI notes become drums (``kit`` False: a command whose
    flags already have ``--kit``, the run setting ``task.drum_kit``)."""
    add_options(p, SONG + ((KIT,) if kit else ()))


def user_mapping(args: argparse.Namespace) -> dict[int, str] | None:
    if args.mapping is None:
        return None
    from robot_drummer.music.mapping import load_mapping_file

    return load_mapping_file(args.mapping)


def load_song_argument(
    args: argparse.Namespace, spec: str | None = None, fps: float | None = None, kit: str | None = None
):
    """The Song of ``--song`` (or ``spec``) at the control rate ``fps`` (default: the default task's,
    ``TaskOptions().fps``) on ``kit`` (default ``--kit``), read as the arguments say."""
    from robot_drummer.music.arguments import missing_file

    if problem := missing_file(spec or args.song):  # before the MIDI libraries load
        raise UsageError(problem)
    from robot_drummer.music.song import load_song

    return load_song(
        spec or args.song,
        fps=TaskOptions().fps if fps is None else fps,
        user_mapping=user_mapping(args),
        merge_articulations=args.merge_articulations,
        kit=kit or getattr(args, "kit", KIT.default),
    )


# ---------------------------------------------------------------------------- devices
def cuda_driver_present() -> bool:
    """Whether an NVIDIA driver library loads (no torch needed: without it, there is no CUDA GPU)."""
    name = ctypes.util.find_library("cuda") or "libcuda.so.1"
    try:
        ctypes.CDLL(name)
    except OSError:
        return False
    return True


def check_device(args: argparse.Namespace) -> None:
    """--device and --gpu-ids, before anything is imported (the GPU count is checked by :func:`device`)."""
    gpu_ids = getattr(args, "gpu_ids", None)
    if gpu_ids and len(gpu_ids) > 1:
        raise UsageError(
            "several --gpu-ids: multi-GPU training runs through mjlab's launcher: "
            "`train RobotDrummer-G1-v0 --gpu-ids " + " ".join(map(str, gpu_ids)) + "` (see docs/training.md)"
        )
    if args.device == "cuda" and not cuda_driver_present():
        raise UsageError("cuda: no CUDA GPU is available on this machine (use --device cpu)", "device")


def device(args: argparse.Namespace) -> str:
    """``cpu`` or ``cuda:N`` (imports torch for a CUDA device)."""
    if args.device == "cpu":
        return "cpu"
    import torch

    if not torch.cuda.is_available():
        raise UsageError("cuda: no CUDA GPU is available on this machine (use --device cpu)", "device")
    gpu = args.gpu_ids[0] if getattr(args, "gpu_ids", None) else 0
    if gpu >= torch.cuda.device_count():
        raise UsageError(f"{gpu}: only {torch.cuda.device_count()} GPU(s) visible", "gpu_ids")
    return f"cuda:{gpu}"


def backend(args: argparse.Namespace, dev: str) -> Backend:
    """--backend, or the device's default (native on a CPU, mjlab on a GPU)."""
    named = given_backends(args)
    return typing.cast(Backend, named[0]) if named else default_backend(dev)


def check_backend_argument(args: argparse.Namespace) -> None:
    """--backend (if given) against --device: :func:`~robot_drummer.options.evaluate.check_backend`."""
    for name in given_backends(args):
        check_backend(name, args.device)


def given_backends(args: argparse.Namespace) -> list[str]:
    """The backend(s) --backend names (none given: [])."""
    value = vars(args).get("backend")
    return [] if value is None else [value] if isinstance(value, str) else list(value)


# ---------------------------------------------------------------------------- runs
def given_grip(args: argparse.Namespace) -> Grip | None:
    """The ``--grip`` the user gave (None: not given; the flag is parsed only when given)."""
    return vars(args).get(GRIP[0].path)


def check_run_grip(args: argparse.Namespace, runs: Iterable[tuple[str, RunConfig]]) -> None:
    """A trained policy plays with the grip of its run.json: a ``--grip`` the user gave that is not every
    run's is refused, naming the run (``runs``: (run directory or "the generalist", its config) pairs)."""
    given = given_grip(args)
    for where, cfg in runs:
        if given is not None and given != cfg.task.drummer.stick.grip:
            source = "the generalist's run.json" if where == GENERALIST else str(Path(where) / RUN_FILE)
            raise UsageError(
                f"{given}: a trained policy plays with the grip it was trained with"
                f" ({cfg.task.drummer.stick.grip}, {source})",
                "grip",
            )


def check_run(run_dir: str, checkpoint: str | None = None):
    """(config, chains, checkpoint path) of a run directory — read, not yet loaded into torch."""
    from robot_drummer.runs import load_run_chains, resolve_checkpoint

    cfg, chains = load_run_chains(run_dir)
    return cfg, chains, resolve_checkpoint(run_dir, checkpoint)


def check_song_matches(args: argparse.Namespace, chain) -> None:
    """With --song and a run: the song must be the run's (play and view replay what was learned)."""
    if args.song and not load_song_argument(args, fps=chain.fps).chain.same_targets(chain):
        raise UsageError(
            f"{args.song}: is not the song this run was trained on; evaluate it with --policy or train on it", "song"
        )


def check_policy_or_run(args: argparse.Namespace, runs: list[str], policies: str) -> None:
    """A command plays either trained runs or a baseline --policy (which needs --song and has no checkpoint)."""
    if bool(runs) == bool(args.policy):
        raise UsageError(f"give RUN_DIR or --policy {policies} (with --song)")
    if args.policy and not args.song:
        raise UsageError(f"{args.policy}: needs --song SONG", "policy")
    if args.policy and args.checkpoint:
        raise UsageError("picks a checkpoint of RUN_DIR; --policy has none", "checkpoint")


def out_dir_ok(path: str | None, setting: str) -> None:
    if path and Path(path).exists() and not Path(path).is_dir():
        raise UsageError(f"{path}: exists and is not a directory", setting)
