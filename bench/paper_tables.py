"""The paper's ablation tables beside this project's grids: each grid's F1 per variant and song (mean ± std
over seeds, from its report's ``variants.csv``) next to the paper's numbers for the same variant.

    robot-drummer report bench/results/experiments/reward-ablation    # (each grid: its report first)
    python bench/paper_tables.py bench/results/experiments/{reward,observation,decomposition}-ablation

prints a markdown table per grid and writes paper_tables.json/.csv into --out. The paper's numbers are its
Table II (reward and observation ablations) and its supplementary table of temporal decomposition, six songs,
five seeds each (``../shared/paper/robot_drummer.tex``). Two more tables where a grid's report has them:
the wall clock to each target F1 with and without decomposition (``time_to_f1.csv``; the paper: 8–9 h without,
2–3 h with, "similar F1") into paper_time_to_f1.json/.csv, and specialists against the multi-song policy
(``multi_song.csv``; the paper's result is a figure without numbers: the multi-song policy "performed
substantially worse on each song") into paper_multi_song.json/.csv. And what training did, from every finished
job's progress.csv (``--last`` iterations): the training episodes' precision and recall (the share of its strikes
that were right, the share of targets it struck) and the best full-song validation, per variant and song, mean
over seeds, into paper_training.json/.csv. And what the grids cost (each report's ``jobs.csv``: jobs trained in
each grid, their summed train wall clock, the range of those that ran alone) into paper_cost.json/.csv.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import sys
from pathlib import Path

from common import machine_meta, save_song_rows, write_results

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


# The paper's wall clock to convergence (its Sec. V-B and supplementary text), hours.
PAPER_HOURS = {"whole-song": (8.0, 9.0), "segments": (2.0, 3.0)}
PAPER_RATIO = (
    PAPER_HOURS["segments"][0] / PAPER_HOURS["whole-song"][1],
    PAPER_HOURS["segments"][1] / PAPER_HOURS["whole-song"][0],
)


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _num(x: str) -> float | None:
    return float(x) if x not in ("", None) else None


def time_rows(exp_dir: Path) -> list[dict]:
    """Per song and target F1: seconds to reach it with segments and with whole-song episodes (jobs that ran
    alone and reached it), and their ratio beside the paper's 2–3 h / 8–9 h."""
    path = exp_dir / "report" / "time_to_f1.csv"
    if not path.is_file():
        return []
    cells = {(c["song"], c["variant"]): c for c in _csv(path)}
    targets = sorted(
        {k[len("s_to_") : -len("_mean")] for c in cells.values() for k in c if k.startswith("s_to_")}, key=float
    )
    rows = []
    for song in dict.fromkeys(s for s, _ in cells):
        seg, whole = cells.get((song, "segments")), cells.get((song, "whole-song"))
        if seg is None or whole is None:
            continue
        for t in targets:
            a, b = _num(seg[f"s_to_{t}_mean"]), _num(whole[f"s_to_{t}_mean"])
            rows.append(
                {
                    "grid": exp_dir.name,
                    "song": Path(song).stem,
                    "target_f1": float(t),
                    "segments_s": a,
                    "segments_reached": f"{seg[f'reached_{t}']}/{seg['jobs_alone']}",
                    "whole_song_s": b,
                    "whole_song_reached": f"{whole[f'reached_{t}']}/{whole['jobs_alone']}",
                    "ratio": a / b if a is not None and b else None,
                    "paper_ratio_min": PAPER_RATIO[0],
                    "paper_ratio_max": PAPER_RATIO[1],
                }
            )
    return rows


def multi_rows(exp_dir: Path) -> list[dict]:
    """Per song: the specialist's F1 and each multi-song policy's, and the drop (multi − specialist)."""
    path = exp_dir / "report" / "multi_song.csv"
    if not path.is_file():
        return []
    cells = _csv(path)
    rows = []
    for song in dict.fromkeys(c["song"] for c in cells):
        here = [c for c in cells if c["song"] == song]
        spec = next((c for c in here if c["multi_song"] == "False"), None)
        for c in here:
            if c["multi_song"] != "True":
                continue
            a, b = _num(spec["f1_mean"]) if spec else None, _num(c["f1_mean"])
            rows.append(
                {
                    "grid": exp_dir.name,
                    "song": Path(song).stem,
                    "specialist_f1": a,
                    "specialist_std": _num(spec["f1_std"]) if spec else None,
                    "specialist_seeds": int(spec["seeds"] or 0) if spec else 0,
                    "policy": c["policy"],
                    "multi_song_f1": b,
                    "multi_song_std": _num(c["f1_std"]),
                    "multi_song_seeds": int(c["seeds"] or 0),
                    "drop": b - a if a is not None and b is not None else None,
                }
            )
    return rows


