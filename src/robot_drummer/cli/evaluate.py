"""``evaluate`` (full-song P/R/F1 and onset F1) and ``play`` (one rollout → MIDI, plot, audio, video)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from robot_drummer import __version__
from robot_drummer.atomic import write_json
from robot_drummer.cli.common import (
    BACKEND,
    BASELINE,
    CHECKPOINT,
    DEVICE,
    GRIP,
    KIT,
    PROGRESS,
    ROLLOUT,
    Command,
    add_options,
    add_settings,
    add_song_loading,
    backend,
    check_backend_argument,
    check_device,
    check_policy_or_run,
    check_run,
    check_run_grip,
    check_song_matches,
    device,
    given,
    given_backends,
    given_grip,
    load_song_argument,
    out_dir_ok,
)
from robot_drummer.errors import UsageError
from robot_drummer.generalist import shipped_run
from robot_drummer.music.arguments import song_label
from robot_drummer.options.evaluate import GENERALIST, POLICIES, Backend, BaselineOptions, baseline_task
from robot_drummer.options.perturb import SUITES, Perturbation, suite


def add_playback(p: argparse.ArgumentParser) -> None:
    """The flags evaluate and play share: baseline policy, song, device, backend, planner timing."""
    p.add_argument(
        "--policy",
        choices=POLICIES,
        help="policy without a run (needs --song): zero, random, the planner, or the generalist network the"
        " package ships (plays any song at once)",
    )
    add_song_loading(p)
    add_options(p, ROLLOUT + DEVICE)
    add_settings(p, BACKEND)  # unset: the device's backend
    add_settings(p, BASELINE)  # given only: a run plays its own grip unless --grip is given (check_run_grip)
    add_options(p, PROGRESS + CHECKPOINT)


def _baseline(args: argparse.Namespace):
    """The task a baseline --policy plays: the planner's flags, --grip and --kit on the default task."""
    from robot_drummer.options.fields import apply

    opts = apply(BaselineOptions(), {k.removeprefix("baseline."): v for k, v in given(args, BASELINE).items()})
    return baseline_task(opts.planner.timing, opts.planner.dynamics, args.kit, opts.stick.grip)


def _check_planner_flags(args: argparse.Namespace, runs: bool) -> None:
    """The standalone planner's flags (--planner-timing, --no-planner-dynamics) with any other policy would be
    ignored: refused (a guided run's guide is its run.json's, set by ``train --guide-*``)."""
    if args.policy == "planner":
        return
    values = vars(args)
    for s in BASELINE:
        if s.path in values and s.path != GRIP[0].path:
            spelled = f"--{'no-' if s.kind is bool and not values[s.path] else ''}{s.flag}"
            who = "a trained run" if runs else f"--policy {args.policy}"
            raise UsageError(f"{spelled}: sets the standalone planner (--policy planner); {who} plays without it")


def _check_playback(args: argparse.Namespace, runs: bool = False) -> None:
    """Device, backend and kit (``runs``: a trained run plays on the kit it was trained on; the generalist plays
    the paper's kit), and no planner flag without the planner."""
    check_backend_argument(args)  # before the device: native + cuda is refused on any machine
    check_device(args)
    _check_planner_flags(args, runs)
    if args.kit == "full" and (runs or args.policy == GENERALIST):
        raise UsageError(
            "full: trained policies play the paper's kit; the full kit plays with --policy planner, zero or random",
            "kit",
        )


