"""Real-song benchmark of the planner drummer: per song, what the planner plays without training.

    python bench/real_songs.py                        # the harder built-ins + ../shared/midi/*.mid when present
    python bench/real_songs.py song1.mid songs/ --backend mjlab --out bench/results/real_songs
    python bench/real_songs.py SONG.mid --train 10     # + planner-guided RL, 10 wall-clock minutes per mode
    python bench/real_songs.py SONG.mid --train 10 --guidance warm-start --planner-timing best

For each MIDI file (or builtin:NAME, or every *.mid below a folder) it prints
#drums, BPM, polyphony, the two-stick ceiling F1, the planner's reach bound
(the best F1 its stroke times allow two sticks), P/R/F1 (paper metric),
onset F1 (±50 ms), dynamics (velocity MAE, Pearson and Spearman correlation of
matched strikes' velocities, velocity-aware onset F1), mean/std timing error of matched hits (ms, against the MIDI
onsets, not the quantized contact steps) and its floor (``timing_floor_ms``:
the mean error of strikes each in its target's step as near the onset as the
step allows — onsets quantized up to the next step cannot be struck earlier),
which timing and stick assignment the planner chose, how many strikes its
stick assignment skipped (no stick in time for them), and the wall time
(planner set-up and rollout), and writes real_songs.json, .csv and a bar plot
real_songs.png into --out. Scores are against the unmodified contact chain of
`robot-drummer analyze`.

With ``--train MIN`` each song is then trained with each ``--guidance`` mode
(default residual and warm-start) as ``robot-drummer train --max-minutes MIN`` would, by the
experiments' job launcher (:mod:`robot_drummer.experiments.jobs`; a run directory that exists is
resumed; the budget counts train's own wall clock: env build, planner set-up and
behaviour cloning included, not evaluation) and the trained policy is scored
the same way — the run's best full-song actor (``train --eval-every``, counted in
the budget; ``best_after``: how many iterations behind it) and, as
``f1_latest``, its last iteration's; those rows say which mode and how long
training ran. Training timings mean something only on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import sys
import time
from pathlib import Path

from common import load_songs, save_song_rows, train_job

# Light modules (no simulator): the choices and defaults below are the dataclasses'.
from robot_drummer.options.evaluate import BACKENDS, default_backend
from robot_drummer.options.fields import settings
from robot_drummer.options.task import GUIDANCES, GUIDE_PLANNER_TIMING, TaskOptions
from robot_drummer.runs import RunConfig

os.environ.setdefault("MJLAB_WARP_QUIET", "1")

HARD_BUILTINS = [
    "builtin:hihat-140",
    "builtin:tom-fills",
    "builtin:crash-accents",
    "builtin:humanized",
    "builtin:full-song",
]
SHARED_MIDI = Path(__file__).resolve().parents[2] / "shared" / "midi"


RUN_SETTINGS = {s.path: s for s in settings(RunConfig)}
TIMING, EVAL_EVERY = RUN_SETTINGS["task.planner.timing"], RUN_SETTINGS["eval_every"]


def default_songs() -> list[str]:
    return HARD_BUILTINS + (sorted(str(p) for p in SHARED_MIDI.glob("*.mid")) if SHARED_MIDI.is_dir() else [])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "songs", nargs="*", help="MIDI files, folders or builtin:NAME (default: hard built-ins + ../shared/midi)"
    )
    ap.add_argument("--backend", choices=BACKENDS, default=default_backend("cpu"))
    ap.add_argument("--out", default="bench/results/real_songs")
    ap.add_argument("--edge-margin", type=int, help="the planner's PlannerParams.edge_margin (default: its own)")
    ap.add_argument("--no-planner-dynamics", dest="dynamics", action="store_false", help="the velocity-blind planner")
    ap.add_argument("--train", type=float, metavar="MIN", help="also train each guided mode for MIN wall-clock minutes")
    ap.add_argument("--guidance", nargs="+", choices=GUIDANCES, default=["residual", "warm-start"])
    ap.add_argument("--num-envs", type=int, default=TaskOptions().num_envs, help="training envs (with --train)")
    ap.add_argument(
        "--planner-timing",
        choices=TIMING.choices,
        default=TIMING.default,
        help=f"train --guide-timing: {TIMING.help} (default {TIMING.default})",
    )
    ap.add_argument("--planner-state-init", action="store_true", help="train --planner-state-init (with --train)")
    ap.add_argument("--init-std", type=float, help="train --init-std (with --train)")
    ap.add_argument("--critic-warmup", type=int, help="train --critic-warmup (with --train)")
    ap.add_argument(
        "--eval-every",
        type=int,
        default=EVAL_EVERY.default,
        help=f"train --eval-every (with --train; default {EVAL_EVERY.default}): the run keeps its best full-song actor,"
        " which is scored; f1_latest is its last iteration's",
    )
    args = ap.parse_args()
    if args.train is not None and not args.train > 0:
        print("error: --train MIN must be > 0", file=sys.stderr)
        return 2
    if args.edge_margin is not None and args.edge_margin < 0:
        print("error: --edge-margin must be >= 0", file=sys.stderr)
        return 2

    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.options.evaluate import baseline_task

    task = baseline_task()
    if args.edge_margin is not None:
        task = dataclasses.replace(task, planner=dataclasses.replace(task.planner, edge_margin=args.edge_margin))
    task = dataclasses.replace(task, planner=dataclasses.replace(task.planner, dynamics=args.dynamics))
    rows = []
    for song in load_songs(args.songs or default_songs()):
        t0 = time.time()
        ro = rollout(song.chain, task, "planner", num_rollouts=1, backend=args.backend)
        plan = ro.planner
        assert plan is not None  # the planner baseline always says what it chose
        s = score_rollouts(ro)
        f = song.features
        base = {
            "song": song.name,
            "drums": f.drums,
            "bpm": round(song.track.bpm, 1),
            "polyphony": round(f.polyphony, 2),
            "duration_s": round(song.chain.num_steps / song.chain.fps, 1),
        }
        wall = round(time.time() - t0, 1)
        rows.append(
            {
                **base,
                "policy": "planner",
                **_scores(s),
                "iterations": 0,
                "timing": plan["timing"],
                "assignment": plan["assignment"],
                "waist_damping": plan["waist_damping"],
                "skipped": plan["skipped"],
                "reach_f1": round(plan["reach_f1"], 3),
                "state_init": False,
                "wall_s": wall,
            }
        )
        print(rows[-1], flush=True)
        for mode in args.guidance if args.train else ():
            trained = _train_and_score(song.source, song.name, mode, args)
            rows.append(
                {
                    **base,
                    "policy": mode,
                    **trained,
                    "timing": args.planner_timing,
                    "state_init": args.planner_state_init,
                }
            )
            print(rows[-1], flush=True)
    meta = save_song_rows(args.out, "real_songs", rows, backend=args.backend)
    if meta is None:
        return 2
    out = Path(args.out)
    _plot(rows, meta, out / "real_songs.png")
    cols = ("song", "policy", "drums", "bpm", "polyphony", "ceiling_f1", "reach_f1", "precision", "recall", "f1")
    cols += ("onset_f1", "timing_mean_ms", "timing_std_ms", "timing_floor_ms", "timing", "assignment", "skipped")
    cols += ("velocity_mae", "velocity_pearson", "velocity_onset_f1")
    cols += ("iterations", "best_after", "f1_latest", "wall_s")
    print("\n| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(str(r.get(c, "")) for c in cols) + " |")
    return 0


SCORE_KEYS = (
    "ceiling_f1",
    "precision",
    "recall",
    "f1",
    "onset_f1",
    "timing_mean_ms",
    "timing_std_ms",
    "timing_floor_ms",
    "velocity_mae",
    "velocity_pearson",
    "velocity_spearman",
    "velocity_onset_f1",
)


def _scores(s: dict) -> dict:
    return {
        "ceiling_f1": round(s["two_stick_ceiling_f1"], 3),
        "precision": round(s["precision"]["mean"], 3),
        "recall": round(s["recall"]["mean"], 3),
        "f1": round(s["f1"]["mean"], 3),
        "onset_f1": round(s["onset_f1"]["mean"], 3),
        "timing_mean_ms": round(1000 * s["timing"]["mean_s"], 1),
        "timing_std_ms": round(1000 * s["timing"]["std_s"], 1),
        "timing_floor_ms": round(1000 * s["timing_floor_s"], 1),
        # Dynamics (functional.velocity): matched strikes' velocity error and correlation.
        "velocity_mae": round(s["velocity_mae"]["mean"], 1),
        "velocity_pearson": round(s["velocity_pearson"]["mean"], 3),
        "velocity_spearman": round(s["velocity_spearman"]["mean"], 3),
        "velocity_onset_f1": round(s["velocity_onset_f1"]["mean"], 3),
    }


def _train_and_score(spec: str, name: str, mode: str, args) -> dict:
    """Train one guided mode for the budget (the experiments' job launcher, as ``robot-drummer train``
    would), then score its policy."""
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import load_run_policy, rollout
    from robot_drummer.runs import read_best

    table = "" if args.planner_timing == GUIDE_PLANNER_TIMING else f"-{args.planner_timing}"
    table += "-psi" if args.planner_state_init else ""
    table += f"-std{args.init_std:g}" if args.init_std is not None else ""
    table += f"-cw{args.critic_warmup}" if args.critic_warmup else ""
    run_dir = Path(args.out) / "runs" / f"{name}-{mode}{table}"
    changes = {"task.guidance": mode, "task.planner.timing": args.planner_timing, "task.num_envs": args.num_envs}
    changes |= {"task.planner_state_init": True} if args.planner_state_init else {}
    changes |= {"ppo.init_std": args.init_std} if args.init_std is not None else {}
    changes |= {"ppo.critic_warmup": args.critic_warmup} if args.critic_warmup else {}
    changes["eval_every"] = args.eval_every
    # A re-run continues where the last one stopped, within a new budget.
    if not train_job(spec, run_dir, changes, args.train):
        return {k: float("nan") for k in SCORE_KEYS} | {"iterations": 0, "wall_s": float("nan")}
    with open(run_dir / "progress.csv") as fh:
        last = list(csv.DictReader(fh))[-1]
    cfg, chain, policy = load_run_policy(run_dir)  # model_best.pt when the run kept one
    s = score_rollouts(rollout(chain, cfg.task, policy, num_rollouts=1, backend=args.backend))
    best = read_best(run_dir)
    s_latest = s  # without a best checkpoint the default one is the latest
    if best:
        _, _, latest = load_run_policy(run_dir, checkpoint="latest")
        s_latest = score_rollouts(rollout(chain, cfg.task, latest, num_rollouts=1, backend=args.backend))
    return {
        **_scores(s),
        "iterations": int(last["iteration"]) + 1,
        "best_after": best["iterations_trained"] if best else None,
        "f1_latest": round(s_latest["f1"]["mean"], 3),
        "wall_s": float(last["wall_s"]),
    }


def _plot(rows: list[dict], meta: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(rows)), 3.8))
    ax.bar(x - 0.2, [r["f1"] for r in rows], 0.4, label="F1 (paper metric)")
    ax.bar(x + 0.2, [r["onset_f1"] for r in rows], 0.4, label="onset F1 (±50 ms)")
    ax.scatter(x, [r["ceiling_f1"] for r in rows], marker="_", s=400, color="k", label="two-stick ceiling", zorder=3)
    reach = [(i, r["reach_f1"]) for i, r in enumerate(rows) if r.get("reach_f1") is not None]
    if reach:
        ax.scatter(*zip(*reach, strict=True), marker="x", s=30, color="r", label="reach bound (planner)", zorder=4)
    labels = [r["song"][:18] + ("" if r["policy"] == "planner" else f" +{r['policy']}") for r in rows]
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    trained = any(r["policy"] != "planner" for r in rows)
    what = "planner drummer and guided RL" if trained else "planner drummer, no training"
    ax.set_title(f"{what} — {meta['machine']}, {meta['date']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
