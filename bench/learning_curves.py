"""Time-to-F1 of trained runs, from their own logs: full-song validation F1 against train's wall clock.

Reads each run directory's ``progress.csv`` (the ``eval_f1`` of the validations ``train --eval-every`` ran,
the first before PPO; ``wall_s``: train's clock, env build and planner set-up included) and reports, per run,
the wall-clock seconds and iterations at which the validation F1 first reached each threshold, and the last
iteration's F1.

    python bench/learning_curves.py runs/a runs/b --thresholds 0.5 0.8 0.9 0.95

writes learning_curves.json/.csv (rows: one per run) and .png (the curves) into --out and prints a markdown table.
``--column`` adds panels of other validation columns to the figure, e.g. a ``train --randomize`` run's
``"eval_f1[all together]"`` and ``eval_score`` (the thresholds read ``eval_f1``, the nominal world).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from common import save_song_rows


def validations(run: Path, column: str = "eval_f1") -> list[tuple[int, float, float]]:
    """(iterations trained, wall_s, value of ``column``) of each validation in the run's progress.csv, in order."""
    with open(run / "progress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        if r.get(column):
            out.append((int(r["iteration"]) + 1, float(r["wall_s"]), float(r[column])))
    return out


def summary(run: Path, thresholds: list[float]) -> dict:
    """Per threshold: the first validation at or above it (seconds, iterations; None: never)."""
    curve = validations(run)
    row: dict = {"run": str(run), "validations": len(curve)}
    for t in thresholds:
        first = next(((it, s) for it, s, f1 in curve if f1 >= t), None)
        row[f"s_to_{t:g}"] = None if first is None else first[1]
        row[f"it_to_{t:g}"] = None if first is None else first[0]
    if curve:
        row |= {"iterations": curve[-1][0], "wall_s": curve[-1][1], "f1_last": curve[-1][2]}
        row["f1_max"] = max(f1 for _, _, f1 in curve)
    return row


def plot(runs: list[Path], path: Path, columns: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(columns), figsize=(7 * len(columns), 4), squeeze=False)
    for ax, column in zip(axes[0], columns, strict=True):
        for run in runs:
            curve = validations(run, column)
            ax.plot([s / 60 for _, s, _ in curve], [f1 for *_, f1 in curve], marker=".", label=run.name)
        label = "full-song F1 (validation)" if column == "eval_f1" else column
        ax.set(xlabel="train wall clock (min)", ylabel=label)
        if column.startswith("eval_f1"):  # an F1; eval_score is nominal F1 − 1 below its floor: autoscaled
            ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="run directories (each with a progress.csv)")
    ap.add_argument("--thresholds", type=float, nargs="+", default=[0.5, 0.8, 0.9, 0.95])
    ap.add_argument("--out", default="bench/results/learning_curves")
    ap.add_argument("--column", nargs="+", default=[], help="more progress.csv columns to plot, a panel each")
    args = ap.parse_args()
    runs = [Path(r) for r in args.runs]
    missing = [str(r) for r in runs if not (r / "progress.csv").is_file()]
    if missing:
        print(f"error: no progress.csv in {', '.join(missing)}", file=sys.stderr)
        return 2
    for r in runs:
        with open(r / "progress.csv", newline="") as fh:
            header = next(csv.reader(fh), [])
        unknown = [c for c in args.column if c not in header]
        if unknown:
            print(f"error: {r / 'progress.csv'} has no column {', '.join(unknown)}", file=sys.stderr)
            return 2
    rows = [summary(r, args.thresholds) for r in runs]
    if save_song_rows(args.out, "learning_curves", rows) is None:
        return 2
    plot(runs, Path(args.out) / "learning_curves.png", ["eval_f1", *args.column])
    cols = [f"s_to_{t:g}" for t in args.thresholds]
    print("| run | " + " | ".join(f"s to F1 ≥ {t:g}" for t in args.thresholds) + " | iterations | wall s | last F1 |")
    print("| --- |" + " ---: |" * (len(cols) + 3))
    for r in rows:
        cells = ["—" if r[c] is None else f"{r[c]:.0f}" for c in cols]
        tail = [str(r.get("iterations", "—")), f"{r.get('wall_s', 0):.0f}", f"{r.get('f1_last', 0):.3f}"]
        print(f"| {Path(r['run']).name} | " + " | ".join(cells + tail) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