class Evaluate(Command):
    name = "evaluate"
    help = "full-song rollouts: P/R/F1 (paper metric) and onset F1"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument("runs", nargs="*", metavar="RUN_DIR", help="trained run directories (several = several seeds)")
        p.add_argument(
            "--song",
            help="MIDI file or builtin:NAME: the song of a baseline, or of a run (a song it was not trained on:"
            " a warning)",
        )
        add_playback(p)
        p.add_argument("--rollouts", type=int, default=20, help="parallel rollouts per run (default 20)")
        p.add_argument("--window", type=float, default=0.05, help="onset-F1 tolerance in seconds (default 0.05)")
        p.add_argument("--json", metavar="OUT", help="write the JSON report here")
        p.add_argument(
            "--perturb",
            metavar="SUITE",
            choices=tuple(SUITES),
            help="play in perturbed worlds, each alone and all together, and print F1 per perturbation"
            f" (native backend; seeded by --seed): {', '.join(SUITES)}",
        )

    def check(self) -> None:
        args = self.args
        if args.rollouts < 1:
            raise UsageError("must be >= 1", "rollouts")
        if args.window <= 0:
            raise UsageError("must be positive", "window")
        check_policy_or_run(args, args.runs, "zero|random|planner|generalist")
        if args.json and not Path(args.json).parent.is_dir():
            raise UsageError(f"{args.json}: folder {Path(args.json).parent} does not exist", "json")
        _check_playback(args, bool(args.runs))
        if args.perturb and ("mjlab" in given_backends(args) or args.device != "cpu"):
            raise UsageError("perturbed worlds are simulated on the native backend (--device cpu)", "perturb")
        # A list, not a dict: the same run given twice is scored twice (as two seeds would be).
        runs = [str(shipped_run())] if args.policy == GENERALIST else args.runs
        self.runs = [(run_dir, *check_run(run_dir, args.checkpoint)[:2]) for run_dir in runs]
        check_run_grip(args, [(GENERALIST if args.policy == GENERALIST else d, cfg) for d, cfg, _ in self.runs])
        fps = self.runs[0][1].task.fps if self.runs else None  # a run's song at its control rate
        self.song = load_song_argument(args, fps=fps) if args.song else None

    def run(self) -> int:
        args = self.args
        dev = device(args)
        if args.perturb:
            return self._perturbed(dev)
        sim = backend(args, dev)
        by_song, checkpoints, planner = self._score(dev, sim)
        from robot_drummer.evaluate.report import report

        reports = {spec: report(spec, scores) for spec, scores in by_song.items()}
        for i, rep in enumerate(reports.values()):
            if i:
                print()
            _print_eval_table(rep)
        print(f"({args.rollouts} rollout(s) per run and song, simulated on the {sim} backend)")
        if checkpoints:
            print("checkpoint played: " + "; ".join(checkpoints))
        if planner:
            _print_planner(planner)
        _print_bounds(reports)
        if args.json:
            # One song: its report; several (a multi-song run): one report per song.
            out = next(iter(reports.values())) if len(reports) == 1 else {"version": __version__, "songs": reports}
            write_json(Path(args.json), out)
            print(f"report: {args.json}")
        return 0

    def _perturbed(self, dev: str) -> int:
        """F1 per perturbation of the suite (``--perturb``): a table, and the rows in ``--json``."""
        args = self.args
        rows = []
        for name, p in suite(args.perturb):
            by_song, _, _ = self._score(dev, "native", p)
            for spec, runs in by_song.items():
                for who, sc in runs.items():
                    rows.append(
                        {
                            "perturbation": name,
                            "settings": p.to_dict(),
                            "song": spec,
                            "run": who,
                            "f1": sc["f1"]["mean"],
                            "f1_std": sc["f1"]["std"],
                            "onset_f1": sc["onset_f1"]["mean"],
                        }
                    )
                    print(f"{name:<20} {who:<28} F1 {sc['f1']['mean']:.3f}  onset F1 {sc['onset_f1']['mean']:.3f}")
        print(f"({args.rollouts} rollout(s) per perturbation, run and song, native backend, seed {args.seed})")
        if args.json:
            meta = {"suite": args.perturb, "seed": args.seed, "rollouts": args.rollouts}
            write_json(Path(args.json), {"version": __version__, "perturb": meta, "rows": rows})
            print(f"report: {args.json}")
        return 0

    def _score(
        self, dev: str, sim: Backend, perturbation: Perturbation | None = None
    ) -> tuple[dict[str, dict[str, dict]], list[str], dict | None]:
        """{song: {run or policy: scores}}, the checkpoint each run played, what the planner chose."""
        from robot_drummer.evaluate.report import score_rollouts, score_run
        from robot_drummer.evaluate.rollout import rollout

        args = self.args
        progress = not args.no_progress
        if args.policy and args.policy != GENERALIST:
            assert self.song is not None
            task = _baseline(args)
            ro = rollout(
                self.song.chain,
                task,
                args.policy,
                args.rollouts,
                dev,
                args.seed,
                sim,
                progress=progress,
                perturbation=perturbation,
                feet=self.song.feet,
            )
            scores = score_rollouts(ro, args.window) | {"backend": ro.backend}
            extra = {"planner": ro.planner} if ro.planner else {}
            return {args.song: {f"policy:{args.policy}": scores | extra}}, [], ro.planner
        by_song: dict[str, dict[str, dict]] = {}
        checkpoints: list[str] = []
        for run_dir, cfg, chains in self.runs:
            songs = dict(zip(cfg.songs, chains, strict=True))
            if args.policy == GENERALIST:  # it plays any song: no warning
                assert self.song is not None
                songs = {args.song: self.song.chain}
            elif self.song is not None:
                same = [spec for spec, c in songs.items() if c == self.song.chain]
                if not same:
                    print(
                        f"robot-drummer: warning: {args.song} is not a song {run_dir} was trained on"
                        f" ({', '.join(cfg.songs)}); scoring it anyway",
                        file=sys.stderr,
                    )
                songs = {same[0] if same else args.song: self.song.chain}
            scores = score_run(
                run_dir,
                songs,
                args.rollouts,
                dev,
                args.seed,
                sim,
                args.window,
                args.stochastic,
                progress,
                args.checkpoint,
                perturbation,
            )
            name = f"policy:{GENERALIST}" if args.policy == GENERALIST else run_dir
            for spec, score in scores.items():
                runs = by_song.setdefault(spec, {})
                runs[name if name not in runs else f"{name}#{len(runs) + 1}"] = score
            checkpoints.append(f"{run_dir}: {next(iter(scores.values()))['checkpoint']}")
        return by_song, checkpoints, None


