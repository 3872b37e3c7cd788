"""``train``: PPO on one song or several; every task, reward, PPO and run setting is a flag read from its field."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import time
from collections.abc import Sequence
from pathlib import Path

from robot_drummer.cli.common import (
    DEVICE,
    PROGRESS,
    RUN_DIR,
    RUN_SETTINGS,
    Command,
    add_options,
    add_settings,
    add_song_loading,
    check_backend_argument,
    check_device,
    device,
    flag_of,
    given,
    load_song_argument,
    shown_value,
)
from robot_drummer.errors import UsageError
from robot_drummer.options.fields import Setting
from robot_drummer.options.presets import DEFAULT_PRESET, PRESETS, preset_help
from robot_drummer.options.task import REWARD_TERMS

DEFAULT_ITERATIONS = 100  # a CPU-sized run (the paper: 1500)
REWARD_NAMES = tuple(REWARD_TERMS.values())  # RewardWeights fields: correct, wrong, …
# Arguments of a new run that run.json records (a resumed run keeps its own).
SONG_ARGUMENTS = ("song", "mapping", "merge_articulations", "disable_reward", "run_dir")


def _group(prefix: str):
    return tuple(s for s in RUN_SETTINGS if s.path.startswith(prefix))


TASK_SETTINGS = tuple(s for s in _group("task.") if not s.path.startswith("task.rewards."))
REWARD_SETTINGS = _group("task.rewards.")
PPO_SETTINGS = _group("ppo.")
OTHER_SETTINGS = tuple(s for s in RUN_SETTINGS if "." not in s.path and s.path != "merge_articulations")
TRAIN_SETTINGS = (*TASK_SETTINGS, *REWARD_SETTINGS, *PPO_SETTINGS, *OTHER_SETTINGS)


def preset_in(argv: Sequence[str]) -> str:
    """The preset ``argv`` names (``--preset NAME`` or ``--preset=NAME``; none or an unknown one: the default),
    read before parsing so that ``--help`` can show its values as the flags' defaults."""
    argv = list(argv)
    found = DEFAULT_PRESET
    for i, arg in enumerate(argv):
        if arg == "--preset" and i + 1 < len(argv):
            found = argv[i + 1]
        elif arg.startswith("--preset="):
            found = arg.split("=", 1)[1]
    return found if found in PRESETS else DEFAULT_PRESET


def with_preset(chosen: tuple[Setting, ...], name: str) -> tuple[Setting, ...]:
    """``chosen`` with preset ``name``'s values as their defaults (what a run gets without the flag)."""
    values = PRESETS[name].values
    return tuple(
        s.with_default(values[s.path], f"{shown_value(values[s.path])}: preset {name}") if s.path in values else s
        for s in chosen
    )


def _preset_setting(s: Setting) -> Setting:
    help = f"{s.help}: {preset_help(flag_of)}; train --preset NAME --help shows its values as the defaults"
    return dataclasses.replace(s, help=help) if s.path == "preset" else s


