"""Time-to-F1 of the three training modes: pure PPO, residual on the planner, warm-started PPO.

Each mode trains on the same song with the same seed and size, on each training backend of
``--backends`` (native plain MuJoCo, mjlab's MuJoCo Warp env); every
``--eval-every`` iterations a checkpoint is scored by the real evaluator
(full song, deterministic, paper metric and onset F1). Wall-clock time counts
from the start of training (env construction and behaviour cloning included).

    python bench/time_to_f1.py --song builtin:rock-beat --num-envs 128 --iterations 60 --eval-every 15
    python bench/time_to_f1.py --modes none --backends native mjlab   # pure PPO on both backends, same seed

writes time_to_f1.json (with the command, machine, date and commit), .csv and .png into --out
(default bench/results/time_to_f1) and prints a table.
"""

from __future__ import annotations

import argparse
import csv
import os
import time
from pathlib import Path

from common import machine_meta, write_results
from robot_drummer.options.evaluate import BACKENDS
from robot_drummer.options.presets import DEFAULT_PRESET, PRESETS
from robot_drummer.options.task import GUIDANCES, TaskOptions

os.environ.setdefault("MJLAB_WARP_QUIET", "1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--song", default="builtin:rock-beat")
    ap.add_argument("--num-envs", type=int, default=TaskOptions().num_envs)
    ap.add_argument("--iterations", type=int, default=60)
    ap.add_argument("--eval-every", type=int, default=15)
    ap.add_argument("--modes", nargs="+", choices=GUIDANCES, default=list(GUIDANCES))
    ap.add_argument("--preset", choices=tuple(PRESETS), default=DEFAULT_PRESET, help="a preset of options.presets")
    ap.add_argument("--backends", nargs="+", choices=BACKENDS, default=["native"], help="training backends")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", default="bench/results/time_to_f1")
    args = ap.parse_args()

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import load_run_policy, rollout
    from robot_drummer.music.song import load_song
    from robot_drummer.options.ppo import PPOOptions
    from robot_drummer.runs import new_run_config
    from robot_drummer.train import train

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    song = load_song(args.song)
    rows = []
    for mode, backend in ((m, b) for m in args.modes for b in args.backends):
        run = out / f"run-{mode}-{backend}"
        if run.exists():
            import shutil

            shutil.rmtree(run)
        cfg = new_run_config(
            args.song,
            TaskOptions(num_envs=args.num_envs, guidance=mode),
            PPOOptions(save_interval=args.eval_every),
            preset=args.preset,
            seed=args.seed,
            device=args.device,
            changes={"backend": backend},
            eval_every=0,  # train() is given no validation: this script scores the checkpoints itself
        )
        t0 = time.time()
        train(cfg, song.chain, run, args.iterations, progress=False)
        print(f"{mode} ({backend}): trained {args.iterations} iterations in {time.time() - t0:.0f} s", flush=True)
        progress = {int(r["iteration"]): r for r in csv.DictReader(open(run / "progress.csv"))}
        for it in sorted(progress):
            if it % args.eval_every and it != args.iterations - 1:
                continue
            ckpt = run / f"model_{it}.pt"
            if not ckpt.exists():
                continue
            run_cfg, chain, policy = load_run_policy(run, device=args.device, checkpoint=str(ckpt))
            s = score_rollouts(rollout(chain, run_cfg.task, policy, num_rollouts=1, device=args.device))
            row = {
                "mode": mode,
                "backend": backend,
                "iteration": it,
                "env_steps": int(progress[it]["env_steps"]),
                "wall_s": float(progress[it]["wall_s"]),
                "f1": round(s["f1"]["mean"], 4),
                "onset_f1": round(s["onset_f1"]["mean"], 4),
            }
            rows.append(row)
            print(row, flush=True)
    planner = score_rollouts(rollout(song.chain, TaskOptions(), "planner", num_rollouts=1))
    meta = machine_meta(
        "python bench/time_to_f1.py "
        + " ".join(
            f"--{k.replace('_', '-')} {' '.join(map(str, v)) if isinstance(v, list) else v}"
            for k, v in vars(args).items()
        ),
        planner_alone={"f1": planner["f1"]["mean"], "onset_f1": planner["onset_f1"]["mean"]},
    )
    write_results(out, "time_to_f1", meta, rows)
    _plot(rows, meta, out / "time_to_f1.png")
    print(f"\n{'mode':<11} {'backend':<7} {'it':>4} {'env-steps':>10} {'wall s':>7} {'F1':>6} {'onset F1':>9}")
    for r in rows:
        print(
            f"{r['mode']:<11} {r['backend']:<7} {r['iteration']:>4} {r['env_steps']:>10} {r['wall_s']:>7.0f}"
            f" {r['f1']:>6.3f} {r['onset_f1']:>9.3f}"
        )
    print(f"planner alone: F1 {meta['planner_alone']['f1']:.3f}, onset F1 {meta['planner_alone']['onset_f1']:.3f}")


def _plot(rows, meta, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for mode, backend in dict.fromkeys((r["mode"], r["backend"]) for r in rows):
        rs = [r for r in rows if (r["mode"], r["backend"]) == (mode, backend)]
        label = f"{mode} ({backend})"
        axes[0].plot([r["wall_s"] / 60 for r in rs], [r["f1"] for r in rs], marker="o", label=label)
        axes[1].plot([r["env_steps"] for r in rs], [r["f1"] for r in rs], marker="o", label=label)
    for ax in axes:
        ax.axhline(meta["planner_alone"]["f1"], color="grey", ls="--", lw=1, label="planner alone")
        ax.set_ylim(0, 1)
        ax.set_ylabel("F1 (paper metric)")
    axes[0].set_xlabel("wall-clock (min)")
    axes[1].set_xlabel("env-steps")
    axes[1].legend(fontsize=8)
    fig.suptitle(f"time to F1 — {meta['machine']}, {meta['date']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    main()
