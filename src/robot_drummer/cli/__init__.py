"""``robot-drummer`` command line: one module per command group, flags generated from the option dataclasses.

Each command first checks its arguments, files and run directories (light: no torch,
mjlab, warp or MuJoCo imported, so ``--help`` and every bad input answer at once), then
runs. A user error — any exception with an ``exit_status``, :class:`~robot_drummer.errors.UsageError`
above all — prints one line on stderr (a setting named by its flag) and exits with its status, no traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from robot_drummer import __version__
from robot_drummer.cli.bench import Bench
from robot_drummer.cli.common import Command, Parser, fail, flag_of
from robot_drummer.cli.evaluate import Evaluate, Play
from robot_drummer.cli.experiment import Experiment, Report
from robot_drummer.cli.export import Export, View
from robot_drummer.cli.generalist import Generalist
from robot_drummer.cli.music import Analyze, Songs
from robot_drummer.cli.train import Train
from robot_drummer.console import EXIT_BROKEN_PIPE, init_warp, stdout_to_devnull
from robot_drummer.errors import UsageError

COMMANDS: tuple[type[Command], ...] = (
    Songs,
    Analyze,
    Train,
    Generalist,
    Evaluate,
    Play,
    Export,
    View,
    Experiment,
    Report,
    Bench,
)


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The whole CLI parser (every command's flags; building it imports no simulator).

    ``argv``: the arguments it will parse, read first for what changes the flags' shown defaults
    (``train --preset fast --help`` shows the preset's values)."""
    p = Parser(prog="robot-drummer", description="A simulated humanoid learns to play drum tracks from MIDI.")
    p.add_argument("--version", action="version", version=f"robot-drummer {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for cmd in COMMANDS:
        c = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        cmd.add_arguments(c, argv)
        c.set_defaults(command_class=cmd)
    return p


def prepare(argv: list[str] | None) -> Command:
    """Parse and check the arguments: the command, ready to run (SystemExit for --help and parse errors)."""
    given = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(given).parse_args(given)
    args.argv = given  # recorded as the run's command (run.json)
    cmd = args.command_class(args)
    cmd.check()
    return cmd


def _message(exc: BaseException) -> str:
    return exc.describe(flag_of) if isinstance(exc, UsageError) else str(exc)


def main(argv: list[str] | None = None) -> int:
    # Keep MuJoCo Warp's kernel-load lines out of the user's terminal (and out
    # of --json output); warp 1.20 reads this at import time.
    os.environ.setdefault("MJLAB_WARP_QUIET", "1")
    # torch.jit deprecation notices from rsl_rl's import are not the user's concern.
    warnings.filterwarnings("ignore", category=FutureWarning, module=r"torch\.jit.*")
    try:
        try:
            cmd = prepare(argv)
        except SystemExit as exc:  # usage errors, --help, --version
            sys.stdout.flush()
            return int(exc.code or 0)
        if cmd.simulator:
            init_warp()  # log level WARNING, and without the CUDA-driver warning on a CPU machine
            from robot_drummer.planner.plan import planner_workers

            planner_workers()  # a bad ROBOT_DRUMMER_PLANNER_WORKERS: one line now, not when a table is first needed
        rc = int(cmd.run() or 0)
        sys.stdout.flush()  # a reader that went away fails here, inside the handler, not at exit
        return rc
    except BrokenPipeError:  # `robot-drummer … | head`: stop quietly, as command-line tools do
        stdout_to_devnull()
        return EXIT_BROKEN_PIPE
    except Exception as exc:  # user errors and failures that carry an exit status (training's NaN/Inf guard)
        status = getattr(exc, "exit_status", None)
        if not isinstance(status, int):
            raise
        fail(_message(exc))
        return status
    except KeyboardInterrupt:
        fail("interrupted")
        return 130


__all__ = ["COMMANDS", "build_parser", "main", "prepare"]
