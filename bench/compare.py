"""Before/after table of two benchmark runs: per song F1 and velocity scores, the means, the largest drop.

    python bench/compare.py BEFORE_DIR AFTER_DIR [--policy planner] [--max-drop 0.02]

Each folder holds what ``bench/real_songs.py --out`` and/or ``bench/gmd.py --out`` wrote (``real_songs.json``,
``gmd.json``); rows are matched by song and policy. Prints one markdown table per results file found in both,
with the mean of each column, and exits 1 when a mean F1 is lower after, a song lost more than ``--max-drop``
of its F1, or a velocity mean (Pearson r, velocity-aware onset F1) is lower: the tolerance rule by which a
change to the planner's tables is judged on the whole benchmark, not song by song.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

FILES = {"real_songs.json": "song", "gmd.json": "file"}
COLUMNS = ("f1", "onset_f1", "velocity_pearson", "velocity_onset_f1")
HIGHER_IS_BETTER_MEANS = ("f1", "velocity_pearson", "velocity_onset_f1")


def rows_of(path: Path, key: str, policy: str) -> dict[str, dict]:
    data = json.loads(path.read_text())
    return {r[key]: r for r in data["rows"] if r.get("policy") == policy}


def mean(xs: list[float]) -> float:
    return sum(xs) / len(xs) if xs else float("nan")


def compare(before: dict[str, dict], after: dict[str, dict], name: str, max_drop: float) -> list[str]:
    """Print the table; return the rule's violations."""
    songs = [s for s in before if s in after]
    print(f"\n**{name}** ({len(songs)} songs)\n")
    print("| song | " + " | ".join(f"{c} before | {c} after" for c in COLUMNS) + " |")
    print("| --- |" + " ---: |" * (2 * len(COLUMNS)))
    problems = []
    for s in songs:
        cells = []
        for c in COLUMNS:
            cells += [f"{before[s].get(c, float('nan')):.3f}", f"{after[s].get(c, float('nan')):.3f}"]
        print(f"| {s} | " + " | ".join(cells) + " |")
        drop = before[s]["f1"] - after[s]["f1"]
        if drop > max_drop + 1e-9:
            problems.append(f"{name}: {s} lost {drop:.3f} of F1 (more than {max_drop})")
    means = {}
    for c in COLUMNS:
        means[c] = (mean([before[s][c] for s in songs if c in before[s]]),
                    mean([after[s][c] for s in songs if c in after[s]]))  # fmt: skip
    print("| **mean** | " + " | ".join(f"**{b:.3f}** | **{a:.3f}**" for b, a in means.values()) + " |")
    for c in HIGHER_IS_BETTER_MEANS:
        b, a = means[c]
        if a < b - 1e-9:
            problems.append(f"{name}: mean {c} {b:.4f} → {a:.4f}")
    worst = max(songs, key=lambda s: before[s]["f1"] - after[s]["f1"]) if songs else None
    if worst is not None:
        print(f"\nLargest F1 drop: {worst}, {before[worst]['f1']:.3f} → {after[worst]['f1']:.3f}.")
    return problems


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--policy", default="planner")
    ap.add_argument("--max-drop", type=float, default=0.02, help="F1 a song may lose (default 0.02)")
    args = ap.parse_args()
    problems, found = [], 0
    for fname, key in FILES.items():
        b, a = Path(args.before) / fname, Path(args.after) / fname
        if b.is_file() and a.is_file():
            found += 1
            problems += compare(rows_of(b, key, args.policy), rows_of(a, key, args.policy), fname, args.max_drop)
    if not found:
        print(f"error: no results file ({', '.join(FILES)}) in both {args.before} and {args.after}", file=sys.stderr)
        return 2
    print()
    for p in problems:
        print(f"rule broken: {p}")
    print("the tolerance rule holds" if not problems else f"{len(problems)} violation(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