def _print_planner(planner: dict) -> None:
    print(
        f"planner: {planner['timing']} timing (assignment {planner['assignment']}), {planner['strikes']}"
        f" strikes played; {planner['skipped']}"
        f" left out (no stick has time for them), {planner['dropped']} dropped (more than two drums in one step)"
    )
    print(
        f"reach bound: F1 {planner['reach_f1']:.3f} (the most two sticks can play with the planner's stroke"
        " times; no assignment beats it)"
    )
    if planner.get("rushed"):
        print(
            f"dynamics: {planner['rushed']} loud strikes come too soon after their stick's previous one for a"
            " high lift (played from the middle lift: softer than asked)"
        )


def _print_bounds(reports: dict[str, dict]) -> None:
    for spec, rep in reports.items():
        first = next(iter(rep["runs"].values()))  # the song's ceiling and floor: the same in every run
        label = f" of {song_label(spec)}" if len(reports) > 1 else ""
        ceiling = first["two_stick_ceiling_f1"]
        if ceiling < 1.0:
            print(
                f"two-stick ceiling{label}: F1 {ceiling:.3f}"
                " (steps asking for more than two drums cannot be played in full)"
            )
        floor_s = first["timing_floor_s"]
        if not math.isnan(floor_s):  # NaN: the song has no targets
            print(
                f"timing floor{label}: {1000 * floor_s:+.1f} ms (the mean timing error of strikes each in its"
                " target's step, as near its MIDI onset as that step allows)"
            )


def _print_table(header: str, lines: list[str]) -> None:
    print(header)
    print("-" * len(header))
    for line in lines:
        print(line)


