"""``robot-drummer`` command line: songs, analyze (and the training commands).

Errors in the user's input (bad files, impossible options) print one line on
stderr and exit with status 2; they never show a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
import typing
from pathlib import Path

from robot_drummer import __version__
from robot_drummer.atomic import write_json

EXIT_USAGE = 2
# Commands that load warp (initialised once in main(), with its CUDA-driver warning filtered).
SIMULATOR_COMMANDS = ("train", "bench", "evaluate", "play", "export", "view", "experiment")
Backend = typing.Literal["native", "mjlab"]  # = evaluate.rollout.Backend (here so --help imports no simulator)
BACKENDS: tuple[str, ...] = typing.get_args(Backend)
EVAL_EVERY = 25  # train --eval-every default: full-song validation every 25 iterations
CHECKPOINT_HELP = (
    "best, latest, iteration N, model_N.pt or a path (default: model_best.pt if training kept one"
    " (train --eval-every), else the latest)"
)
PLANNER_TIMINGS = ("best", "open-loop", "closed-loop")  # = planner.plan.TIMINGS
PLANNER_TIMING_HELP = (
    "with --policy planner: its downstroke timing — best (replay both in simulation, keep the better;"
    " default), open-loop (calibrated leads) or closed-loop (predicted)"
)
BACKEND_HELP = (
    "simulator of the rollouts: native (plain MuJoCo, default on --device cpu) or mjlab (MuJoCo Warp, default on cuda)"
)


class UsageError(Exception):
    """A problem with the user's input: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not usage + message
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _fail(message: str) -> None:
    print(f"robot-drummer: error: {message}", file=sys.stderr)