class Train(Command):
    name = "train"
    help = "train a drumming policy with PPO on a song"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        preset = preset_in(argv)
        p.add_argument(
            "--song",
            action="append",
            help="MIDI file, builtin:NAME, a folder of MIDI files or a .txt list (one song a line);"
            " several --song: one policy learns them all",
        )
        add_song_loading(p, kit=False)  # --kit: the run setting task.drum_kit, among the generated flags
        p.add_argument(
            "--iterations", type=int, default=DEFAULT_ITERATIONS, help="PPO iterations (default 100; the paper: 1500)"
        )
        p.add_argument(
            "--max-minutes",
            type=float,
            help="wall-clock budget: stop (with a checkpoint) before an iteration that would end past it,"
            " counted from the start of training (env build, planner set-up and warm start included)",
        )
        add_options(p, DEVICE)
        add_options(p, RUN_DIR)  # --resume RUN_DIR: from its last checkpoint, for --iterations more
        p.add_argument(
            "--disable-reward",
            nargs="+",
            metavar="TERM",
            help="switch reward terms off (weight 0): " + " ".join(REWARD_NAMES),
        )
        add_options(p, PROGRESS)
        named = PRESETS[preset]
        where = f", or preset {preset}'s where it says so" if named.values else ""
        defaults = f"defaults: the dataclass's{where}"
        add_settings(p, with_preset(TASK_SETTINGS, preset), f"task options (TaskOptions; {defaults})")
        add_settings(p, with_preset(REWARD_SETTINGS, preset), f"reward weights (RewardWeights; {defaults})")
        add_settings(p, with_preset(PPO_SETTINGS, preset), f"PPO options (PPOOptions; {defaults})")
        add_settings(p, tuple(map(_preset_setting, OTHER_SETTINGS)), "run options (RunConfig)")

    def check(self) -> None:
        args = self.args
        if args.iterations < 1:
            raise UsageError("must be >= 1", "iterations")
        if args.max_minutes is not None and not args.max_minutes > 0:
            raise UsageError("must be > 0", "max_minutes")
        check_backend_argument(args)  # before the device: native + cuda is refused on any machine
        check_device(args)
        if args.resume:
            _refuse_settings_with_resume(args)
            self._check_resume()
        else:
            self._check_new()

    def _check_resume(self) -> None:
        from robot_drummer.runs import latest_checkpoint, load_run_chains

        run_dir = Path(self.args.resume)
        self.cfg, self.chains = load_run_chains(run_dir)
        if latest_checkpoint(run_dir) is None:
            raise UsageError(f"{run_dir}: has no checkpoint to resume from")
        self.run_dir = run_dir

    def _check_new(self) -> None:
        from robot_drummer.music.arguments import expand_song_arguments, missing_file
        from robot_drummer.runs import new_run_config

        args = self.args
        if not args.song:
            raise UsageError("train needs --song SONG (a MIDI file or builtin:NAME), or --resume RUN_DIR")
        changes = given(args, TRAIN_SETTINGS)
        for term in args.disable_reward or []:
            name = term if term in REWARD_NAMES else REWARD_TERMS.get(term)  # a field or an env-config term name
            if name is None:
                raise UsageError(f"{term}: unknown term (one of {', '.join(REWARD_NAMES)})", "disable_reward")
            changes[f"task.rewards.{name}"] = 0.0
        specs, problems = expand_song_arguments(args.song)
        if problems:
            raise UsageError(problems[0], "song")
        if len(set(specs)) != len(specs):
            raise UsageError("a song is given twice", "song")
        if problem := next(filter(None, map(missing_file, specs)), None):  # before the MIDI libraries load
            raise UsageError(problem)
        cfg = new_run_config(
            specs[0],
            changes=changes,  # with "preset" if --preset was given
            merge_articulations=args.merge_articulations,
            device=args.device,
            songs=specs,
            command=shlex.join(["robot-drummer", *args.argv]),
        )
        self.loaded = [load_song_argument(args, spec, fps=cfg.task.fps, kit=cfg.task.drum_kit) for spec in specs]
        cfg.mapping = self.loaded[0].mapping.as_json()
        song = self.loaded[0]
        name = song.name if len(self.loaded) == 1 else f"{song.name}+{len(self.loaded) - 1}"
        run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
        if run_dir.exists() and any(run_dir.iterdir()):
            raise UsageError(
                f"{run_dir}: run directory exists and is not empty (use --resume {run_dir} to continue it)"
            )
        self.cfg, self.chains, self.run_dir = cfg, [s.chain for s in self.loaded], run_dir

    def run(self) -> int:
        from robot_drummer.train import train

        args, cfg = self.args, self.cfg
        if args.resume:
            from robot_drummer.runs import latest_checkpoint

            ckpt = latest_checkpoint(self.run_dir)
            print(f"resuming {self.run_dir} from {ckpt.name if ckpt else '?'} for {args.iterations} more iterations")
        else:
            cfg.device = device(args)
            loaded = self.loaded
            what = loaded[0].name if len(loaded) == 1 else f"{len(loaded)} songs ({', '.join(s.name for s in loaded)})"
            what += f": {sum(len(s.chain) for s in loaded)} contact steps"
            print(f"training on {what}, {cfg.task.num_envs} envs, {args.iterations} iterations, device {cfg.device}")
            print(f"run directory: {self.run_dir}  (TensorBoard: tensorboard --logdir {self.run_dir})")
        stats = train(
            cfg,
            self.chains,
            self.run_dir,
            args.iterations,
            resume=bool(args.resume),
            progress=not args.no_progress,
            max_minutes=args.max_minutes,
            validation=_validation(cfg, self.chains, self.run_dir),
        )
        _print_summary(self.run_dir, stats)
        return 0


def _refuse_settings_with_resume(args: argparse.Namespace) -> None:
    """A resumed run keeps the settings in its run.json: a setting flag given with --resume would be ignored."""
    flags = [flag_of(path) for path in given(args, TRAIN_SETTINGS)]
    flags += [f"--{name.replace('_', '-')}" for name in SONG_ARGUMENTS if getattr(args, name)]
    flags.sort(key=lambda flag: _position(args.argv, flag))  # as the user typed them
    if flags:
        problem = "--resume continues the run with its own settings (run.json); give no setting flags"
        raise UsageError(f"{problem} (got {' '.join(flags)})")


def _position(argv: list[str], flag: str) -> int:
    return next((i for i, arg in enumerate(argv) if arg == flag or arg.startswith(f"{flag}=")), len(argv))


def _validation(cfg, chains: list, run_dir: Path):
    """The full-song validation of a run with ``eval_every`` > 0 (train closes it)."""
    from robot_drummer.evaluate.validation import FullSongValidation

    return FullSongValidation.for_run(cfg, chains, run_dir)


def _print_summary(run_dir: Path, stats: dict) -> None:
    from robot_drummer.runs import BEST_CHECKPOINT, latest_checkpoint, read_best

    if stats:
        print(
            f"done: iteration {stats['iteration']}, {stats['env_steps']} env-steps, "
            f"mean reward {stats['mean_reward']:.2f}, training F1 {stats['train_f1']:.3f}"
        )
    print(f"checkpoint: {latest_checkpoint(run_dir)}")
    if best := read_best(run_dir):
        print(
            f"best: {run_dir / BEST_CHECKPOINT} (after {best['iterations_trained']} iterations, full-song F1"
            f" {best['f1']:.3f}, onset F1 {best['onset_f1']:.3f}; what evaluate, play, export and view use by default)"
        )