def training_rows(exp_dir: Path, last: int = 100) -> list[dict]:
    """Per variant and song, over its finished jobs (mean over seeds): the training episodes' precision, recall
    and F1 averaged over the last ``last`` iterations, the best full-song validation F1 and the last one. A job
    that trains on several songs (the multi-song policy) is one row, "N songs together", its last F1 the mean
    over its songs."""
    jobs: dict[tuple[str, str], list[dict]] = {}
    for job_file in sorted((exp_dir / "jobs").glob("*/job.json")):
        job = json.loads(job_file.read_text())
        progress = job_file.parent / "progress.csv"
        songs = job.get("songs", [])
        if job.get("status") != "done" or not progress.is_file() or not songs:
            continue
        history = _csv(progress)
        rows = history[-last:]
        evals = [v for r in history if (v := _num(r.get("eval_f1", ""))) is not None]
        one = {k: statistics.fmean(float(r[f"train_{k}"]) for r in rows) for k in ("precision", "recall", "f1")}
        one |= {"best_validation": max(evals) if evals else None, "last": statistics.fmean(job["f1"].values())}
        song = Path(songs[0]).stem if len(songs) == 1 else f"{len(songs)} songs together"
        jobs.setdefault((job["variant"], song), []).append(one)
    out = []
    for (variant, song), runs in jobs.items():
        row = {"grid": exp_dir.name, "variant": variant, "song": song, "seeds": len(runs), "last_iterations": last}
        for k in ("precision", "recall", "f1", "best_validation", "last"):
            vals = [r[k] for r in runs if r[k] is not None]
            row[f"{k}_mean"] = statistics.fmean(vals) if vals else None
        out.append(row)
    return out


def cost_rows(grids: list[Path]) -> list[dict]:
    """What the grids cost, from each report's ``jobs.csv``: per grid and in all, the jobs trained there (an
    adopted job, ``reused_from``, was trained in another grid and counts there), their summed train wall clock,
    and the range of the jobs that ran alone."""
    per = {}
    for g in grids:
        path = g / "report" / "jobs.csv"
        if path.is_file():
            per[g.name] = [r for r in _csv(path) if r["status"] == "done"]
    if not per:
        return []

    def row(grid: str, jobs: list[dict]) -> dict:
        trained = [r for r in jobs if not r["reused_from"]]
        alone = [float(r["train_wall_s"]) for r in trained if r["alone"] == "True"]
        return {
            "grid": grid,
            "jobs": len(jobs),
            "trained": len(trained),
            "reused": len(jobs) - len(trained),
            "train_h": sum(float(r["train_wall_s"]) for r in trained) / 3600,
            "alone": len(alone),
            "alone_min_s": min(alone, default=None),
            "alone_max_s": max(alone, default=None),
            "alone_mean_s": statistics.mean(alone) if alone else None,
        }

    rows = [row(g, jobs) for g, jobs in per.items()]
    return rows + [row("all", [r for jobs in per.values() for r in jobs])] if len(rows) > 1 else rows


