"""Residual RL with the velocity reward: does learning improve the guide's dynamics?

    python bench/velocity_rl.py SONG.mid [SONG.mid …] --minutes 30            # the done-when study
    python bench/velocity_rl.py builtin:ghost-notes --minutes 2 --out /tmp/vrl  # a quick look

For each song it trains one residual run (as ``robot-drummer train --guidance residual
--observe-velocity --velocity-weight W --guide-timing closed-loop --max-minutes M`` would, by the
experiments' job launcher, :mod:`robot_drummer.experiments.jobs`: the guide is
the velocity-aware closed-loop planner, the policy sees the target velocities and is rewarded for
matching them), then scores, on one full-song rollout of the native backend:

* ``guide`` — the run's own planner table played alone (its TaskOptions, policy "planner"): what
  the residual corrects;
* ``rl-latest`` — the run's last iteration (``--checkpoint latest``; the trained result).

Columns: paper-metric F1, onset F1, velocity MAE, Pearson, velocity-aware onset F1, and the
iterations trained. Writes velocity_rl.json/.csv into --out (runs under --out/runs). Training timings
mean something only on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from common import save_song_rows, train_job

os.environ.setdefault("MJLAB_WARP_QUIET", "1")
KEYS = ("f1", "onset_f1", "velocity_mae", "velocity_pearson", "velocity_onset_f1")


def train(spec: str, run_dir: Path, args: argparse.Namespace) -> bool:
    """One residual run with the velocity reward (resumed within a new budget if it exists)."""
    changes = {"task.guidance": "residual", "task.observe_velocity": True, "task.planner.timing": "closed-loop"}
    changes |= {"task.rewards.velocity": args.velocity_weight, "task.num_envs": args.num_envs}
    return train_job(spec, run_dir, changes | {"eval_every": args.eval_every}, args.minutes)


def score(run_dir: Path) -> list[dict]:
    """The guide's and the last iteration's scores of one run."""
    import csv

    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import load_run_policy, rollout

    cfg, chain, latest = load_run_policy(run_dir, checkpoint="latest")
    with open(run_dir / "progress.csv") as fh:
        iterations = int(list(csv.DictReader(fh))[-1]["iteration"]) + 1
    rows = []
    # The guide alone: the run's planner (its PlannerParams) in an unguided env; then the run's actor.
    for name, task, policy, its in (
        ("guide", cfg.task.replace(guidance="none"), "planner", 0),
        ("rl-latest", cfg.task, latest, iterations),
    ):
        s = score_rollouts(rollout(chain, task, policy, num_rollouts=1, backend="native"))
        rows.append({"policy": name, **{k: round(s[k]["mean"], 4) for k in KEYS}, "iterations": its})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="+", metavar="SONG", help="MIDI files or builtin:NAME")
    ap.add_argument("--minutes", type=float, default=30.0, help="training budget per song (train --max-minutes)")
    ap.add_argument("--velocity-weight", type=float, default=-1.0, help="train --velocity-weight")
    ap.add_argument("--num-envs", type=int, default=128)
    ap.add_argument("--eval-every", type=int, default=25)
    ap.add_argument("--out", default="bench/results/velocity_rl")
    args = ap.parse_args()
    if args.minutes <= 0 or args.num_envs < 1 or args.eval_every < 1:
        print("error: --minutes, --num-envs and --eval-every must be positive", file=sys.stderr)
        return 2
    rows = []
    for spec in args.songs:
        run_dir = Path(args.out) / "runs" / Path(spec.replace(":", "-")).stem
        if not train(spec, run_dir, args):
            continue
        for row in score(run_dir):
            rows.append({"song": Path(spec).stem, **row})
            print(rows[-1], flush=True)
    meta = save_song_rows(args.out, "velocity_rl", rows, minutes=args.minutes, velocity_weight=args.velocity_weight)
    if meta is None:
        return 2
    print("\n| song | policy | " + " | ".join(KEYS) + " | iterations |")
    print("|---|---|" + "---|" * (len(KEYS) + 1))
    for r in rows:
        print(f"| {r['song']} | {r['policy']} | " + " | ".join(str(r[k]) for k in KEYS) + f" | {r['iterations']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