# --------------------------------------------------------------------- songs
def cmd_songs(args: argparse.Namespace) -> int:
    from robot_drummer.music.song import load_song
    from robot_drummer.music.songs import BUILTIN_SONGS

    if args.export:
        out = Path(args.export)
        if out.exists() and not out.is_dir():
            raise UsageError(f"{out}: exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        for song in BUILTIN_SONGS.values():
            path = song.write(out / f"{song.name}.mid")
            print(path)
        return 0
    for song in BUILTIN_SONGS.values():
        s = load_song(f"builtin:{song.name}")
        used = [d for d, n in s.chain.hits_per_drum.items() if n]
        print(
            f"{song.name:<12} {song.bpm:>5g} BPM  {song.bars} bars of {song.beats_per_bar}/4  "
            f"drums: {', '.join(used)}  — {song.description}"
        )
    return 0


# ------------------------------------------------------------------- analyze
def _expand_paths(paths: list[str]) -> tuple[list[str], list[str]]:
    """Song arguments → (songs to analyse, error lines)."""
    from robot_drummer.music.song import find_midi_files, is_builtin

    songs, errors = [], []
    for p in paths:
        if is_builtin(p):
            songs.append(p)
        elif Path(p).is_dir():
            found = find_midi_files(p)
            if not found:
                errors.append(f"{p}: folder contains no .mid/.midi files")
            songs.extend(str(f) for f in found)
        else:
            songs.append(p)
    return songs, errors


def _plot_path(base: Path, name: str, many: bool) -> Path:
    return base.with_name(f"{base.stem}_{name}{base.suffix or '.png'}") if many else base


def _load_user_mapping(path: str | None) -> dict[int, str] | None:
    if path is None:
        return None
    from robot_drummer.music.mapping import load_mapping_file

    try:
        return load_mapping_file(path)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def cmd_analyze(args: argparse.Namespace) -> int:
    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import load_song

    if not 0 < args.fps <= 1000:
        raise UsageError(f"--fps must be in (0, 1000] Hz, got {args.fps:g}")
    if args.plot and Path(args.plot).suffix.lower() not in ("", ".png"):
        raise UsageError(f"--plot {args.plot}: only PNG output is supported")
    user_mapping = _load_user_mapping(args.mapping)
    specs, errors = _expand_paths(args.paths)
    for e in errors:
        _fail(e)
    songs = []
    for spec in specs:
        try:
            songs.append(
                load_song(spec, fps=args.fps, user_mapping=user_mapping, merge_articulations=args.merge_articulations)
            )
        except MidiError as exc:
            _fail(str(exc))
            errors.append(str(exc))
    reports = [s.report() for s in songs]
    if args.json:
        print(json.dumps(reports, indent=2))
    elif songs:
        _print_table(songs, reports)
    if args.plot and songs:
        from robot_drummer.render.plots import plot_drumroll

        base = Path(args.plot)
        if not base.parent.is_dir():
            raise UsageError(f"--plot {args.plot}: folder {base.parent} does not exist")
        for s in songs:
            path = _plot_path(base, s.name, len(songs) > 1)
            plot_drumroll(s.chain.targets, s.chain.fps, path, title=f"{s.name} — contact chain @ {s.chain.fps:g} Hz")
            if not args.json:
                print(f"drum-roll plot: {path}")
    return EXIT_USAGE if errors else 0


def _print_table(songs, reports) -> None:
    header = f"{'Song':<28} | #Drums | Entropy |   nPVI |    BPM | Polyphony (%) |  Hits | Duration (s)"
    print(header)
    print("-" * len(header))
    for s, r in zip(songs, reports, strict=False):
        name = s.name if len(s.name) <= 28 else s.name[:27] + "…"
        print(
            f"{name:<28} | {r['drums']:>6} | {r['entropy']:>7.2f} | {r['npvi']:>6.2f} | {r['bpm']:>6.1f} |"
            f" {r['polyphony']:>13.2f} | {r['hits']:>5} | {r['duration_s']:>12.1f}"
        )
    print()
    for s, r in zip(songs, reports, strict=False):
        d = s.details()
        dropped = ", ".join(f"{k} {v}" for k, v in r["dropped_notes"].items() if v) or "none"
        tempo = f"{r['bpm']:g} BPM"
        if r["tempo_changes"]:
            tempo += f" ({r['tempo_changes']} changes, {d['bpm_min']:g}–{d['bpm_max']:g})"
        print(f"{s.name}: {s.source}")
        print(f"  mapping ({s.mapping.source}): {s.mapping.describe()}")
        print("  hits per drum: " + ", ".join(f"{k} {v}" for k, v in d["hits_per_drum"].items() if v))
        print(
            f"  dropped notes: {dropped} · tempo {tempo} · time-signature changes {r['time_signature_changes']}"
            f" · {r['contact_steps']} contact steps @ {d['fps']:g} Hz · {d['drum_instruments']} drum track(s)"
        )


# ---------------------------------------------------------------------- train
def _song_for_training(args, spec: str | None = None):
    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import load_song

    try:
        return load_song(
            spec or args.song,
            fps=50.0,
            user_mapping=_load_user_mapping(args.mapping),
            merge_articulations=args.merge_articulations,
        )
    except MidiError as exc:
        raise UsageError(str(exc)) from None


def _training_songs(args) -> list[str]:
    """The song arguments of ``train --song …``: each a MIDI file, builtin:NAME, a folder or a .txt list file."""
    from robot_drummer.music.song import find_midi_files, is_builtin

    songs: list[str] = []
    for spec in args.song:
        path = Path(spec)
        if is_builtin(spec):
            songs.append(spec)
        elif path.is_dir():
            found = find_midi_files(path)
            if not found:
                raise UsageError(f"--song {spec}: folder contains no .mid/.midi files")
            songs.extend(str(f) for f in found)
        elif path.suffix.lower() == ".txt":
            if not path.is_file():
                raise UsageError(f"--song {spec}: no such file")
            # One song argument a line; relative paths are relative to the list file.
            for line in path.read_text().splitlines():
                line = line.split("#", 1)[0].strip()
                if line:
                    songs.append(line if is_builtin(line) or Path(line).is_absolute() else str(path.parent / line))
            if not songs:
                raise UsageError(f"--song {spec}: the list names no song")
        else:
            songs.append(spec)
    if len(set(songs)) != len(songs):
        raise UsageError("--song: a song is given twice")
    return songs


def _device(args) -> str:
    import torch

    if args.gpu_ids and len(args.gpu_ids) > 1:
        raise UsageError(
            "several --gpu-ids: multi-GPU training runs through mjlab's launcher: "
            "`train RobotDrummer-G1-v0 --gpu-ids " + " ".join(map(str, args.gpu_ids)) + "` (see docs/training.md)"
        )
    if args.device == "cpu":
        return "cpu"
    if not torch.cuda.is_available():
        raise UsageError("--device cuda: no CUDA GPU is available on this machine (use --device cpu)")
    gpu = args.gpu_ids[0] if args.gpu_ids else 0
    if gpu >= torch.cuda.device_count():
        raise UsageError(f"--gpu-ids {gpu}: only {torch.cuda.device_count()} GPU(s) visible")
    return f"cuda:{gpu}"


def cmd_train(args: argparse.Namespace) -> int:
    from robot_drummer import runs
    from robot_drummer.tasks.drumming.config.g1.rl_cfg import PPOOptions
    from robot_drummer.tasks.drumming.drumming_env_cfg import REWARD_TERMS, TaskOptions
    from robot_drummer.train import train

    if args.iterations < 1:
        raise UsageError("--iterations must be >= 1")
    if args.tolerance is not None and args.tolerance < 0:
        raise UsageError("--tolerance must be >= 0")
    if args.max_minutes is not None and not args.max_minutes > 0:
        raise UsageError("--max-minutes must be > 0")
    if args.eval_every < 0:
        raise UsageError("--eval-every must be >= 0")
    if args.critic_warmup < 0:
        raise UsageError("--critic-warmup must be >= 0")
    if args.resume:
        run_dir = Path(args.resume)
        try:
            cfg, chains = runs.load_run_chains(run_dir)
        except (FileNotFoundError, ValueError) as exc:
            raise UsageError(str(exc)) from None
        ckpt = runs.latest_checkpoint(run_dir)
        if ckpt is None:
            raise UsageError(f"{run_dir}: has no checkpoint to resume from")
        print(f"resuming {run_dir} from {ckpt.name} for {args.iterations} more iterations")
        stats = train(
            cfg,
            chains,
            run_dir,
            args.iterations,
            resume=True,
            progress=not args.no_progress,
            max_minutes=args.max_minutes,
            validation=_validation(cfg, chains, run_dir),
        )
        _print_train_summary(run_dir, stats)
        return 0
    if not args.song:
        raise UsageError("train needs --song SONG (a MIDI file or builtin:NAME), or --resume RUN_DIR")
    for name, val in (
        ("--num-envs", args.num_envs),
        ("--segment-seconds", args.segment_seconds),
        ("--lr", args.lr),
        ("--init-std", args.init_std),
    ):
        if val is not None and val <= 0:
            raise UsageError(f"{name} must be positive")
    device = _device(args)
    specs = _training_songs(args)
    loaded = [_song_for_training(args, spec) for spec in specs]
    song = loaded[0]
    task = TaskOptions(
        num_envs=args.num_envs,
        decomposition=not args.no_decomposition,
        segment_seconds=args.segment_seconds,
        music_state_init=not args.no_music_state_init,
        lookahead_s=args.lookahead,
        observation=args.observation,
        action_scale=args.action_scale,
        force_threshold=args.force_threshold,
        planner_timing=args.planner_timing,
        planner_state_init=args.planner_state_init,
    )
    ppo = PPOOptions(
        learning_rate=args.lr,
        schedule=args.schedule,
        entropy_coef=args.entropy_coef,
        save_interval=args.save_interval,
        critic_warmup=args.critic_warmup,
    )
    cfg = runs.new_run_config(
        specs[0],
        task,
        ppo,
        preset=args.preset,
        guidance=args.guidance,
        tolerance=args.tolerance,
        restrike_weight=args.restrike_weight,
        init_std=args.init_std,
        mapping=song.mapping.as_json(),
        merge_articulations=args.merge_articulations,
        seed=args.seed,
        device=device,
        songs=specs,
        eval_every=args.eval_every,
    )
    weights = set(REWARD_TERMS.values())  # RewardWeights fields: correct, wrong, …
    for term in args.disable_reward or []:
        name = term if term in weights else REWARD_TERMS.get(term)  # a field or an env-config term name
        if name is None:
            raise UsageError(f"--disable-reward {term}: unknown term (one of {', '.join(REWARD_TERMS.values())})")
        cfg.task = cfg.task.replace(rewards=dataclasses.replace(cfg.task.rewards, **{name: 0.0}))
    name = song.name if len(loaded) == 1 else f"{song.name}+{len(loaded) - 1}"
    run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
    if run_dir.exists() and any(run_dir.iterdir()):
        raise UsageError(f"{run_dir}: run directory exists and is not empty (use --resume {run_dir} to continue it)")
    contacts = sum(len(s.chain) for s in loaded)
    what = song.name if len(loaded) == 1 else f"{len(loaded)} songs ({', '.join(s.name for s in loaded)})"
    what += f": {contacts} contact steps"
    print(f"training on {what}, {task.num_envs} envs, {args.iterations} iterations, device {device}")
    print(f"run directory: {run_dir}  (TensorBoard: tensorboard --logdir {run_dir})")
    chains = [s.chain for s in loaded]
    stats = train(
        cfg,
        chains,
        run_dir,
        args.iterations,
        progress=not args.no_progress,
        max_minutes=args.max_minutes,
        validation=_validation(cfg, chains, run_dir),
    )
    _print_train_summary(run_dir, stats)
    return 0


def _validation(cfg, chains: list, run_dir: Path):
    """The full-song validation of a run with ``eval_every`` > 0 (train closes it)."""
    if cfg.eval_every < 1:
        return None
    from robot_drummer.evaluate.validation import FullSongValidation

    return FullSongValidation(chains, cfg.task, run_dir, cfg.device)


def _print_train_summary(run_dir: Path, stats: dict) -> None:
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


# ------------------------------------------------------------ evaluate / play
def _load_run(run_dir: str, device: str, stochastic: bool, checkpoint: str | None = None):
    from robot_drummer.evaluate.rollout import load_run_policy

    try:
        return load_run_policy(run_dir, device=device, stochastic=stochastic, checkpoint=checkpoint)
    except (FileNotFoundError, ValueError) as exc:
        raise UsageError(str(exc)) from None


def _backend(args, device: str) -> Backend:
    from robot_drummer.evaluate.rollout import default_backend

    if args.backend == "native" and device != "cpu":
        raise UsageError("--backend native runs on the CPU; use --backend mjlab with --device cuda")
    return args.backend or default_backend(device)


def _check_song_matches(args, chain) -> None:
    if args.song:
        song = _song_for_training(args)
        if not song.chain.same_targets(chain):
            raise UsageError(
                f"--song {args.song} is not the song this run was trained on; evaluate it with --policy or train on it"
            )


def _check_run_dirs(paths: list[str]) -> None:
    """Refuse what is not a run directory before the simulator is imported (seconds of start-up)."""
    for p in paths:
        if not (Path(p) / "run.json").is_file() or not (Path(p) / "chain.npz").is_file():
            raise UsageError(f"{p}: not a Robot Drummer run directory (no run.json/chain.npz)")


def cmd_evaluate(args: argparse.Namespace) -> int:
    if args.rollouts < 1:
        raise UsageError("--rollouts must be >= 1")
    if args.window <= 0:
        raise UsageError("--window must be positive")
    if bool(args.runs) == bool(args.policy):
        raise UsageError("give RUN_DIR... or --policy zero|random|planner (with --song)")
    if args.json and Path(args.json).parent and not Path(args.json).parent.is_dir():
        raise UsageError(f"--json {args.json}: folder {Path(args.json).parent} does not exist")
    if args.policy and not args.song:
        raise UsageError(f"--policy {args.policy} needs --song SONG")
    if args.policy and args.checkpoint:
        raise UsageError("--checkpoint picks a checkpoint of RUN_DIR; --policy has none")
    _check_run_dirs(args.runs)
    from robot_drummer.evaluate.report import report, score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.tasks.drumming.drumming_env_cfg import TaskOptions

    device = "cpu" if args.device == "cpu" else _device(args)
    backend = _backend(args, device)
    progress = not args.no_progress
    by_song: dict[str, dict[str, dict]] = {}  # song → {run or policy: scores}
    checkpoints: list[str] = []  # per run: the checkpoint it played
    planner = None  # with --policy planner: what it chose (Rollouts.planner)
    if args.policy:
        song = _song_for_training(args)
        ro = rollout(
            song.chain,
            TaskOptions(planner_timing=args.planner_timing),
            args.policy,
            args.rollouts,
            device,
            args.seed,
            backend,
            progress=progress,
        )
        planner = ro.planner
        scores = score_rollouts(ro, args.window) | {"backend": ro.backend}
        by_song[args.song] = {f"policy:{args.policy}": scores | ({"planner": planner} if planner else {})}
    else:
        from robot_drummer.evaluate.report import score_run

        other = _song_for_training(args) if args.song else None
        for run_dir in args.runs:
            cfg, chains = _load_run_chains(run_dir)
            songs = dict(zip(cfg.songs, chains, strict=True))
            if other is not None:
                same = [spec for spec, c in songs.items() if c == other.chain]
                if not same:
                    print(
                        f"robot-drummer: warning: {args.song} is not a song {run_dir} was trained on"
                        f" ({', '.join(cfg.songs)}); scoring it anyway",
                        file=sys.stderr,
                    )
                songs = {same[0] if same else args.song: other.chain}
            try:
                scores = score_run(
                    run_dir,
                    songs,
                    args.rollouts,
                    device,
                    args.seed,
                    backend,
                    args.window,
                    args.stochastic,
                    progress,
                    args.checkpoint,
                )
            except (FileNotFoundError, ValueError) as exc:
                raise UsageError(str(exc)) from None
            for spec, score in scores.items():
                runs = by_song.setdefault(spec, {})
                runs[str(run_dir) if str(run_dir) not in runs else f"{run_dir}#{len(runs) + 1}"] = score
            checkpoints.append(f"{run_dir}: {next(iter(scores.values()))['checkpoint']}")
    reports = {spec: report(spec, scores) for spec, scores in by_song.items()}
    for i, rep in enumerate(reports.values()):
        if i:
            print()
        _print_eval_table(rep)
    print(f"({args.rollouts} rollout(s) per run and song, simulated on the {backend} backend)")
    if checkpoints:
        print("checkpoint played: " + "; ".join(checkpoints))
    if planner:
        print(
            f"planner: {planner['timing']} timing (assignment {planner['assignment']}), {planner['strikes']}"
            f" strikes played; {planner['skipped']}"
            f" left out (no stick has time for them), {planner['dropped']} dropped (more than two drums in one step)"
        )
        print(
            f"reach bound: F1 {planner['reach_f1']:.3f} (the most two sticks can play with the planner's stroke"
            " times; no assignment beats it)"
        )
    for spec, rep in reports.items():
        first = next(iter(rep["runs"].values()))  # the song's ceiling and floor: the same in every run
        ceiling = first["two_stick_ceiling_f1"]
        if ceiling < 1.0:
            label = f" of {_song_label(spec)}" if len(reports) > 1 else ""
            print(
                f"two-stick ceiling{label}: F1 {ceiling:.3f}"
                " (steps asking for more than two drums cannot be played in full)"
            )
        floor_s = first["timing_floor_s"]
        if not math.isnan(floor_s):  # NaN: the song has no targets
            label = f" of {_song_label(spec)}" if len(reports) > 1 else ""
            print(
                f"timing floor{label}: {1000 * floor_s:+.1f} ms (the mean timing error of strikes each in its"
                " target's step, as near its MIDI onset as that step allows)"
            )
    if args.json:
        # One song: its report; several (a multi-song run): one report per song.
        out = next(iter(reports.values())) if len(reports) == 1 else {"version": __version__, "songs": reports}
        write_json(Path(args.json), out)
        print(f"report: {args.json}")
    return 0


def _load_run_chains(run_dir: str):
    from robot_drummer.runs import load_run_chains

    try:
        return load_run_chains(run_dir)
    except (FileNotFoundError, ValueError) as exc:
        raise UsageError(str(exc)) from None


def _print_eval_table(rep: dict) -> None:
    def ms(x):
        return f"{x['mean']:.3f} ± {x['std']:.3f}"

    def cut(text: str, width: int) -> str:
        return text if len(text) <= width else text[: width - 1] + "…"

    song = cut(_song_label(rep["song"]), 22)
    header = f"{'Song':<22} | {'Policy':<30} | {'P':^13} | {'R':^13} | {'F1':^13} | {'Onset F1':^13}"
    print(header)
    print("-" * len(header))
    for name, s in rep["runs"].items():
        label = name if len(name) <= 30 else "…" + name[-29:]
        print(
            f"{song:<22} | {label:<30} | {ms(s['precision'])} | {ms(s['recall'])} | {ms(s['f1'])} | {ms(s['onset_f1'])}"
        )
    if rep["num_runs"] > 1:
        print(
            f"{song:<22} | {'mean ± std over runs':<30} | {ms(rep['precision'])} | {ms(rep['recall'])}"
            f" | {ms(rep['f1'])} | {ms(rep['onset_f1'])}"
        )


def _song_label(spec: str) -> str:
    """What the tables call a song: the built-in name, or the MIDI file's stem (not a cut path)."""
    from robot_drummer.music.song import is_builtin

    return spec.split(":", 1)[1] if is_builtin(spec) else Path(spec).stem


def cmd_play(args: argparse.Namespace) -> int:
    if bool(args.run) == bool(args.policy):
        raise UsageError("give RUN_DIR or --policy zero|random|planner (with --song)")
    if args.policy and not args.song:
        raise UsageError(f"--policy {args.policy} needs --song SONG")
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        raise UsageError(f"--out {args.out}: exists and is not a directory")
    _check_run_dirs([args.run] if args.run else [])
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.tasks.drumming.drumming_env_cfg import TaskOptions

    want = {k for k in ("video", "audio", "midi", "plot") if getattr(args, k)} or {
        "midi",
        "plot",
        "audio",
    }  # default: all but video
    if args.with_band and "audio" not in want and "video" not in want:
        raise UsageError("--with-band needs --audio or --video")
    if args.policy and args.checkpoint:
        raise UsageError("--checkpoint picks a checkpoint of RUN_DIR; --policy has none")
    device = "cpu" if args.device == "cpu" else _device(args)
    backend = _backend(args, device)
    progress = not args.no_progress
    if args.policy:
        if not args.song:
            raise UsageError(f"--policy {args.policy} needs --song SONG")
        song = _song_for_training(args)
        chain, task, song_spec = song.chain, TaskOptions(planner_timing=args.planner_timing), args.song
        ro = rollout(chain, task, args.policy, 1, device, args.seed, backend, progress=progress)
        out = Path(args.out) if args.out else Path("outputs") / f"{song.name}-{args.policy}"
    else:
        cfg, chain, policy = _load_run(args.run, device, args.stochastic, args.checkpoint)
        _check_song_matches(args, chain)
        ro = rollout(chain, cfg.task, policy, 1, device, args.seed, backend, progress=progress)
        song_spec = cfg.song
        out = Path(args.out) if args.out else Path(args.run) / "play"
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    score = score_rollouts(ro)
    log = ro.hit_log(0)
    from robot_drummer.render import performance

    written = performance.write_outputs(
        ro, log, song_spec, out, want, with_band=args.with_band, progress=not args.no_progress
    )
    write_json(out / "hits.json", {"song": song_spec, "policy": ro.policy, "backend": ro.backend, "hits": log})
    print(
        f"{song_spec}: F1 {score['f1']['mean']:.3f}, onset F1 {score['onset_f1']['mean']:.3f}, "
        f"{sum(h['result'] == 'correct' for h in log)} correct, {sum(h['result'] == 'wrong' for h in log)} wrong, "
        f"{sum(h['result'] == 'missed' for h in log)} missed"
    )
    for p in written + [out / "hits.json"]:
        print(f"  {p}")
    return 0


# --------------------------------------------------------------------- export
def cmd_export(args: argparse.Namespace) -> int:
    from robot_drummer.export import ExportError, export_policy

    try:
        res = export_policy(args.run, args.onnx, args.checkpoint)
    except ExportError as exc:
        raise UsageError(str(exc)) from None
    print(f"exported {res.checkpoint} (observation size {res.obs_dim}, 15 actions)")
    print(f"  {res.onnx}")
    print(f"  {res.metadata}")
    return 0


# ----------------------------------------------------------------------- view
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


def cmd_view(args: argparse.Namespace) -> int:
    if bool(args.run) == bool(args.policy):
        raise UsageError("give RUN_DIR or --policy planner|zero|random (with --song)")
    if args.max_steps is not None and args.max_steps < 1:
        raise UsageError("--max-steps must be >= 1")
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port {args.port}: not a TCP port (0 = any free port)")
    if args.policy and not args.song:
        raise UsageError(f"--policy {args.policy} needs --song SONG")
    from robot_drummer.tasks.drumming.drumming_env_cfg import TaskOptions
    from robot_drummer.viewer import Playback, load_playback, make_viewer, run_viewer

    if args.policy:
        song = _song_for_training(args)
        playback = Playback(song.chain, TaskOptions(planner_timing="best"), args.policy, seed=args.seed)
    else:
        try:
            playback = load_playback(args.run, args.checkpoint, seed=args.seed)
        except (FileNotFoundError, ValueError) as exc:
            raise UsageError(str(exc)) from None
        try:
            _check_song_matches(args, playback.chain)
        except UsageError:
            playback.close()
            raise

    def ready(url: str) -> None:
        note = f" (port {args.port} was taken)" if args.port and not url.endswith(f":{args.port}") else ""
        print(f"viewer: {url}{note} — open it in a browser; Ctrl+C stops", flush=True)

    try:
        viewer = make_viewer(playback, args.viewer, args.host, args.port, VIEW_SPEEDS[args.speed], on_ready=ready)
    except ValueError as exc:
        playback.close()
        raise UsageError(str(exc)) from None
    if args.viewer == "native" or type(viewer).__name__ == "NativeViewer":
        print("viewer: MuJoCo window — Space pause/play, → step, Backspace/R restart, +/− speed, 0 = 1x", flush=True)
    run_viewer(viewer, args.max_steps)
    print(viewer.summary())
    return 0


# ---------------------------------------------------------------------- bench
def cmd_bench(args: argparse.Namespace) -> int:
    from robot_drummer.bench import bench_env, bench_rollout

    if any(n < 1 for n in args.num_envs + args.num_rollouts) or args.steps < 1:
        raise UsageError("--num-envs, --num-rollouts and --steps must be >= 1")
    if args.rollout:
        if args.device != "cpu":
            raise UsageError("--rollout benchmarks the native CPU backend (use --device cpu)")
        rows = []
        for n in args.num_rollouts:
            rows.append(bench_rollout(n, steps=max(args.steps, 100)))
            r = rows[-1]
            if not args.json:
                if len(rows) == 1:
                    print(
                        f"{'rollouts':>8} | {'threads':>7} | {'rollout env-steps/s':>19}"
                        f" | {'raw mj_step env-steps/s':>24} | {'ratio':>6}"
                    )
                print(
                    f"{r['num_rollouts']:>8} | {r['threads']:>7} | {r['rollout_env_steps_per_s']:>19.0f}"
                    f" | {r['raw_mj_env_steps_per_s']:>24.0f} | {r['ratio']:>6.2f}"
                )
        if args.json:
            print(json.dumps(rows, indent=2))
        return 0
    if args.device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise UsageError("--device cuda: no CUDA GPU is available on this machine")
    rows = []
    for n in args.num_envs:
        rows.append(bench_env(n, device=args.device, steps=args.steps))
        if not args.json:
            r = rows[-1]
            if len(rows) == 1:
                print(f"{'num_envs':>9} | {'env-steps/s':>12} | {'raw mj_step env-steps/s':>24} | {'ratio':>6}")
            print(
                f"{r['num_envs']:>9} | {r['env_steps_per_s']:>12.0f} | {r['raw_mj_env_steps_per_s']:>24.0f}"
                f" | {r['ratio']:>6.2f}"
            )
    if args.json:
        print(json.dumps(rows, indent=2))
    return 0


# ----------------------------------------------------------------- experiment
def cmd_experiment(args: argparse.Namespace) -> int:
    from robot_drummer.experiments.grid import ExperimentError, check_experiment_dir, default_out, start_experiment
    from robot_drummer.experiments.jobs import job_status
    from robot_drummer.experiments.spec import SpecError, load_spec

    if args.launcher == "ray" and not args.address:
        raise UsageError("--launcher ray needs --address ADDR (the cluster's head, e.g. 10.0.0.1:6379, or auto)")
    if args.address and args.launcher != "ray":
        raise UsageError("--address is for --launcher ray")
    if args.jobs is not None and (args.jobs < 1 or args.launcher != "local"):
        raise UsageError("--jobs N (>= 1) sizes the local pool")
    try:
        spec = load_spec(args.spec)
    except SpecError as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out) if args.out else default_out(spec, args.budget)
    try:
        check_experiment_dir(out, spec, args.budget)
    except ExperimentError as exc:
        raise UsageError(str(exc)) from None
    jobs = spec.jobs(args.budget)
    b = spec.budgets[args.budget]
    if args.dry_run:
        print(
            f"{spec.path}: {spec.title} — {len(jobs)} jobs at budget {args.budget}"
            f" ({b.num_envs} envs × {b.iterations} iterations, seeds {list(b.seeds)}, {b.rollouts} rollouts)"
        )
        total = 0
        for j in jobs:
            steps = b.iterations * b.num_envs * spec.run_config(j, args.budget).ppo.num_steps_per_env
            total += steps
            print(f"  {j.id:<48} {job_status(out, j):<8} {steps:>14,} env-steps  {', '.join(j.songs)}")
        print(f"{total:,} env-steps in all; experiment directory: {out} (dry run: nothing written)")
        return 0
    if args.device == "cuda":
        import torch

        if not torch.cuda.is_available() and args.launcher == "local":
            raise UsageError("--device cuda: no CUDA GPU is available on this machine (use --device cpu)")
    from robot_drummer.experiments import launch

    if args.launcher == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise UsageError("--launcher ray needs Ray: pip install 'robot-drummer[ray]'") from None
        try:
            launch.connect_ray(args.address, args.device)  # before anything is written
        except launch.LaunchError as exc:
            raise UsageError(str(exc)) from None
    todo = start_experiment(out, spec, args.budget, args.device)
    print(f"{spec.title}: {len(jobs)} jobs, {len(jobs) - len(todo)} done already, running {len(todo)} → {out}")
    failed: list[str] = []

    def on_result(job, rec) -> None:
        if rec.get("status") == "done":
            f1 = ", ".join(f"{k} {v:.3f}" for k, v in rec.get("f1", {}).items())
            print(f"  done   {job.id}  F1 {f1}  (train {rec.get('train_wall_s')} s)", flush=True)
        else:
            failed.append(job.id)
            print(f"  FAILED {job.id}: {rec.get('error')}", flush=True)

    if args.launcher == "ray":
        launch.run_ray(spec, args.budget, todo, out, args.device, on_result)
    else:
        workers = args.jobs or launch.default_workers(args.device)
        launch.run_local(spec, args.budget, todo, out, args.device, workers, on_result, progress=not args.no_progress)
    if failed:
        _fail(f"{len(failed)} of {len(jobs)} jobs failed ({', '.join(failed)}); re-run the command to retry them")
        return 1
    print(f"all {len(jobs)} jobs done; tables: robot-drummer report {out}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from robot_drummer.experiments.grid import ExperimentError
    from robot_drummer.experiments.report import write_report
    from robot_drummer.music.midi import MidiError

    try:
        written = write_report(Path(args.experiment))
    except (ExperimentError, MidiError) as exc:  # MidiError: a song of the spec has gone (features need it)
        raise UsageError(str(exc)) from None
    for p in written:
        print(p)
    return 0


# ---------------------------------------------------------------------- main
def _train_arguments(t: argparse.ArgumentParser) -> None:
    """The train flags; every default is read from its dataclass (one home per default)."""
    from robot_drummer.runs import GUIDANCE_MODES, RunConfig
    from robot_drummer.tasks.drumming.config.g1.env_cfgs import PAPER_NUM_ENVS, PRESETS
    from robot_drummer.tasks.drumming.config.g1.rl_cfg import WARM_START_STD, PPOOptions, Schedule
    from robot_drummer.tasks.drumming.drumming_env_cfg import OBSERVATIONS, REWARD_TERMS, PlannerTiming, TaskOptions

    task, ppo, run = TaskOptions(), PPOOptions(), RunConfig(song="")
    t.add_argument(
        "--song",
        action="append",
        help="MIDI file, builtin:NAME, a folder of MIDI files or a .txt list (one song a line);"
        " several --song: one policy learns them all",
    )
    t.add_argument("--mapping", metavar="F", help="TOML note → drum mapping override")
    t.add_argument("--merge-articulations", action="store_true")
    t.add_argument(
        "--num-envs",
        type=int,
        default=task.num_envs,
        help=f"parallel environments (default {task.num_envs}; the paper: {PAPER_NUM_ENVS} on a GPU)",
    )
    t.add_argument("--iterations", type=int, default=100, help="PPO iterations (default 100; the paper: 1500)")
    t.add_argument(
        "--max-minutes",
        type=float,
        help="wall-clock budget: stop (with a checkpoint) before an iteration that would end past it,"
        " counted from the start of training (env build, planner set-up and warm start included)",
    )
    t.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    t.add_argument("--gpu-ids", type=int, nargs="+", help="GPU index (one; several → use mjlab's launcher)")
    t.add_argument("--seed", type=int, default=run.seed)
    t.add_argument("--run-dir", help="where to write the run (default runs/<song>-<time>)")
    t.add_argument("--resume", metavar="RUN_DIR", help="continue a run from its last checkpoint for --iterations more")
    t.add_argument("--no-decomposition", action="store_true", help="train on the whole song per episode (ablation)")
    t.add_argument(
        "--segment-seconds",
        type=float,
        default=task.segment_seconds,
        help=f"target segment length (default {task.segment_seconds:g} s)",
    )
    t.add_argument("--no-music-state-init", action="store_true", help="always start episodes at the segment start")
    t.add_argument(
        "--lookahead",
        type=float,
        default=task.lookahead_s,
        help=f"contact-goal lookahead in seconds (default {task.lookahead_s:g})",
    )
    t.add_argument(
        "--observation",
        choices=OBSERVATIONS,
        default=task.observation,
        help=f"contact goals, phase variable, or neither (ablations; default {task.observation})",
    )
    t.add_argument(
        "--guidance",
        choices=GUIDANCE_MODES,
        default="none",
        help="planner guidance: none (pure PPO, the paper), residual (learn a correction to the planner),"
        " warm-start (behaviour-clone the planner first)",
    )
    t.add_argument(
        "--planner-timing",
        choices=typing.get_args(PlannerTiming),
        default=task.planner_timing,
        help="downstroke timing of the planner that guides RL: open-loop (calibrated leads; default),"
        " closed-loop (predicted) or best (of the two, in simulation)",
    )
    t.add_argument(
        "--planner-state-init",
        action="store_true",
        help="start each training episode in the state the planner drummer's performance has at that"
        " song step instead of the default pose (reference state initialization; with --guidance)",
    )
    t.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        default="paper",
        help="reward preset: paper (exact step, default) or fast (±1 step tolerance + re-strike penalty)",
    )
    t.add_argument("--tolerance", type=int, help="credit strikes within ±N control steps (paper preset: 0)")
    t.add_argument(
        "--restrike-weight",
        type=float,
        help=f"penalty per re-strike of a drum within {task.restrike_window} steps (paper preset: 0 = off)",
    )
    t.add_argument(
        "--disable-reward",
        nargs="+",
        metavar="TERM",
        help="switch reward terms off: " + " ".join(REWARD_TERMS.values()),
    )
    t.add_argument(
        "--action-scale",
        type=float,
        default=task.action_scale,
        help=f"β in q_d = β·a + q0 (default {task.action_scale:g})",
    )
    t.add_argument(
        "--force-threshold",
        type=float,
        default=task.force_threshold,
        help=f"minimum normal force of a hit in N (default {task.force_threshold:g})",
    )
    t.add_argument("--lr", type=float, default=ppo.learning_rate, help=f"learning rate (default {ppo.learning_rate:g})")
    t.add_argument(
        "--schedule",
        choices=typing.get_args(Schedule),
        default=ppo.schedule,
        help=f"learning-rate schedule (default {ppo.schedule})",
    )
    t.add_argument(
        "--init-std",
        type=float,
        help=f"initial action std (default {ppo.init_std:g}; {WARM_START_STD:g} with --guidance warm-start,"
        " so exploration does not wash out the clone)",
    )
    t.add_argument(
        "--critic-warmup",
        type=int,
        default=ppo.critic_warmup,
        metavar="N",
        help="update only the value function for the first N iterations, the actor as it starts"
        f" (residual RL's burn-in; default {ppo.critic_warmup})",
    )
    t.add_argument("--entropy-coef", type=float, default=ppo.entropy_coef, help=f"default {ppo.entropy_coef:g}")
    t.add_argument(
        "--save-interval",
        type=int,
        default=ppo.save_interval,
        help=f"checkpoint every N iterations (default {ppo.save_interval})",
    )
    t.add_argument(
        "--eval-every",
        type=int,
        default=EVAL_EVERY,
        metavar="N",
        help="play the whole song with the deterministic actor before PPO and every N iterations (native"
        f" backend; counts in --max-minutes), keep the best as model_best.pt (default {EVAL_EVERY}; 0: off)",
    )
    t.add_argument("--no-progress", action="store_true", help="no progress bar")


