"""Real-song benchmark of the planner drummer: per song, what the planner plays without training.

    python bench/real_songs.py                        # the harder built-ins + ../shared/midi/*.mid when present
    python bench/real_songs.py song1.mid songs/ --backend mjlab --out bench/results/real_songs

For each MIDI file (or builtin:NAME, or every *.mid below a folder) it prints
#drums, BPM, polyphony, the two-stick ceiling F1, P/R/F1 (paper metric),
onset F1 (±50 ms), mean/std timing error of matched hits (ms, against the MIDI
onsets, not the quantized contact steps), which timing the planner chose, and the wall time
(planner set-up and rollout), and writes real_songs.json, .csv and a bar plot
real_songs.png into --out. Scores are against the unmodified contact chain of
`robot-drummer analyze`.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from common import machine_meta, write_results

os.environ.setdefault("MJLAB_WARP_QUIET", "1")

HARD_BUILTINS = [
    "builtin:hihat-140",
    "builtin:tom-fills",
    "builtin:crash-accents",
    "builtin:humanized",
    "builtin:full-song",
]
SHARED_MIDI = Path(__file__).resolve().parents[2] / "shared" / "midi"


def default_songs() -> list[str]:
    return HARD_BUILTINS + (sorted(str(p) for p in SHARED_MIDI.glob("*.mid")) if SHARED_MIDI.is_dir() else [])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "songs", nargs="*", help="MIDI files, folders or builtin:NAME (default: hard built-ins + ../shared/midi)"
    )
    ap.add_argument("--backend", choices=("native", "mjlab"), default="native")
    ap.add_argument("--out", default="bench/results/real_songs")
    args = ap.parse_args()

    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import make_play_env, rollout
    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import find_midi_files, is_builtin, load_song
    from robot_drummer.planner.plan import Planner
    from robot_drummer.tasks.drumming.drumming_env_cfg import TaskOptions

    specs: list[str] = []
    for s in args.songs or default_songs():
        specs += [str(f) for f in find_midi_files(s)] if not is_builtin(s) and Path(s).is_dir() else [s]
    task = TaskOptions(planner_timing="best")
    rows = []
    for spec in specs:
        try:
            song = load_song(spec)
        except MidiError as exc:
            print(f"skipped: {exc}", file=sys.stderr)
            continue
        t0 = time.time()
        env = make_play_env(song.chain, task, 1, args.backend)
        plan = Planner(song.chain, task.planner_cfg(), start_step=env.start_step, end_step=env.end_step)

        def policy(obs, plan=plan, env=env):
            import torch

            return torch.tensor(plan.action_at(env.song_step), dtype=torch.float32)

        ro = rollout(song.chain, task, policy, num_rollouts=1, backend=args.backend, env=env)
        env.close()
        s = score_rollouts(ro)
        f = song.features
        rows.append(
            {
                "song": song.name,
                "drums": f.drums,
                "bpm": round(song.track.bpm, 1),
                "polyphony": round(f.polyphony, 2),
                "duration_s": round(song.chain.num_steps / song.chain.fps, 1),
                "ceiling_f1": round(s["two_stick_ceiling_f1"], 3),
                "precision": round(s["precision"]["mean"], 3),
                "recall": round(s["recall"]["mean"], 3),
                "f1": round(s["f1"]["mean"], 3),
                "onset_f1": round(s["onset_f1"]["mean"], 3),
                "timing_mean_ms": round(1000 * s["timing"]["mean_s"], 1),
                "timing_std_ms": round(1000 * s["timing"]["std_s"], 1),
                "timing": plan.mode,
                "wall_s": round(time.time() - t0, 1),
            }
        )
        print(rows[-1], flush=True)
    if not rows:
        print("error: no song could be read", file=sys.stderr)
        return 2
    out = Path(args.out)
    meta = machine_meta("python bench/real_songs.py " + " ".join(sys.argv[1:]), backend=args.backend)
    write_results(out, "real_songs", meta, rows)
    _plot(rows, meta, out / "real_songs.png")
    cols = ("song", "drums", "bpm", "polyphony", "ceiling_f1", "precision", "recall", "f1", "onset_f1")
    cols += ("timing_mean_ms", "timing_std_ms", "timing", "wall_s")
    print("\n| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(str(r[c]) for c in cols) + " |")
    return 0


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
    ax.set_xticks(x, [r["song"][:18] for r in rows], rotation=30, ha="right", fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    ax.set_title(f"planner drummer, no training — {meta['machine']}, {meta['date']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