def cost_markdown(rows: list[dict]) -> str:
    lines = [
        "Jobs trained in each grid (the others adopted from another grid), their summed train wall clock, and"
        " the jobs that ran alone.",
        "",
        "| grid | jobs | trained here | reused | train wall clock (h) | alone | alone: min–max (s) | alone: mean (s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        span = f"{_f(r['alone_min_s'], 0)}–{_f(r['alone_max_s'], 0)}" if r["alone"] else "—"
        lines.append(
            f"| {r['grid']} | {r['jobs']} | {r['trained']} | {r['reused']} | {r['train_h']:.2f} | {r['alone']} |"
            f" {span} | {_f(r['alone_mean_s'], 0)} |"
        )
    return "\n".join(lines)


def training_markdown(rows: list[dict]) -> str:
    last = rows[0]["last_iterations"]
    lines = [
        f"Training episodes over the last {last} iterations (mean over seeds): precision (share of strikes that were"
        " correct), recall (share of targets struck), F1; the best full-song validation and the last iteration's F1.",
        "",
        "| variant | song | seeds | train precision | train recall | train F1 | best validation F1 | F1 (last) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        cells = [_f(r[f"{k}_mean"]) for k in ("precision", "recall", "f1", "best_validation", "last")]
        lines.append(f"| `{r['variant']}` | {r['song']} | {r['seeds']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _pm(mean: float | None, std: float | None, n: int) -> str:
    """``mean ± std (n)``, or — without a mean."""
    return "—" if mean is None else f"{mean:.2f} ± {std or 0:.2f} ({n})"


def _f(x: float | None, digits: int = 2) -> str:
    return "—" if x is None else f"{x:.{digits}f}"


def time_markdown(rows: list[dict]) -> str:
    lo, hi = PAPER_RATIO
    lines = [
        f"Ratio: with / without decomposition; the paper's 2–3 h against 8–9 h is {lo:.2f}–{hi:.2f}.",
        "",
        "| song | target F1 | w/ decomposition (s) | w/o decomposition (s) | ratio |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        seg = _f(r["segments_s"], 0) + f" ({r['segments_reached']})"
        whole = _f(r["whole_song_s"], 0) + f" ({r['whole_song_reached']})"
        lines.append(f"| {r['song']} | {r['target_f1']:g} | {seg} | {whole} | {_f(r['ratio'])} |")
    return "\n".join(lines)


def multi_markdown(rows: list[dict]) -> str:
    lines = [
        "| song | specialist | multi-song policy | its F1 | multi − specialist |",
        "| --- | ---: | --- | ---: | ---: |",
    ]
    for r in rows:
        spec = _pm(r["specialist_f1"], r["specialist_std"], r["specialist_seeds"])
        multi = _pm(r["multi_song_f1"], r["multi_song_std"], r["multi_song_seeds"])
        drop = "—" if r["drop"] is None else f"{r['drop']:+.2f}"
        lines.append(f"| {r['song']} | {spec} | `{r['policy']}` | {multi} | {drop} |")
    return "\n".join(lines)


def markdown(rows: list[dict]) -> str:
    songs = list(dict.fromkeys(k[3:-1] for r in rows for k in r if k.startswith("f1[")))
    head = "| variant | " + " | ".join(songs) + " | ours: mean | paper: range over 6 songs | paper: mean |"
    lines = [head, "| --- |" + " ---: |" * (len(songs) + 3)]
    for r in rows:
        cells = [_pm(r.get(f"f1[{s}]"), r.get(f"std[{s}]"), r.get(f"seeds[{s}]", 0)) for s in songs]
        mean = "—" if r["f1_mean_over_songs"] is None else f"{r['f1_mean_over_songs']:.2f}"
        rng = "—" if r["paper_min"] is None else f"{r['paper_min']:.2f}–{r['paper_max']:.2f}"
        pmean = "—" if r["paper_mean"] is None else f"{r['paper_mean']:.2f}"
        lines.append(f"| {r['label']} (`{r['variant']}`) | " + " | ".join([*cells, mean, rng, pmean]) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("grids", nargs="+", help="experiment directories, each with report/variants.csv")
    ap.add_argument("--out", default="bench/results/paper_tables")
    ap.add_argument("--last", type=int, default=100, help="iterations the training table averages (default 100)")
    args = ap.parse_args()
    if args.last < 1:
        print(f"error: --last must be >= 1, got {args.last}", file=sys.stderr)
        return 2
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
    extra = {
        "time_to_f1": ([r for g in grids for r in time_rows(g)], time_markdown),
        "multi_song": ([r for g in grids for r in multi_rows(g)], multi_markdown),
        "training": ([r for g in grids for r in training_rows(g, args.last)], training_markdown),
        "cost": (cost_rows(grids), cost_markdown),
    }
    meta = machine_meta("python bench/paper_tables.py " + " ".join(sys.argv[1:]))
    for name, (extra_rows, md) in extra.items():
        if extra_rows:
            write_results(Path(args.out), f"paper_{name}", meta, extra_rows)
            print(f"### {name.replace('_', ' ')}\n\n{md(extra_rows)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