def _selected_command(argv: list[str] | None) -> str | None:
    """The subcommand named on the command line (the first word that is not an option)."""
    return next((a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")), None)


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    """The CLI parser; only the ``selected`` subcommand's mjlab-dependent flags are built."""
    p = _Parser(prog="robot-drummer", description="A simulated humanoid learns to play drum tracks from MIDI.")
    p.add_argument("--version", action="version", version=f"robot-drummer {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("songs", help="list the built-in songs (or export them as MIDI)")
    s.add_argument("--export", metavar="DIR", help="write the built-in songs as .mid files into DIR")
    s.set_defaults(func=cmd_songs)

    a = sub.add_parser("analyze", help="drum-track features of MIDI files (the paper's Table I)")
    a.add_argument(
        "paths", nargs="+", metavar="PATH", help="MIDI files, folders (searched recursively) or builtin:NAME"
    )
    a.add_argument("--json", action="store_true", help="print a JSON list instead of the table")
    a.add_argument("--mapping", metavar="F", help="TOML file overriding the note → drum mapping")
    a.add_argument(
        "--merge-articulations",
        action="store_true",
        help="keep every articulation of a drum (default: the most frequent only)",
    )
    a.add_argument("--fps", type=float, default=50.0, help="control rate of the contact chain in Hz (default 50)")
    a.add_argument("--plot", metavar="OUT.png", help="draw the contact chain as a drum-roll PNG (one per song)")
    a.set_defaults(func=cmd_analyze)

    t = sub.add_parser("train", help="train a drumming policy with PPO on a song")
    if selected == "train":  # its defaults come from the option dataclasses (which import mjlab)
        _train_arguments(t)
    t.set_defaults(func=cmd_train)

    e = sub.add_parser("evaluate", help="full-song rollouts: P/R/F1 (paper metric) and onset F1")
    e.add_argument("runs", nargs="*", metavar="RUN_DIR", help="trained run directories (several = several seeds)")
    e.add_argument(
        "--policy",
        choices=("zero", "random", "planner"),
        help="policy without a run: zero, random or the planner (needs --song)",
    )
    e.add_argument(
        "--song",
        help="MIDI file or builtin:NAME: the song of a baseline, or of a run (a song it was not trained on: a warning)",
    )
    e.add_argument("--mapping", metavar="F")
    e.add_argument("--merge-articulations", action="store_true")
    e.add_argument("--rollouts", type=int, default=20, help="parallel rollouts per run (default 20)")
    e.add_argument("--stochastic", action="store_true", help="sample actions instead of the mean action")
    e.add_argument("--checkpoint", metavar="CKPT", help="of each run: " + CHECKPOINT_HELP)
    e.add_argument("--window", type=float, default=0.05, help="onset-F1 tolerance in seconds (default 0.05)")
    e.add_argument("--json", metavar="OUT", help="write the JSON report here")
    e.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    e.add_argument("--gpu-ids", type=int, nargs="+")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--backend", choices=BACKENDS, help=BACKEND_HELP)
    e.add_argument("--planner-timing", choices=PLANNER_TIMINGS, default="best", help=PLANNER_TIMING_HELP)
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    e.set_defaults(func=cmd_evaluate)

    pl = sub.add_parser("play", help="one rollout → performance.mid, drumroll.png, performance.wav, performance.mp4")
    pl.add_argument("run", nargs="?", metavar="RUN_DIR")
    pl.add_argument(
        "--policy",
        choices=("zero", "random", "planner"),
        help="policy without a run: zero, random or the planner (needs --song)",
    )
    pl.add_argument("--song", help="MIDI file or builtin:NAME")
    pl.add_argument("--checkpoint", metavar="CKPT", help="with RUN_DIR: " + CHECKPOINT_HELP)
    pl.add_argument("--mapping", metavar="F")
    pl.add_argument("--merge-articulations", action="store_true")
    pl.add_argument("--out", metavar="DIR", help="output folder (default RUN_DIR/play, or outputs/<song>-<policy>)")
    pl.add_argument("--video", action="store_true", help="performance.mp4 with sound")
    pl.add_argument("--audio", action="store_true", help="performance.wav")
    pl.add_argument("--midi", action="store_true", help="performance.mid")
    pl.add_argument("--plot", action="store_true", help="drumroll.png (target vs executed)")
    pl.add_argument("--with-band", action="store_true", help="mix the song's other instruments into the audio")
    pl.add_argument("--stochastic", action="store_true")
    pl.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    pl.add_argument("--gpu-ids", type=int, nargs="+")
    pl.add_argument("--seed", type=int, default=0)
    pl.add_argument("--no-progress", action="store_true")
    pl.add_argument("--backend", choices=BACKENDS, help=BACKEND_HELP)
    pl.add_argument("--planner-timing", choices=PLANNER_TIMINGS, default="best", help=PLANNER_TIMING_HELP)
    pl.set_defaults(func=cmd_play)

    x = sub.add_parser("export", help="a trained policy as ONNX + metadata JSON, for use outside this package")
    x.add_argument("run", metavar="RUN_DIR")
    x.add_argument("--onnx", metavar="OUT", help="ONNX file to write (default RUN_DIR/policy.onnx; metadata OUT.json)")
    x.add_argument("--checkpoint", metavar="CKPT", help=CHECKPOINT_HELP)
    x.set_defaults(func=cmd_export)

    v = sub.add_parser("view", help="watch a policy play a song live: web viewer (viser) or a MuJoCo window")
    v.add_argument("run", nargs="?", metavar="RUN_DIR")
    v.add_argument("--policy", choices=("planner", "zero", "random"), help="policy without a run (needs --song)")
    v.add_argument("--song", help="MIDI file or builtin:NAME")
    v.add_argument("--mapping", metavar="F")
    v.add_argument("--merge-articulations", action="store_true")
    v.add_argument("--checkpoint", metavar="CKPT", help=CHECKPOINT_HELP)
    v.add_argument(
        "--viewer",
        choices=("auto", "native", "web"),
        default="auto",
        help="web (viser, in a browser; works headless), native (MuJoCo window) or auto (native with a display)",
    )
    v.add_argument("--host", default="127.0.0.1", help="web: address to serve on (default 127.0.0.1; 0.0.0.0: all)")
    v.add_argument("--port", type=int, default=8080, help="web: port (default 8080; 0 = any free port)")
    v.add_argument("--speed", choices=tuple(VIEW_SPEEDS), default="1", help="initial playback speed (default 1)")
    v.add_argument("--max-steps", type=int, metavar="N", help="stop after N env steps (50 per second of song)")
    v.add_argument("--seed", type=int, default=0)
    v.set_defaults(func=cmd_view)

    ex = sub.add_parser("experiment", help="run a grid of train → evaluate jobs from a spec (experiments/*.toml)")
    ex.add_argument("spec", metavar="SPEC.toml")
    ex.add_argument(
        "--budget", choices=("smoke", "cpu", "paper"), default="cpu", help="scale of every job (the spec's numbers)"
    )
    ex.add_argument("--out", metavar="DIR", help="experiment directory (default runs/experiments/<name>-<budget>)")
    ex.add_argument("--dry-run", action="store_true", help="validate the spec and list the jobs; write nothing")
    ex.add_argument("--launcher", choices=("local", "ray"), default="local", help="where jobs run (default local)")
    ex.add_argument("--address", help="with --launcher ray: the Ray cluster's address (host:port, or auto)")
    ex.add_argument("--jobs", type=int, help="local: jobs at a time (default: one per 2 cores; 1 on a GPU)")
    ex.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    ex.add_argument("--no-progress", action="store_true")
    ex.set_defaults(func=cmd_experiment)

    rp = sub.add_parser("report", help="tables (Markdown, CSV) and plots (PNG) of an experiment directory")
    rp.add_argument("experiment", metavar="EXPERIMENT_DIR")
    rp.set_defaults(func=cmd_report)

    b = sub.add_parser(
        "bench", help="env-steps/s of the training env (or --rollout: of evaluation rollouts) vs raw mj_step"
    )
    b.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    b.add_argument("--num-envs", type=int, nargs="+", default=[64, 256, 1024])
    b.add_argument("--steps", type=int, default=50, help="timed env steps per size (default 50)")
    b.add_argument(
        "--rollout", action="store_true", help="benchmark native full-song rollouts (policy included) instead"
    )
    b.add_argument("--num-rollouts", type=int, nargs="+", default=[1, 20], help="rollout batch sizes (default 1 20)")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    import os

    # Keep MuJoCo Warp's kernel-load lines out of the user's terminal (and out
    # of --json output); warp 1.20 reads this at import time.
    os.environ.setdefault("MJLAB_WARP_QUIET", "1")
    import warnings

    # torch.jit deprecation notices from rsl_rl's import are not the user's concern.
    warnings.filterwarnings("ignore", category=FutureWarning, module=r"torch\.jit.*")
    from robot_drummer.console import EXIT_BROKEN_PIPE, init_warp, stdout_to_devnull

    try:
        if "warp" in sys.modules or any(a in (argv or sys.argv) for a in SIMULATOR_COMMANDS):
            init_warp()  # log level WARNING, and without the CUDA-driver warning on a CPU machine
        parser = build_parser(_selected_command(argv))
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # usage errors, --help, --version
            sys.stdout.flush()
            return int(exc.code or 0)
        if getattr(args, "command", None) in SIMULATOR_COMMANDS:
            from robot_drummer.planner.plan import planner_workers

            planner_workers()  # a bad ROBOT_DRUMMER_PLANNER_WORKERS: one line now, not when a table is first needed
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # a reader that went away fails here, inside the handler, not at exit
        return rc
    except BrokenPipeError:  # `robot-drummer … | head`: stop quietly, as command-line tools do
        stdout_to_devnull()
        return EXIT_BROKEN_PIPE
    except UsageError as exc:
        _fail(str(exc))
        return EXIT_USAGE
    except Exception as exc:  # failures that carry an exit status (e.g. training's NaN/Inf guard): one line
        status = getattr(exc, "exit_status", None)
        if not isinstance(status, int):
            raise
        _fail(str(exc))
        return status
    except KeyboardInterrupt:
        _fail("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