def _print_eval_table(rep: dict) -> None:
    """The scores table (P/R/F1, onset F1) and the dynamics table, one row per run."""

    def ms(x):
        return f"{x['mean']:.3f} ± {x['std']:.3f}"

    song = song_label(rep["song"])
    song = song if len(song) <= 22 else song[:21] + "…"
    runs = [(name if len(name) <= 30 else "…" + name[-29:], s) for name, s in rep["runs"].items()]
    rows = [
        f"{song:<22} | {label:<30} | {ms(s['precision'])} | {ms(s['recall'])} | {ms(s['f1'])} | {ms(s['onset_f1'])}"
        for label, s in runs
    ]
    if rep["num_runs"] > 1:
        rows.append(
            f"{song:<22} | {'mean ± std over runs':<30} | {ms(rep['precision'])} | {ms(rep['recall'])}"
            f" | {ms(rep['f1'])} | {ms(rep['onset_f1'])}"
        )
    _print_table(f"{'Song':<22} | {'Policy':<30} | {'P':^13} | {'R':^13} | {'F1':^13} | {'Onset F1':^13}", rows)
    print()
    if any("per_limb" in s for _, s in runs):
        _print_full_kit(song, runs)
        print()
    _print_table(
        f"{'Dynamics':<22} | {'Policy':<30} | {'velocity MAE':^14} | {'Pearson':^7} | {'Spearman':^8}"
        f" | {'vel. onset F1':^13}",
        [
            f"{song:<22} | {label:<30} | {s['velocity_mae']['mean']:^14.1f} | {s['velocity_pearson']['mean']:^7.3f}"
            f" | {s['velocity_spearman']['mean']:^8.3f} | {ms(s['velocity_onset_f1'])}"
            for label, s in runs
        ],
    )


def _print_full_kit(song: str, runs: list[tuple[str, dict]]) -> None:
    """The full kit's table: F1 per limb, the articulation accuracy."""
    limbs = next(s["per_limb"] for _, s in runs if "per_limb" in s)
    _print_table(
        f"{'Full kit':<22} | {'Policy':<30} | " + " | ".join(f"{k + ' F1':^15}" for k in limbs) + " | articulation",
        [
            f"{song:<22} | {label:<30} | "
            + " | ".join(f"{s['per_limb'][k]['f1']['mean']:^15.3f}" for k in limbs)
            + f" | {s['articulation_accuracy']['mean']:^12.3f}"
            for label, s in runs
            if "per_limb" in s
        ],
    )


OUTPUTS = ("video", "audio", "midi", "plot")
DEFAULT_OUTPUTS = {"midi", "plot", "audio"}  # all but the video (slow to render)


