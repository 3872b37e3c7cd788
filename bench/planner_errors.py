"""Where the planner drummer loses its F1: each missed target and each wrong hit, by cause.

    python bench/planner_errors.py                        # the built-ins + ../shared/midi/*.mid when present
    python bench/planner_errors.py song.mid builtin:full-song --out bench/results/planner_errors

One planner rollout per song (native backend, ``--planner-timing`` best, as
``evaluate --policy planner``), scored with the paper's per-step metric
against the unmodified chain. Every missed target (a (step, drum) cell of the
chain that no stick struck) is one of:

* ``left_out`` — the stick assignment did not play it (skipped: no stick in
  time; dropped: a third drum in one step);
* ``early_late`` — the drum was struck one or two steps off, where no target
  asked for it (a timing error);
* ``not_struck`` — nothing on that drum near it (the stroke missed the head,
  stayed under the force threshold, or was cut short).

Every wrong hit is ``timing`` (the off-step twin of an ``early_late`` miss) or
``extra`` (a contact no target explains: a stick brushing a cymbal on its way,
a bounce, a re-strike). Printed as a table; JSON with the per-drum counts
into ``--out``.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from common import save_song_rows
from real_songs import SHARED_MIDI

BUILTINS = [
    "builtin:rock-beat",
    "builtin:fill-groove",
    "builtin:funk-16ths",
    "builtin:five-four",
    "builtin:hihat-140",
    "builtin:tom-fills",
    "builtin:crash-accents",
    "builtin:humanized",
    "builtin:full-song",
]
NEAR = (-2, -1, 1, 2)  # steps within which a strike on the same drum is a timing error


def classify(targets: np.ndarray, executed: np.ndarray, left_out: set[tuple[int, int]]) -> dict:
    """Missed targets and wrong hits by cause (see the module doc). ``targets``/``executed``: ``[T, 6]`` bool."""
    from robot_drummer.music.kit import DRUMS

    n = len(targets)

    def near(s: int, d: int, a: np.ndarray, b: np.ndarray) -> bool:  # a[s+o, d] and not b[s+o, d] for some o
        return any(0 <= s + o < n and a[s + o, d] and not b[s + o, d] for o in NEAR)

    missed = {"left_out": 0, "early_late": 0, "not_struck": 0}
    wrong = {"timing": 0, "extra": 0}
    by_drum = {d: {"missed": 0, "wrong": 0} for d in DRUMS}
    for s, d in zip(*np.nonzero(targets & ~executed), strict=True):
        why = (
            "left_out"
            if (int(s), int(d)) in left_out
            else "early_late"
            if near(s, d, executed, targets)
            else "not_struck"
        )
        missed[why] += 1
        by_drum[DRUMS[d]]["missed"] += 1
    for s, d in zip(*np.nonzero(executed & ~targets), strict=True):
        wrong["timing" if near(s, d, targets, executed) else "extra"] += 1
        by_drum[DRUMS[d]]["wrong"] += 1
    return {"missed": missed, "wrong": wrong, "per_drum": {d: v for d, v in by_drum.items() if any(v.values())}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="*", help="MIDI files or builtin:NAME (default: the built-ins + ../shared/midi)")
    ap.add_argument("--out", default="bench/results/planner_errors")
    args = ap.parse_args()
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.music.kit import DRUM_INDEX
    from robot_drummer.music.song import load_song
    from robot_drummer.options.evaluate import baseline_task

    songs = args.songs or BUILTINS + (sorted(str(p) for p in SHARED_MIDI.glob("*.mid")) if SHARED_MIDI.is_dir() else [])
    rows = []
    for spec in songs:
        try:
            song = load_song(spec)
        except (OSError, ValueError) as exc:
            print(f"{spec}: skipped ({exc})", file=sys.stderr)
            continue
        ro = rollout(song.chain, baseline_task(), "planner", num_rollouts=1, backend="native")
        s = score_rollouts(ro)
        left = {(c["step"], DRUM_INDEX[c["drum"]]) for c in (ro.planner or {}).get("left_out", [])}
        c = classify(song.chain.targets > 0, ro.executed(0), left)
        rows.append(
            {
                "song": song.name,
                "targets": int((song.chain.targets > 0).sum()),
                "f1": round(s["f1"]["mean"], 3),
                "onset_f1": round(s["onset_f1"]["mean"], 3),
                **{f"missed_{k}": v for k, v in c["missed"].items()},
                **{f"wrong_{k}": v for k, v in c["wrong"].items()},
                "per_drum": c["per_drum"],
            }
        )
        print(rows[-1], flush=True)
    if save_song_rows(args.out, "planner_errors", rows) is None:
        return 2
    cols = [k for k in rows[0] if k != "per_drum"]
    print("\n| " + " | ".join(cols) + " | most missed / wrong |")
    print("|" + "---|" * (len(cols) + 1))
    for r in rows:
        worst = sorted(r["per_drum"].items(), key=lambda kv: -(kv[1]["missed"] + kv[1]["wrong"]))[:2]
        top = ", ".join(f"{d} {v['missed']}/{v['wrong']}" for d, v in worst)
        print("| " + " | ".join(str(r[c]) for c in cols) + f" | {top} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
