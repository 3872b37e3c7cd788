"""How well the planner's table plays inside the training env: the guide residual RL starts from.

    python bench/guide_in_env.py                      # ../shared/midi soul groove + Slakh 1 (or builtin:full-song)
    python bench/guide_in_env.py SONG.mid builtin:tom-fills --num-envs 64 --steps 300

For each song and each planner table (``open-loop``, ``closed-loop``) it builds
the training env (`robot_drummer.runs.make_env`: music state initialization,
temporal decomposition, as `train` does), with and without planner state
initialization (`train --planner-state-init`), resets it and plays the
planner's table for ``--steps`` control steps in every env. It prints the
paper-metric F1 of those hits against the chain's targets at each env's song
step — what a residual policy whose correction is still zero scores while it
trains (the evaluation rollouts instead play the song from its start). Writes
guide_in_env.json / .csv into --out.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from common import save_song_rows

os.environ.setdefault("MJLAB_WARP_QUIET", "1")

SHARED_MIDI = Path(__file__).resolve().parents[2] / "shared" / "midi"
DEFAULT_SONGS = ["gmd_soul-groove10_102_beat_4-4.mid", "slakh_Track00001_all_src.mid"]


def default_songs() -> list[str]:
    found = [str(SHARED_MIDI / f) for f in DEFAULT_SONGS if (SHARED_MIDI / f).is_file()]
    return found or ["builtin:full-song"]


def guide_f1(chain, task, steps: int, seed: int) -> float:
    """Paper-metric F1 of the planner's table played from the training env's own episode starts."""
    import numpy as np
    import torch

    from robot_drummer.mdp.episode import song_layout
    from robot_drummer.mdp.layout import plan_layout
    from robot_drummer.metrics import prf_from_counts
    from robot_drummer.runs import make_env
    from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND

    plan = plan_layout(song_layout(chain, task), task.planner_cfg(), states=task.planner_state_init)
    env = make_env(chain, task, "cpu", seed=seed, plan=plan).unwrapped
    want = chain.targets > 0
    tp = fp = fn = 0
    try:
        env.reset()
        song = env.command_manager.get_term(SONG_COMMAND)
        with torch.inference_mode():
            for _ in range(steps):
                t = song.step.numpy().copy()
                env.step(torch.tensor(plan.action_at(t), dtype=torch.float32))
                hits = env.scene["drum_hits"].data.hits.any(dim=1).numpy()  # [B, 6]
                inside = (t >= 0) & (t < len(want))
                w = want[np.clip(t, 0, len(want) - 1)] & inside[:, None]
                h = hits & inside[:, None]
                tp += int((h & w).sum())
                fp += int((h & ~w).sum())
                fn += int((~h & w).sum())
    finally:
        env.close()
    return prf_from_counts(tp, fp, fn).f1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="*", help="MIDI files or builtin:NAME (default: soul groove + Slakh 1)")
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--steps", type=int, default=300, help="control steps played in every env")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="bench/results/guide_in_env")
    args = ap.parse_args()
    if args.num_envs < 1 or args.steps < 1:
        print("error: --num-envs and --steps must be >= 1", file=sys.stderr)
        return 2

    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import load_song
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.params import PlannerParams

    rows = []
    for spec in args.songs or default_songs():
        try:
            song = load_song(spec)
        except MidiError as exc:
            print(f"skipped: {exc}", file=sys.stderr)
            continue
        for timing in ("open-loop", "closed-loop"):
            for psi in (False, True):
                task = TaskOptions(num_envs=args.num_envs, planner=PlannerParams(timing=timing), planner_state_init=psi)
                t0 = time.time()
                f1 = guide_f1(song.chain, task, args.steps, args.seed)
                rows.append(
                    {
                        "song": song.name,
                        "table": timing,
                        "state_init": psi,
                        "f1": round(f1, 3),
                        "num_envs": args.num_envs,
                        "steps": args.steps,
                        "wall_s": round(time.time() - t0, 1),
                    }
                )
                print(rows[-1], flush=True)
    if save_song_rows(args.out, "guide_in_env", rows) is None:
        return 2
    print("\n| song | table | state init | F1 |\n|---|---|---|---:|")
    for r in rows:
        print(f"| {r['song']} | {r['table']} | {r['state_init']} | {r['f1']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