class Play(Command):
    name = "play"
    help = "one rollout → performance.mid, drumroll.png, performance.wav, performance.mp4"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument("run", nargs="?", metavar="RUN_DIR")
        p.add_argument("--song", help="MIDI file or builtin:NAME")
        add_playback(p)
        p.add_argument(
            "--out",
            metavar="DIR",
            help="output folder (default RUN_DIR/play, or outputs/<song>-<policy>[-full-kit][-compliant-grip])",
        )
        p.add_argument("--video", action="store_true", help="performance.mp4 with sound")
        p.add_argument("--audio", action="store_true", help="performance.wav")
        p.add_argument("--midi", action="store_true", help="performance.mid")
        p.add_argument("--plot", action="store_true", help="drumroll.png (target vs executed)")
        p.add_argument("--with-band", action="store_true", help="mix the song's other instruments into the audio")

    def check(self) -> None:
        args = self.args
        check_policy_or_run(args, [args.run] if args.run else [], "zero|random|planner|generalist")
        out_dir_ok(args.out, "out")
        self.want = {k for k in OUTPUTS if getattr(args, k)} or set(DEFAULT_OUTPUTS)
        if args.with_band and not self.want & {"audio", "video"}:
            raise UsageError("needs --audio or --video", "with_band")
        _check_playback(args, bool(args.run))
        if args.policy == GENERALIST:
            self.cfg = check_run(str(shipped_run()))[0]
            check_run_grip(args, [(GENERALIST, self.cfg)])
            self.song = load_song_argument(args, fps=self.cfg.task.fps)
        elif args.run:
            self.cfg, chains, _ = check_run(args.run, args.checkpoint)
            check_run_grip(args, [(args.run, self.cfg)])
            self.chain = chains[0]
            check_song_matches(args, self.chain)
        else:
            self.song = load_song_argument(args)

    def run(self) -> int:
        from robot_drummer.evaluate.report import score_rollouts
        from robot_drummer.evaluate.rollout import load_run_policy, rollout
        from robot_drummer.render import performance

        args = self.args
        dev = device(args)
        sim = backend(args, dev)
        progress = not args.no_progress
        if args.policy == GENERALIST:
            cfg, _, policy = load_run_policy(shipped_run(), device=dev, stochastic=args.stochastic)
            chain, song_spec = self.song.chain, args.song
            ro = rollout(chain, cfg.task, policy, 1, dev, args.seed, sim, progress=progress)
            out = Path(args.out) if args.out else Path("outputs") / f"{self.song.name}-{GENERALIST}"
        elif args.policy:
            chain, task, song_spec = self.song.chain, _baseline(args), args.song
            ro = rollout(chain, task, args.policy, 1, dev, args.seed, sim, progress=progress, feet=self.song.feet)
            out = Path(args.out) if args.out else Path("outputs") / _baseline_folder(self.song.name, args)
        else:
            cfg, chain, policy = load_run_policy(
                args.run, device=dev, stochastic=args.stochastic, checkpoint=args.checkpoint
            )
            ro = rollout(chain, cfg.task, policy, 1, dev, args.seed, sim, progress=progress)
            song_spec = cfg.song
            out = Path(args.out) if args.out else Path(args.run) / "play"
        out_dir_ok(str(out), "out")
        out.mkdir(parents=True, exist_ok=True)
        score = score_rollouts(ro)
        log = ro.hit_log(0)
        written = performance.write_outputs(
            ro, log, song_spec, out, self.want, with_band=args.with_band, progress=progress
        )
        write_json(out / "hits.json", {"song": song_spec, "policy": ro.policy, "backend": ro.backend, "hits": log})
        print(
            f"{song_spec}: F1 {score['f1']['mean']:.3f}, onset F1 {score['onset_f1']['mean']:.3f}, "
            f"{sum(h['result'] == 'correct' for h in log)} correct, {sum(h['result'] == 'wrong' for h in log)} wrong, "
            f"{sum(h['result'] == 'missed' for h in log)} missed; velocity MAE {score['velocity_mae']['mean']:.1f},"
            f" Pearson {score['velocity_pearson']['mean']:.3f}, velocity-aware onset F1"
            f" {score['velocity_onset_f1']['mean']:.3f}"
        )
        if "per_limb" in score:
            print("  " + _full_kit_line(score))
        for p in written + [out / "hits.json"]:
            print(f"  {p}")
        return 0


def _baseline_folder(song: str, args: argparse.Namespace) -> str:
    """``<song>-<policy>``, then the kit and the grip where they are not the default: two baselines that play
    differently do not share a folder."""
    parts = [song, args.policy]
    if args.kit != KIT.default:
        parts.append(f"{args.kit}-kit")
    if (grip := given_grip(args)) not in (None, GRIP[0].default):
        parts.append(f"{grip}-grip")
    return "-".join(parts)


def _full_kit_line(s: dict) -> str:
    """The full kit's scores in one line: F1 per limb and the hi-hat's articulation accuracy."""
    limbs = ", ".join(f"{limb} {v['f1']['mean']:.3f}" for limb, v in s["per_limb"].items())
    acc = s["articulation_accuracy"]["mean"]
    art = "n/a (no hi-hat strike)" if math.isnan(acc) else f"{acc:.3f} (hi-hat strikes open/closed as asked)"
    return f"full kit: F1 per limb: {limbs}; articulation accuracy {art}"
