"""Robustness over seeds: the planner and trained runs in every world of a perturbation suite.

For one song, the planner drummer and each run directory (its last checkpoint unless ``--checkpoint``) play
every world of the suite as ``robot-drummer evaluate --perturb SUITE --seed K --rollouts 1`` does, once per
seed (the seed draws the kit's directions and the observation noise); per world and player the F1 is
averaged over the seeds. A run's ``retained`` column is its mean F1 in a world over its nominal F1.
``--checkpoint`` takes several (``latest``, ``best``: the checkpoint train kept, ``N``, and ``guide``: a
residual run's actor with zero correction, i.e. its guide, the planner's table replayed in the run's task):
each run then plays once per checkpoint, as the player ``RUN (CHECKPOINT)``.

    python bench/robustness.py ../shared/midi/gmd_soul-groove10_102_beat_4-4.mid runs/soul-dr --seeds 1 2 3 4 5 --jobs 2
    python bench/robustness.py SONG runs/soul-dr --checkpoint best latest guide --jobs 2

writes robustness.json/.csv (rows: world × player × seed) into --out and prints the mean table (markdown).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from common import save_song_rows

os.environ.setdefault("MJLAB_WARP_QUIET", "1")
GUIDE = "guide"


def evaluate(job: tuple[str, str, str, str, int, tuple[str, ...]]) -> list[dict]:
    """One player's ``{perturbation, song, f1, onset_f1}`` rows in every world of the suite, for one seed:
    ``job`` = (player, song, suite, checkpoint, seed, worlds: those only, or all when empty); player
    "planner" or a run directory. What
    ``robot-drummer evaluate --perturb SUITE --seed K --rollouts 1`` plays."""
    from robot_drummer.evaluate.report import score_rollouts, score_run
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.music.song import load_song
    from robot_drummer.options.evaluate import baseline_task
    from robot_drummer.options.perturb import suite

    player, spec, name, checkpoint, seed, only = job
    chain = load_song(spec).chain
    rows = []
    for world, p in suite(name):
        if only and world not in only:
            continue
        if player == "planner":
            ro = rollout(chain, baseline_task(), "planner", 1, seed=seed, backend="native", perturbation=p)
            sc = score_rollouts(ro)
        elif checkpoint == GUIDE:  # the run's task with a zero correction: its guide, replayed
            from robot_drummer.runs import load_run

            task = load_run(player)[0].task
            sc = score_rollouts(rollout(chain, task, "zero", 1, seed=seed, backend="native", perturbation=p))
        else:
            songs = {spec: chain}
            sc = score_run(player, songs, 1, seed=seed, backend="native", checkpoint=checkpoint, perturbation=p)[spec]
        rows.append({"perturbation": world, "song": spec, "f1": sc["f1"]["mean"], "onset_f1": sc["onset_f1"]["mean"]})
    return rows


def not_guided(runs: list[str]) -> str | None:
    """Why ``--checkpoint guide`` cannot play these runs (None: each is a residual run, whose guide it replays)."""
    from robot_drummer.errors import UsageError
    from robot_drummer.runs import load_run

    for run in runs:
        try:
            guidance = load_run(run)[0].task.guidance
        except (UsageError, OSError, ValueError) as exc:
            return f"{run}: {exc}"
        if guidance != "residual":
            return f"{run} is not a residual run (guidance {guidance}): it has no guide"
    return None


def play_all(calls: list, jobs: int):
    """Each call's rows, in order; ``jobs`` > 1: that many at once (a rollout simulates on one core)."""
    if jobs <= 1:
        yield from map(evaluate, calls)
        return
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield from pool.map(evaluate, calls)


def table(rows: list[dict], players: list[str]) -> str:
    """Markdown: per world, each player's mean F1 over the seeds (± std); runs also their retained share."""
    worlds = list(dict.fromkeys(r["perturbation"] for r in rows))
    mean = {
        (w, p): np.mean([r["f1"] for r in rows if r["perturbation"] == w and r["player"] == p])
        for w in worlds
        for p in players
    }
    std = {
        (w, p): np.std([r["f1"] for r in rows if r["perturbation"] == w and r["player"] == p])
        for w in worlds
        for p in players
    }
    head = ["world", *[f"{p} F1" for p in players], *[f"{p} retained" for p in players[1:]]]
    lines = ["| " + " | ".join(head) + " |", "| --- |" + " ---: |" * (len(head) - 1)]
    for w in worlds:
        cells = [f"{mean[w, p]:.3f} ± {std[w, p]:.3f}" for p in players]
        cells += [f"{mean[w, p] / max(mean[worlds[0], p], 1e-9):.2f}" for p in players[1:]]
        lines.append(f"| {w} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("song", help="a MIDI file or builtin:NAME")
    ap.add_argument("runs", nargs="*", help="run directories trained on the song")
    ap.add_argument("--suite", default="robustness")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--checkpoint", nargs="+", default=["latest"],
                    help=f"the runs' checkpoints (default: the last iteration; best, N, {GUIDE})")  # fmt: skip
    ap.add_argument("--worlds", nargs="+", default=[], metavar="WORLD", help="only these worlds of the suite")
    ap.add_argument("--jobs", type=int, default=1, help="(player, seed) evaluations played at once (one core each)")
    ap.add_argument("--out", default="bench/results/robustness")
    args = ap.parse_args()
    from robot_drummer.errors import UsageError
    from robot_drummer.options.perturb import suite

    try:
        names = [world for world, _ in suite(args.suite)]
    except UsageError as exc:
        print(f"error: --suite: {exc.problem}", file=sys.stderr)
        return 2
    if unknown := [w for w in args.worlds if w not in names]:
        print(f"error: --worlds: {', '.join(unknown)} not in the suite ({', '.join(names)})", file=sys.stderr)
        return 2
    if GUIDE in args.checkpoint and (problem := not_guided(args.runs)):
        print(f"error: --checkpoint {GUIDE}: {problem}", file=sys.stderr)
        return 2
    several = len(args.checkpoint) > 1
    entries = [("planner", "planner", "")] + [
        (f"{run} ({ckpt})" if several or ckpt == GUIDE else run, run, ckpt)
        for run in args.runs
        for ckpt in args.checkpoint
    ]
    players = [label for label, _, _ in entries]
    only = tuple(args.worlds)
    jobs = [(run, args.song, args.suite, ckpt, seed, only) for seed in args.seeds for _, run, ckpt in entries]
    labels = [label for _ in args.seeds for label, _, _ in entries]
    rows = []
    for job, label, result in zip(jobs, labels, play_all(jobs, args.jobs), strict=True):
        rows += [{"player": label, "checkpoint": job[3] or None, "seed": job[4], **r} for r in result]
        print(f"seed {job[4]}: {label} done", file=sys.stderr)
    if save_song_rows(args.out, "robustness", rows, suite=args.suite, seeds=args.seeds) is None:
        return 2
    print(table(rows, players))
    return 0


if __name__ == "__main__":
    sys.exit(main())
