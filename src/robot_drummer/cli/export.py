"""``export`` (a trained policy as ONNX + metadata) and ``view`` (watch a policy play, live)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from robot_drummer.cli.common import (
    CHECKPOINT,
    GRIP,
    PROGRESS,
    ROLLOUT,
    Command,
    add_options,
    add_settings,
    add_song_loading,
    check_policy_or_run,
    check_run,
    check_run_grip,
    check_song_matches,
    given_grip,
    load_song_argument,
)
from robot_drummer.errors import UsageError
from robot_drummer.generalist import shipped_run
from robot_drummer.options.evaluate import BASELINES, GENERALIST, VIEWERS, baseline_task, check_viewer

VIEW_SPEEDS = {
    "1/32": 1 / 32,
    "1/16": 1 / 16,
    "1/8": 1 / 8,
    "1/4": 1 / 4,
    "1/2": 0.5,
    "1": 1.0,
    "2": 2.0,
    "4": 4.0,
    "8": 8.0,
}


class Export(Command):
    name = "export"
    help = "a trained policy as ONNX + metadata JSON, for use outside this package"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument("run", nargs="?", metavar="RUN_DIR")
        p.add_argument(
            "--policy", choices=(GENERALIST,), help="instead of RUN_DIR: the generalist network the package ships"
        )
        p.add_argument(
            "--onnx",
            metavar="OUT",
            help="ONNX file to write (default RUN_DIR/policy.onnx, with --policy generalist ./generalist.onnx;"
            " metadata OUT.json)",
        )
        add_options(p, CHECKPOINT + PROGRESS)  # progress: a residual run's plan

    def check(self) -> None:
        args = self.args
        if bool(args.run) == bool(args.policy):
            raise UsageError("give RUN_DIR or --policy generalist")
        if args.policy and args.checkpoint:
            raise UsageError("picks a checkpoint of RUN_DIR; --policy has none", "checkpoint")
        self.run_dir = str(shipped_run()) if args.policy else args.run
        self.onnx = args.onnx or (f"{GENERALIST}.onnx" if args.policy else None)
        if self.onnx and not Path(self.onnx).resolve().parent.is_dir():
            raise UsageError(f"{self.onnx}: folder {Path(self.onnx).parent} does not exist", "onnx")
        check_run(self.run_dir, args.checkpoint)

    def run(self) -> int:
        from robot_drummer.export import export_policy

        args = self.args
        res = export_policy(self.run_dir, self.onnx, args.checkpoint, progress=not args.no_progress)
        print(f"exported {res.checkpoint} (observation size {res.obs_dim}, {res.action_dim} actions)")
        print(f"  {res.onnx}")
        print(f"  {res.metadata}")
        return 0


class View(Command):
    name = "view"
    help = "watch a policy play a song live: web viewer (viser) or a MuJoCo window"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument("run", nargs="?", metavar="RUN_DIR")
        p.add_argument("--policy", choices=BASELINES, help="policy without a run (needs --song)")
        p.add_argument("--song", help="MIDI file or builtin:NAME")
        add_song_loading(p)
        add_options(p, CHECKPOINT)
        add_settings(p, GRIP)  # given only: a run plays its own grip unless --grip is given (check_run_grip)
        p.add_argument(
            "--viewer",
            choices=VIEWERS,
            default="auto",
            help="web (viser, in a browser; works headless), native (MuJoCo window) or auto (native with a display)",
        )
        p.add_argument("--host", default="127.0.0.1", help="web: address to serve on (default 127.0.0.1; 0.0.0.0: all)")
        p.add_argument("--port", type=int, default=8080, help="web: port (default 8080; 0 = any free port)")
        p.add_argument("--speed", choices=tuple(VIEW_SPEEDS), default="1", help="initial playback speed (default 1)")
        p.add_argument("--max-steps", type=int, metavar="N", help="stop after N env steps (50 per second of song)")
        add_options(p, ROLLOUT[:1])  # --seed

    def check(self) -> None:
        args = self.args
        check_policy_or_run(args, [args.run] if args.run else [], "planner|zero|random")
        if args.max_steps is not None and args.max_steps < 1:
            raise UsageError("must be >= 1", "max_steps")
        if not 0 <= args.port <= 65535:
            raise UsageError(f"{args.port}: not a TCP port (0 = any free port)", "port")
        check_viewer(args.viewer)  # before the run or song is read: a window needs a display
        if args.run:
            if args.kit == "full":
                raise UsageError("full: trained policies play the paper's kit (--policy planner|zero|random)", "kit")
            cfg, chains, _ = check_run(args.run, args.checkpoint)
            check_run_grip(args, [(args.run, cfg)])
            check_song_matches(args, chains[0])
        else:
            self.song = load_song_argument(args)

    def run(self) -> int:
        from robot_drummer.viewer import Playback, load_playback, make_viewer, run_viewer

        args = self.args
        if args.policy:
            task = baseline_task(kit=args.kit, grip=given_grip(args) or GRIP[0].default)
            playback = Playback(self.song.chain, task, args.policy, seed=args.seed, feet=self.song.feet)
        else:
            playback = load_playback(args.run, args.checkpoint, seed=args.seed)

        def ready(url: str) -> None:
            note = f" (port {args.port} was taken)" if args.port and not url.endswith(f":{args.port}") else ""
            print(f"viewer: {url}{note} — open it in a browser; Ctrl+C stops", flush=True)

        try:
            viewer = make_viewer(playback, args.viewer, args.host, args.port, VIEW_SPEEDS[args.speed], on_ready=ready)
        except UsageError:
            playback.close()
            raise
        if args.viewer == "native" or type(viewer).__name__ == "NativeViewer":
            print(
                "viewer: MuJoCo window — Space pause/play, → step, Backspace/R restart, +/− speed, 0 = 1x", flush=True
            )
        run_viewer(viewer, args.max_steps)
        print(viewer.summary())
        return 0
