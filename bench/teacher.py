"""The generalist's two teachers playing under noise and in perturbed worlds: the table against the closed loop.

    python bench/teacher.py SONG.mid ... --std 0 0.05 0.1 --worlds nominal "all together" --rollouts 3

For each song, world of the robustness suite and action-noise std, each teacher (``GeneralistOptions.teacher``:
``table``, the planner's table at the song step; ``corrective``, its closed loop from the state the robot is in,
simulated in that world) plays the whole song in the native play env with Gaussian noise of that std added to what
it plays (``--rollouts`` seeds; a std of 0 plays one rollout), as the generalist's demonstrations do. The rows:
the paper-metric F1 (mean and std over the rollouts) and the wall-clock per rollout. The corrective teacher is
the planner's closed loop without its repair pass, so at std 0 in the nominal world it may trail the table.
Writes teacher.json / .csv into ``--out``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from common import load_songs, save_song_rows

os.environ.setdefault("MJLAB_WARP_QUIET", "1")


def row(song, kind: str, world_name: str, world, std: float, rollouts: int) -> dict:
    import torch

    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.generalist.demos import make_teacher
    from robot_drummer.generalist.learn import generalist_task
    from robot_drummer.metrics import timestep_prf
    from robot_drummer.runs import make_env

    task, n = generalist_task(), (1 if std == 0 else rollouts)
    env = make_env(song.chain, task, play=True, seed=0, backend="native", num_envs=n, perturbation=world)
    started = time.monotonic()
    try:
        teacher = make_teacher(kind, song.chain, task, env)
        gen = torch.Generator().manual_seed(0)

        def noisy(obs):
            label = teacher.labels(env)
            return label + std * torch.randn(label.shape, generator=gen)

        ro = rollout(song.chain, task, noisy, n, backend="native", env=env, seed=0)
    finally:
        env.close()
    f1 = [timestep_prf(song.chain.targets, ro.executed(r)).f1 for r in range(n)]
    return {"song": song.name, "teacher": kind, "world": world_name, "std": std, "rollouts": n,
            "f1": round(float(np.mean(f1)), 3), "f1_std": round(float(np.std(f1)), 3),
            "seconds_per_rollout": round((time.monotonic() - started) / n, 1)}  # fmt: skip


def main() -> int:
    from robot_drummer.options.perturb import suite

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="+", help="MIDI files, folders or builtin:NAME")
    ap.add_argument("--std", type=float, nargs="+", default=[0.0, 0.05], help="action-noise std (policy units)")
    ap.add_argument("--worlds", nargs="+", default=["nominal"], help="worlds of the robustness suite, by name")
    ap.add_argument("--teachers", nargs="+", default=["table", "corrective"], choices=("table", "corrective"))
    ap.add_argument("--rollouts", type=int, default=3, help="noise seeds per noisy row")
    ap.add_argument("--out", default="bench/results/teacher")
    args = ap.parse_args()
    if args.rollouts < 1 or min(args.std) < 0:
        print("error: --rollouts must be >= 1 and --std >= 0", file=sys.stderr)
        return 2
    worlds = dict(suite("robustness"))
    unknown = [w for w in args.worlds if w not in worlds]
    if unknown:
        print(f"error: no world {unknown[0]!r} in the robustness suite ({', '.join(worlds)})", file=sys.stderr)
        return 2
    if any(worlds[w].action_latency for w in args.worlds):
        print("error: the corrective teacher plays no world with latency", file=sys.stderr)
        return 2
    rows = []
    for song in load_songs(args.songs):
        for w in args.worlds:
            for std in args.std:
                for kind in args.teachers:
                    rows.append(row(song, kind, w, worlds[w], std, args.rollouts))
                    print(rows[-1], flush=True)
    if save_song_rows(args.out, "teacher", rows) is None:
        return 2
    print(f"\n| song | world | std | {' | '.join(args.teachers)} |")
    print("| --- | --- | ---: |" + " ---: |" * len(args.teachers))
    for song in dict.fromkeys(r["song"] for r in rows):
        for w in args.worlds:
            for std in args.std:
                f1 = {r["teacher"]: r["f1"] for r in rows if (r["song"], r["world"], r["std"]) == (song, w, std)}
                print(f"| {song} | {w} | {std:g} | " + " | ".join(f"{f1[k]:.3f}" for k in args.teachers) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
