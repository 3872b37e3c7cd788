"""The planner under a residual policy's exploration noise: what PPO's rollouts play before it learns.

    python bench/guide_noise.py SONG.mid builtin:five-four --std 0 0.005 0.02 --edge-margin 0 1

A residual actor whose mean is still zero plays the planner's table plus its Gaussian exploration
noise (``std`` in policy units: the joint targets move by std × ``residual_scale`` × ``action_scale``
rad, i.i.d. per joint and control step). For each song, planner edge margin
(``PlannerParams.edge_margin``) and std, this plays the whole song (native backend, the planner's
``best`` timing, ``--rollouts`` noise seeds) and prints the paper-metric F1 and the missed targets
and wrong hits by cause (the classes of ``bench/planner_errors.py``). std 0 is the planner alone.
Writes guide_noise.json / .csv into ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from common import load_songs, save_song_rows
from planner_errors import classify


def noisy_rollouts(chain, task, std: float, rollouts: int):
    """Rollouts of the planner's table plus exploration noise of ``std`` (seeded: noise seed 0)."""
    import torch

    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.sim.robot import ACTUATED_JOINTS

    gen = torch.Generator().manual_seed(0)

    def noise(obs):
        return std * torch.randn(rollouts, len(ACTUATED_JOINTS), generator=gen)

    return rollout(chain, task, noise, num_rollouts=rollouts, backend="native")


def row(song, margin: int, std: float, rollouts: int) -> dict:
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.options.evaluate import baseline_task
    from robot_drummer.planner.params import PlannerParams

    planner = PlannerParams(timing="best", edge_margin=margin)
    task = dataclasses.replace(baseline_task(), guidance="residual", planner=planner)
    ro = noisy_rollouts(song.chain, task, std, rollouts)
    causes = [classify(song.chain.targets > 0, ro.executed(r), set()) for r in range(rollouts)]
    mean = {f"{kind}_{k}": round(float(np.mean([c[kind][k] for c in causes])), 2)
            for kind in ("missed", "wrong") for k in causes[0][kind]}  # fmt: skip
    f1 = score_rollouts(ro)["f1"]
    return {"song": song.name, "edge_margin": margin, "std": std, "f1": round(f1["mean"], 3),
            "f1_std": round(f1["std"], 3), "rollouts": rollouts, **mean}  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="+", help="MIDI files, folders or builtin:NAME")
    ap.add_argument("--std", type=float, nargs="+", default=[0.0, 0.02], help="exploration std (policy units)")
    ap.add_argument("--edge-margin", type=int, nargs="+", default=[0, 1], help="PlannerParams.edge_margin values")
    ap.add_argument("--rollouts", type=int, default=4, help="noise seeds per std (one rollout each)")
    ap.add_argument("--out", default="bench/results/guide_noise")
    args = ap.parse_args()
    if args.rollouts < 1 or min(args.std) < 0 or min(args.edge_margin) < 0:
        print("error: --rollouts must be >= 1, --std and --edge-margin >= 0", file=sys.stderr)
        return 2
    rows = []
    for song in load_songs(args.songs):
        for margin in args.edge_margin:
            for std in args.std:
                rows.append(row(song, margin, std, 1 if std == 0 else args.rollouts))
                print(rows[-1], flush=True)
    if save_song_rows(args.out, "guide_noise", rows) is None:
        return 2
    print("\n| song | edge margin | " + " | ".join(f"std {s:g}" for s in args.std) + " |")
    print("|---|---:|" + "---:|" * len(args.std))
    for k in range(0, len(rows), len(args.std)):
        cells = rows[k : k + len(args.std)]
        scores = " | ".join(f"{c['f1']:.3f}" for c in cells)
        print(f"| {cells[0]['song']} | {cells[0]['edge_margin']} | {scores} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
