"""Groove MIDI Dataset benchmark: the planner, the generalist and the random baseline per file and bucket.

    python bench/gmd.py --split validation --out bench/results/gmd            # ../shared/gmd
    python bench/gmd.py --gmd ~/groove --split test --policies generalist planner
    python bench/gmd.py --split validation --generalist runs/generalist-… --policies generalist
    python bench/gmd.py --songs builtin:full-song ../shared/midi --out bench/results/gmd_songs   # any songs

For every beat of the split within ``--min-seconds``…``--max-seconds`` (default 5–40 s, the
files the generalist trains on in the train split) each policy plays the whole file once in
the native play env, as ``robot-drummer evaluate --policy … --rollouts 1`` does (``--songs``: these
MIDI files, folders or builtin:NAME songs instead, their style and tempo bucket "-"): paper-metric
P/R/F1, onset F1 (±50 ms), dynamics (velocity MAE, Pearson and Spearman correlation of matched
onsets, velocity-aware onset F1; ``planner-blind``: the planner without dynamics; ``--planner-set``:
a variant of the planner's PlannerParams; ``planner-full``: the planner on the full kit, scored over it,
with F1 per limb and the articulation accuracy) and the wall-clock from the MIDI file to the score — the planner's
set-up included (``--cold``: with an empty planner cache, as a user's first play), the
generalist's none. Writes gmd.json/.csv (one row per file and policy), gmd_buckets.csv (mean
F1 per style and tempo bucket), gmd.png (F1 per file, one bar per policy) and the paper's Q1 —
gmd_features.csv, Spearman ρ of each song feature (#drums, entropy, nPVI, BPM, polyphony: ``analyze``'s
numbers) against each policy's F1 over the files, and gmd_features.png, F1 against each feature — into
``--out``, and prints the tables. The random baseline is seeded (``--seed``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from common import machine_meta, write_results
from robot_drummer.music.gmd import GmdError, bpm_bucket, read_info, select
from robot_drummer.scene_cfg import GRIPS

os.environ.setdefault("MJLAB_WARP_QUIET", "1")
SHARED_GMD = Path(__file__).resolve().parents[2] / "shared" / "gmd"
# planner-blind: the planner without dynamics (PlannerParams.dynamics off), one intensity for all;
# planner-full: the planner on the full kit (--kit full: kick and hi-hat pedal by the feet).
POLICIES = ("planner", "planner-blind", "planner-full", "generalist", "random")
FULL_KIT = ("sticks_f1", "right_foot_f1", "left_foot_f1", "articulation")
VELOCITY = ("velocity_mae", "velocity_pearson", "velocity_spearman", "velocity_onset_f1")


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--gmd", default=str(SHARED_GMD), help=f"the dataset folder with info.csv (default {SHARED_GMD})")
    p.add_argument("--split", default="validation", choices=("train", "validation", "test"))
    p.add_argument("--min-seconds", type=float, default=5.0)
    p.add_argument("--max-seconds", type=float, default=40.0)
    p.add_argument("--max-files", type=int, help="at most this many files (a seeded shuffle picks them)")
    p.add_argument("--policies", nargs="+", choices=POLICIES, default=[p for p in POLICIES if p != "planner-full"])
    p.add_argument("--generalist", metavar="RUN_DIR", help="a generalist run to score (default: the shipped one)")
    p.add_argument("--cold", action="store_true", help="the planner's set-up from an empty cache (a temp dir)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--songs", nargs="+", metavar="SONG", help="score these songs instead of the dataset's")
    p.add_argument("--planner-set", nargs="+", default=[], metavar="FIELD=VALUE",
                   help="PlannerParams fields of the planner policies (e.g. ghost_velocity=0; assign.rushed=4:"
                        " an AssignCosts field of every assignment; presses=0.02,0.06: a tuple)")  # fmt: skip
    p.add_argument("--grip", choices=GRIPS, default="rigid",
                   help="how the planner policies hold the sticks (StickCfg.grip)")  # fmt: skip
    p.add_argument("--out", default="bench/results/gmd")
    args = p.parse_args(argv)
    if args.max_seconds <= args.min_seconds:
        p.error("--max-seconds must be more than --min-seconds")
    return args


def planner_overrides(pairs: list[str]) -> dict | None:
    """``{field: value}`` of ``--planner-set FIELD=VALUE`` pairs, each value typed as the field's default;
    ``assign.FIELD`` sets an ``AssignCosts`` field in every assignment the planner tries (None: an error
    was printed)."""
    from robot_drummer.planner.params import PlannerParams

    defaults, out, assign = PlannerParams(), {}, {}
    for pair in pairs:
        key, _, text = pair.partition("=")
        target, name = (defaults.assignments[0], key[7:]) if key.startswith("assign.") else (defaults, key)
        default = getattr(target, name, None)
        kind = type(default[0]) if isinstance(default, tuple) and default else type(default)
        if not hasattr(target, name) or not text or kind not in (bool, int, float, str):
            print(
                f"error: --planner-set wants FIELD=VALUE of a PlannerParams (or assign.FIELD of an AssignCosts)"
                f" number or flag, got {pair!r}",
                file=sys.stderr,
            )
            return None
        try:
            if isinstance(default, tuple):  # a tuple field: comma-separated values
                value = tuple(kind(x) for x in text.split(","))
            else:
                value = text.lower() in ("1", "true", "yes") if kind is bool else kind(text)
        except ValueError:
            print(f"error: --planner-set {key}: {text!r} is not a {kind.__name__}", file=sys.stderr)
            return None
        (assign if target is not defaults else out)[name] = value
    if assign:
        out["assignments"] = tuple(dataclasses.replace(a, **assign) for a in defaults.assignments)
    return out


def policy_of(name: str, run_dir: Path | None, overrides: dict | None = None, grip: str = "rigid"):
    """(task, policy argument of rollout) of one policy name (``overrides``: PlannerParams fields; ``grip``: the
    planner's StickCfg.grip)."""
    from robot_drummer.evaluate.rollout import RunPolicy
    from robot_drummer.options.evaluate import baseline_task
    from robot_drummer.runs import load_run, resolve_checkpoint

    if name in ("planner", "planner-blind", "planner-full"):
        task = baseline_task(kit="full" if name == "planner-full" else "paper", grip=grip)
        fields = (overrides or {}) | ({"dynamics": False} if name == "planner-blind" else {})
        return task.replace(planner=dataclasses.replace(task.planner, **fields)), "planner"
    if name != "generalist":
        return baseline_task(), name
    assert run_dir is not None
    cfg, _ = load_run(run_dir)
    return cfg.task, RunPolicy(run_dir, resolve_checkpoint(run_dir, None))


def score_file(
    path: Path | str, name: str, run_dir: Path | None, seed: int, overrides: dict | None = None, grip: str = "rigid"
) -> dict:
    """One policy's full play of one file, timed from reading the MIDI to the score."""
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.music.song import load_song

    t0 = time.perf_counter()
    task, policy = policy_of(name, run_dir, overrides, grip)
    song = load_song(path, fps=task.fps, kit=task.drum_kit)
    ro = rollout(song.chain, task, policy, 1, seed=seed, backend="native", feet=song.feet)
    sc = score_rollouts(ro)
    return {
        "f1": round(sc["f1"]["mean"], 4),
        "precision": round(sc["precision"]["mean"], 4),
        "recall": round(sc["recall"]["mean"], 4),
        "onset_f1": round(sc["onset_f1"]["mean"], 4),
        **{k: round(sc[k]["mean"], 4) for k in VELOCITY},
        "timing_mean_ms": round(1000 * sc["timing"]["mean_s"], 1),  # matched onsets, against the MIDI
        **full_kit_columns(sc),
        # The planner's loud strikes too soon after their stick's last for the top lift (docs/dynamics.md).
        "rushed": ro.planner["rushed"] if ro.planner else float("nan"),
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def full_kit_columns(sc: dict) -> dict:
    """The full kit's F1 per limb and articulation accuracy (NaN on the paper's kit, or with no hi-hat)."""
    limbs = sc.get("per_limb")
    if limbs is None:
        return dict.fromkeys(FULL_KIT, float("nan"))
    return {
        "sticks_f1": round(limbs["sticks"]["f1"]["mean"], 4),
        "right_foot_f1": round(limbs["right foot"]["f1"]["mean"], 4),
        "left_foot_f1": round(limbs["left foot"]["f1"]["mean"], 4),
        "articulation": round(sc["articulation_accuracy"]["mean"], 4),
    }


def dynamics_text(row: dict) -> str:
    """The velocity columns of a row, for the printed tables."""
    return (f"timing {row['timing_mean_ms']:+5.1f} ms  velocity MAE {row['velocity_mae']:5.1f}"
            f"  r {row['velocity_pearson']:6.3f}  rho {row['velocity_spearman']:6.3f}"
            f"  velocity onset F1 {row['velocity_onset_f1']:.3f}"
            + ("" if math.isnan(row.get("rushed", math.nan)) else f"  rushed {row['rushed']:g}"))  # fmt: skip


def limbs_text(row: dict) -> str:
    """The full kit's columns of a row (nothing on the paper's kit)."""
    if row["sticks_f1"] != row["sticks_f1"]:  # NaN
        return ""
    return (f"  sticks {row['sticks_f1']:.3f}  right foot {row['right_foot_f1']:.3f}"
            f"  left foot {row['left_foot_f1']:.3f}  articulation {row['articulation']:.3f}")  # fmt: skip


def mean_of(rows: list[dict], key: str) -> float:
    """The mean of a column over rows, NaNs left out (NaN when every row's is)."""
    import numpy as np

    v = np.array([r[key] for r in rows], dtype=float)
    return round(float(v[~np.isnan(v)].mean()), 4) if (~np.isnan(v)).any() else float("nan")


def buckets(rows: list[dict]) -> list[dict]:
    """Mean F1 of each policy per style and per tempo bucket (and over every file)."""
    import numpy as np

    out = []
    for kind, key in (("all", lambda r: "all"), ("style", lambda r: r["style"]), ("tempo", lambda r: r["bucket"])):
        for value in sorted({key(r) for r in rows}):
            for pol in dict.fromkeys(r["policy"] for r in rows):
                sel = [r for r in rows if key(r) == value and r["policy"] == pol]
                if sel:
                    out.append({"group": kind, "value": value, "policy": pol, "files": len(sel),
                                "f1": round(float(np.mean([r["f1"] for r in sel])), 4),
                                "onset_f1": round(float(np.mean([r["onset_f1"] for r in sel])), 4),
                                **{k: mean_of(sel, k) for k in (*VELOCITY, *FULL_KIT, "rushed")},
                                "timing_mean_ms": round(float(np.nanmean([r["timing_mean_ms"] for r in sel])), 1),
                                "wall_s": round(float(np.mean([r["wall_s"] for r in sel])), 1)})  # fmt: skip
    return out


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    files = list(dict.fromkeys(r["file"] for r in rows))
    pols = list(dict.fromkeys(r["policy"] for r in rows))
    fig, ax = plt.subplots(figsize=(max(6, 0.5 * len(files) * len(pols)), 4))
    width = 0.8 / len(pols)
    for k, pol in enumerate(pols):
        f1 = {r["file"]: r["f1"] for r in rows if r["policy"] == pol}
        ax.bar(np.arange(len(files)) + k * width, [f1.get(f, 0) for f in files], width, label=pol)
    ax.set_xticks(np.arange(len(files)) + 0.4 - width / 2, files, rotation=70, ha="right", fontsize=7)
    ax.set_ylabel("F1 (paper metric)")
    ax.set_ylim(0, 1.05)
    ax.legend()
    fig.tight_layout()
    from robot_drummer.atomic import save_figure

    save_figure(fig, path)


def feature_rho(rows: list[dict], feats: dict[str, dict]) -> list[dict]:
    """Spearman ρ of each song feature against each policy's per-file F1 (the grids' report's function)."""
    from robot_drummer.experiments.report import spearman

    out = []
    for pol in dict.fromkeys(r["policy"] for r in rows):
        f1 = {r["file"]: r["f1"] for r in rows if r["policy"] == pol}
        out += [{"policy": pol, **r} for r in spearman(feats, f1)]
    return out


def plot_features(rows: list[dict], feats: dict[str, dict], rho: list[dict], path: Path) -> None:
    """F1 against each feature, one colour per policy, ρ in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robot_drummer.atomic import save_figure
    from robot_drummer.experiments.report import FEATURES

    fig, axes = plt.subplots(1, len(FEATURES), figsize=(3.2 * len(FEATURES), 3.2), sharey=True)
    for ax, (key, title) in zip(axes, FEATURES, strict=True):
        for pol in dict.fromkeys(r["policy"] for r in rows):
            sel = [r for r in rows if r["policy"] == pol]
            r_ = next(x["rho"] for x in rho if x["policy"] == pol and x["key"] == key)
            ax.scatter([feats[r["file"]][key] for r in sel], [r["f1"] for r in sel], s=14, label=f"{pol} ρ {r_:+.2f}")
        ax.set_xlabel(title)
        ax.legend(fontsize=6)
    axes[0].set_ylabel("F1 (paper metric)")
    axes[0].set_ylim(-0.05, 1.05)
    fig.tight_layout()
    save_figure(fig, path)


def song_rows(specs: list[str]) -> list[dict]:
    """Rows of ``--songs`` (expanded as the CLI expands song arguments), no style or tempo."""
    from robot_drummer.music.arguments import expand_song_arguments, song_label

    found, problems = expand_song_arguments(specs)
    for problem in problems:
        print(f"skipped: {problem}", file=sys.stderr)
    return [{"file": song_label(s), "spec": s, "style": "-", "bpm": 0, "bucket": "-"} for s in found]


def file_rows(args: argparse.Namespace) -> list[dict] | None:
    """One row stub per file to score (None: an error was printed)."""
    if args.songs:
        return song_rows(args.songs)
    try:
        files = select(read_info(args.gmd), args.split, "beat", args.min_seconds, args.max_seconds,
                       args.max_files, args.seed)  # fmt: skip
    except GmdError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return None
    return [{"file": f.name, "spec": str(f.path), "style": f.style, "bpm": f.bpm, "bucket": bpm_bucket(f.bpm),
             "duration_s": round(f.duration_s, 1)} for f in files]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    files = file_rows(args)
    if files is None:
        return 2
    if not files:
        print("error: no song to score (--songs, or the split's beats in the duration range)", file=sys.stderr)
        return 2
    overrides = planner_overrides(args.planner_set)
    if overrides is None:
        return 2
    run_dir = None
    if "generalist" in args.policies:
        from robot_drummer.generalist import shipped_run

        run_dir = Path(args.generalist) if args.generalist else shipped_run()
    if args.cold:
        os.environ["ROBOT_DRUMMER_CACHE"] = tempfile.mkdtemp(prefix="gmd-cold-")
    rows = []
    for f in files:
        for pol in args.policies:
            row = {k: v for k, v in f.items() if k != "spec"} | {"policy": pol}
            row |= score_file(f["spec"], pol, run_dir, args.seed, overrides, args.grip)
            rows.append(row)
            line = f"{f['file']:<42} {pol:<13} F1 {row['f1']:.3f}  onset F1 {row['onset_f1']:.3f}"
            print(f"{line}  {dynamics_text(row)}{limbs_text(row)}  {row['wall_s']:6.1f} s", flush=True)
    meta = machine_meta("python bench/gmd.py " + " ".join(sys.argv[1:] if argv is None else argv),
                        generalist=str(run_dir) if run_dir else None)  # fmt: skip
    out = Path(args.out)
    write_results(out, "gmd", meta, rows)
    table = buckets(rows)
    write_results(out, "gmd_buckets", meta, table)
    plot(rows, out / "gmd.png")
    from robot_drummer.music.song import load_song

    feats = {f["file"]: load_song(f["spec"]).report() for f in files}
    rho = feature_rho(rows, feats)
    write_results(out, "gmd_features", meta, rho)
    plot_features(rows, feats, rho, out / "gmd_features.png")
    print()
    for r in table:
        print(f"{r['group']:<6} {r['value']:<14} {r['policy']:<13} {r['files']:3d} files  F1 {r['f1']:.3f}"
              f"  onset F1 {r['onset_f1']:.3f}  {dynamics_text(r)}{limbs_text(r)}"
              f"  {r['wall_s']:6.1f} s/file")  # fmt: skip
    print(f"\nSpearman ρ of song features vs F1 over {len(files)} files:")
    for pol in dict.fromkeys(r["policy"] for r in rho):
        print(f"  {pol:<13} " + "  ".join(f"{r['feature']} {r['rho']:+.2f} (p {r['p']:.2f})" for r in rho
                                          if r["policy"] == pol))  # fmt: skip
    print(f"results: {out}/gmd.json, gmd.csv, gmd_buckets.csv, gmd.png, gmd_features.csv, gmd_features.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
