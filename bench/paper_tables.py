"""The paper's ablation tables beside this project's grids: each grid's F1 per variant and song (mean ± std
over seeds, from its report's ``variants.csv``) next to the paper's numbers for the same variant.

    robot-drummer report bench/results/experiments/reward-ablation    # (each grid: its report first)
    python bench/paper_tables.py bench/results/experiments/{reward,observation,decomposition}-ablation

prints a markdown table per grid and writes paper_tables.json/.csv into --out. The paper's numbers are its
Table II (reward and observation ablations) and its supplementary table of temporal decomposition, six songs,
five seeds each (``../shared/paper/robot_drummer.tex``); its multi-song result is a figure, without numbers.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

from common import save_song_rows

PAPER_SONGS = ("Rebel Rebel", "Lithium", "Fire", "In The End", "Livin' on a Prayer", "Roxanne")
# Mean F1 over 5 seeds per song in PAPER_SONGS order, by grid and variant (the spec's variant names).
PAPER_F1: dict[str, dict[str, tuple[float, ...]]] = {
    "reward-ablation": {
        "correct-only": (0.64, 0.70, 0.37, 0.60, 0.35, 0.52),
        "correct-wrong": (0.96, 0.86, 0.91, 0.70, 0.62, 0.69),
        "full": (0.99, 0.95, 0.94, 0.90, 0.89, 0.88),
    },
    "observation-ablation": {
        "none": (0.07, 0.07, 0.03, 0.06, 0.01, 0.01),
        "phase": (0.12, 0.09, 0.05, 0.10, 0.01, 0.02),
        "goals": (0.99, 0.95, 0.94, 0.90, 0.89, 0.88),
    },
    "decomposition-ablation": {
        "whole-song": (0.98, 0.96, 0.93, 0.92, 0.86, 0.89),
        "segments": (0.99, 0.95, 0.94, 0.90, 0.89, 0.88),
    },
}


def grid_rows(exp_dir: Path) -> list[dict]:
    """One row per variant: our F1 per song (mean, std, seeds), their mean, and the paper's for the variant."""
    path = exp_dir / "report" / "variants.csv"
    with open(path, newline="") as fh:
        cells = list(csv.DictReader(fh))
    paper = PAPER_F1.get(exp_dir.name, {})
    rows: dict[str, dict] = {}
    for c in cells:
        row = rows.setdefault(c["variant"], {"grid": exp_dir.name, "variant": c["variant"], "label": c["label"]})
        song = Path(c["song"]).stem
        row[f"f1[{song}]"] = float(c["f1_mean"]) if c["f1_mean"] else None
        row[f"std[{song}]"] = float(c["f1_std"]) if c["f1_std"] else None
        row[f"seeds[{song}]"] = int(c["seeds"] or 0)
    for row in rows.values():
        ours = [v for k, v in row.items() if k.startswith("f1[") and v is not None]
        row["f1_mean_over_songs"] = statistics.fmean(ours) if ours else None
        theirs = paper.get(row["variant"])
        row["paper_min"], row["paper_max"] = (min(theirs), max(theirs)) if theirs else (None, None)
        row["paper_mean"] = statistics.fmean(theirs) if theirs else None
    return list(rows.values())


def markdown(rows: list[dict]) -> str:
    songs = list(dict.fromkeys(k[3:-1] for r in rows for k in r if k.startswith("f1[")))
    head = "| variant | " + " | ".join(songs) + " | ours: mean | paper: range over 6 songs | paper: mean |"
    lines = [head, "| --- |" + " ---: |" * (len(songs) + 3)]
    for r in rows:
        cells = [
            "—"
            if r.get(f"f1[{s}]") is None
            else f"{r[f'f1[{s}]']:.2f} ± {r[f'std[{s}]'] or 0:.2f} ({r[f'seeds[{s}]']})"
            for s in songs
        ]
        mean = "—" if r["f1_mean_over_songs"] is None else f"{r['f1_mean_over_songs']:.2f}"
        rng = "—" if r["paper_min"] is None else f"{r['paper_min']:.2f}–{r['paper_max']:.2f}"
        pmean = "—" if r["paper_mean"] is None else f"{r['paper_mean']:.2f}"
        lines.append(f"| {r['label']} (`{r['variant']}`) | " + " | ".join([*cells, mean, rng, pmean]) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("grids", nargs="+", help="experiment directories, each with report/variants.csv")
    ap.add_argument("--out", default="bench/results/paper_tables")
    args = ap.parse_args()
    grids = [Path(g) for g in args.grids]
    missing = [str(g) for g in grids if not (g / "report" / "variants.csv").is_file()]
    if missing:
        hint = "run robot-drummer report first"
        print(f"error: no report/variants.csv in {', '.join(missing)} ({hint})", file=sys.stderr)
        return 2
    tables = {g.name: t for g in grids if (t := grid_rows(g))}
    rows = [r for t in tables.values() for r in t]
    if save_song_rows(args.out, "paper_tables", rows) is None:
        return 2
    print(f"Paper: mean F1 over 5 seeds on each of {', '.join(PAPER_SONGS)}.\n")
    for name, t in tables.items():
        print(f"### {name}\n\n{markdown(t)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
