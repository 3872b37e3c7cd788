"""Which closed-loop variants are worth repairing: every variant's F1 before and after its repair.

    python bench/planner_variants.py ../shared/gmd/drummer1/session1/… --json out.json

For each song, every distinct stick assignment × waist feedback of the default planner is played by
the closed loop and then repaired (as the exact set-up does),
and the script reports, for k = 1, 2, …, the F1 the planner keeps when only the best k closed loops
(by their unrepaired replay F1) are repaired, against repairing all: ``loss_k`` = that F1 minus the
best of all; and ``prune_f``: the same when only the two variants best over the song's first
fraction f play on (a cheaper set-up would stop the others there). ``planner.params.FAST_REPAIRED`` (the
variants ``PlannerParams.fast`` repairs) is the smallest k that loses nothing on the songs it was measured
on. Deterministic: the numbers do not depend on the machine or the worker count.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

from common import load_songs, write_json

os.environ.setdefault("MJLAB_WARP_QUIET", "1")
PREFIXES = (0.1, 0.2, 0.3)  # fractions of the song whose closed-loop F1 is reported per variant


def variant_scores(chain, cfg, workers: int | None) -> list[dict]:
    """Each variant's ``{assignment, waist_damping, closed_loop_f1, repaired_f1}`` (the planner's own jobs)."""
    from robot_drummer.planner import plan
    from robot_drummer.planner.poses import build_poses
    from robot_drummer.planner.scene import Scene, played_rows, table_f1
    from robot_drummer.planner.variants import planner_workers, run_jobs

    p, poses = cfg.params, build_poses(cfg)
    window = plan.default_window(chain, cfg)
    ctx = plan.SetupContext(cfg, poses, Scene(cfg), chain, window)
    assignments: list = []
    for k in range(max(1, len(p.assignments))):
        a = plan.assign(chain, cfg, poses, k)
        if all(a.strikes != b.strikes for _, b in assignments):
            assignments.append((k, a))
    variants = [(k, a, d) for k, a in assignments for d in (p.waist_damping or (0.0,))]
    n = planner_workers(workers)
    loops = run_jobs([plan.VariantJob(ctx, a, d) for _, a, d in variants], n, lambda k: None)
    repairs = run_jobs([plan.RepairJob(ctx, table, f1) for f1, table, *_ in loops], n, lambda k: None)
    rows = []
    for (k, _, d), (f1, _, _, played, _), (_, rep) in zip(variants, loops, repairs, strict=True):
        row = {
            "assignment": k,
            "waist_damping": d,
            "closed_loop_f1": round(f1, 4),
            "repaired_f1": round(rep.f1_after, 4),
        }
        for frac in PREFIXES:  # the closed loop's F1 over the first part of the song (a cheaper ranking)
            cut = window[0] + int(frac * (window[1] - window[0] + 1))
            rows_played = played_rows(played, chain.targets, window[0])
            row[f"prefix_{frac}"] = round(table_f1(rows_played[:cut], chain.targets[:cut]), 4)
        rows.append(row)
    return rows


def kept_f1(rows: list[dict], k: int) -> float:
    """The F1 the planner keeps repairing only the best k closed loops (ties: the first)."""
    ranked = sorted(range(len(rows)), key=lambda i: -rows[i]["closed_loop_f1"])[:k]
    return max(rows[i]["repaired_f1"] if i in ranked else rows[i]["closed_loop_f1"] for i in range(len(rows)))


def pruned_f1(rows: list[dict], frac: float, keep: int = 2) -> float:
    """The F1 kept when only the ``keep`` variants best over the song's first ``frac`` play on (all repaired)."""
    ranked = sorted(range(len(rows)), key=lambda i: -rows[i][f"prefix_{frac}"])[:keep]
    return max(rows[i]["repaired_f1"] for i in ranked)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="+", help="MIDI files, folders or builtin:NAME")
    ap.add_argument("--workers", type=int, help="set-up processes (default: the cores)")
    ap.add_argument("--json", metavar="PATH")
    args = ap.parse_args()

    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.params import PlannerParams

    os.environ["ROBOT_DRUMMER_CACHE"] = tempfile.mkdtemp(prefix="planner-variants-")
    cfg = TaskOptions(planner=PlannerParams()).planner_cfg()
    out = []
    for song in load_songs(args.songs):
        rows = variant_scores(song.chain, cfg, args.workers)
        best = max(r["repaired_f1"] for r in rows)
        loss = {f"loss_{k}": round(kept_f1(rows, k) - best, 4) for k in range(1, len(rows) + 1)}
        loss |= {f"prune_{frac}": round(pruned_f1(rows, frac) - best, 4) for frac in PREFIXES}
        out.append({"song": song.name, "best_f1": best, **loss, "variants": rows})
        print(json.dumps(out[-1]), flush=True)
    if not out:
        print("error: no song could be read", file=sys.stderr)
        return 2
    ks = sorted({k for r in out for k in r if k.startswith("loss_")}, key=lambda k: int(k.split("_")[1]))
    ks += [f"prune_{frac}" for frac in PREFIXES]
    names = {k: f"repair best {k.split('_')[1]}" if k.startswith("loss") else f"best 2 of first {k[6:]}" for k in ks}
    print("\n| song | best F1 | " + " | ".join(names[k] for k in ks) + " |")
    print("|---|---|" + "---|" * len(ks))
    for r in out:
        print(f"| {r['song']} | {r['best_f1']:.3f} | " + " | ".join(f"{r.get(k, 0):+.3f}" for k in ks) + " |")
    mean = {k: sum(r.get(k, 0) for r in out) / len(out) for k in ks}
    print("| mean | | " + " | ".join(f"{mean[k]:+.4f}" for k in ks) + " |")
    if args.json:
        write_json(args.json, "planner_variants", rows=out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
