"""``generalist``: learn the generalist drummer from the planner on the Groove MIDI Dataset."""

from __future__ import annotations

import argparse
import json
import shlex
import time
from collections.abc import Sequence
from pathlib import Path

from robot_drummer.cli.common import PROGRESS, RUN_DIR, Command, add_options, add_settings, flag_of, given
from robot_drummer.errors import UsageError
from robot_drummer.generalist import STATE_FILE
from robot_drummer.music.gmd import GmdError, GmdFile, read_info, select
from robot_drummer.options.fields import apply, settings
from robot_drummer.options.generalist import GeneralistOptions

GENERALIST_SETTINGS = settings(GeneralistOptions)


class Generalist(Command):
    name = "generalist"
    help = "learn one network for any groove: the planner behaviour-cloned on the Groove MIDI Dataset, then DAgger"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument("--gmd", metavar="DIR", help="the Groove MIDI Dataset (the folder of info.csv)")
        add_options(p, RUN_DIR)  # --resume RUN_DIR: a killed run, from its last finished round
        p.add_argument(
            "--validation-songs",
            type=int,
            metavar="N",
            help="score the network after each round on N validation beats in the duration range (default: all)",
        )
        p.add_argument(
            "--ship",
            metavar="RUN_DIR",
            help="copy a finished run into the package as the checkpoint --policy generalist plays (for maintainers)",
        )
        add_options(p, PROGRESS)
        add_settings(p, GENERALIST_SETTINGS, "generalist options (GeneralistOptions)")

    def check(self) -> None:
        args = self.args
        if args.ship:
            if not (Path(args.ship) / STATE_FILE).is_file():
                raise UsageError(f"{args.ship}: not a generalist run (no {STATE_FILE})", "ship")
            return
        if args.resume:
            if flags := [flag_of(path) for path in given(args, GENERALIST_SETTINGS)]:
                raise UsageError(f"--resume continues the run with its own settings; give none (got {' '.join(flags)})")
            self._check_resume(Path(args.resume))
        else:
            self._check_new()

    def _check_new(self) -> None:
        args = self.args
        if not args.gmd:
            raise UsageError("needs --gmd DIR (the Groove MIDI Dataset), or --resume RUN_DIR")
        self.opts = apply(GeneralistOptions(), given(args, GENERALIST_SETTINGS))
        self.opts.validate()
        if args.validation_songs is not None and args.validation_songs < 0:
            raise UsageError("must be >= 0", "validation_songs")
        self.train_files, self.val_files = self._files(args.gmd, self.opts, args.validation_songs)
        run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / f"generalist-{time.strftime('%Y%m%d-%H%M%S')}"
        if run_dir.exists() and any(run_dir.iterdir()):
            raise UsageError(f"{run_dir}: exists and is not empty (use --resume {run_dir} to continue it)", "run_dir")
        self.run_dir = run_dir
        self.command = shlex.join(["robot-drummer", *args.argv])

    def _check_resume(self, run_dir: Path) -> None:
        try:
            state = json.loads((run_dir / STATE_FILE).read_text())
            self.opts = GeneralistOptions(**state["options"])
        except (OSError, ValueError, KeyError, TypeError):
            raise UsageError(
                f"{run_dir}: not a generalist run to resume (no readable {STATE_FILE})", "resume"
            ) from None
        self.train_files = [_file(p) for p in state.get("files", state["train_files"])]
        self.val_files = [_file(p) for p in state["validation_files"]]
        missing = next((f.path for f in self.train_files + self.val_files if not f.path.is_file()), None)
        if missing:
            raise UsageError(f"{missing}: a file of the run is missing", "resume")
        self.run_dir, self.command = run_dir, state["command"]

    @staticmethod
    def _files(root: str, opts: GeneralistOptions, n_val: int | None) -> tuple[list[GmdFile], list[GmdFile]]:
        try:
            files = read_info(root)
        except GmdError as exc:
            raise UsageError(str(exc), "gmd") from None
        span = (opts.min_seconds, opts.max_seconds)
        train = select(files, opts.split, "beat", *span, opts.max_songs, opts.seed)
        if not train:
            raise UsageError(f"no {opts.split} beat of {root} lasts {span[0]:g}-{span[1]:g} s", "gmd")
        val = select(files, "validation", "beat", *span) if opts.split != "validation" else []
        return train, val[:n_val] if n_val is not None else val

    def run(self) -> int:
        from robot_drummer.generalist.learn import Trainer, ship

        args = self.args
        if args.ship:
            from robot_drummer.generalist import SHIPPED

            print(f"shipped {ship(Path(args.ship), SHIPPED)}")
            return 0
        t = Trainer(self.run_dir, self.opts, self.train_files, self.val_files, command=self.command,
                    progress=not args.no_progress)  # fmt: skip
        if args.resume:
            t.resume()
            print(f"resuming {self.run_dir} after round {len(t.log) - 1}")
        else:
            print(f"generalist on {len(self.train_files)} {self.opts.split} beats, validated on {len(self.val_files)}")
            print(f"run directory: {self.run_dir}")
        for row in t.run()[-1:]:
            print(
                f"round {row['round']}: {row['samples']} samples, loss {row['loss']:.4f},"
                f" validation F1 {row['validation_f1']:.3f}, {row['wall_s']:.0f} s in all"
            )
        print(f"kept {len(t.kept or [])} of {len(self.train_files)} files (planner F1 >= {self.opts.min_planner_f1})")
        print(f"play it: robot-drummer evaluate {self.run_dir} --song SONG.mid")
        return 0


def _file(path: str) -> GmdFile:
    """A file of a run being resumed (only its path is read again)."""
    return GmdFile(Path(path), "", 0, "beat", 0.0, "")
