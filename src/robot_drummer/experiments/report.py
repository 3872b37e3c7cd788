"""``robot-drummer report EXPERIMENT_DIR``: the paper's tables and figures from a grid's finished jobs.

Every number comes from the jobs' eval.json (F1 of full-song rollouts, the
paper's metric) and job.json (training wall clock), over the seeds of a cell:
mean ± std (population std, as ``evaluate``). Written to ``EXPERIMENT_DIR/report/``:

* ``report.md`` — all tables below, the job summary (failed and missing jobs
  named) and the figures;
* ``songs.csv`` — per-song features (the paper's Table I) and the reference
  variant's F1 (Q1);
* ``variants.csv`` — F1 of every variant on every song (the ablation tables, Q2);
* ``wall_clock.csv`` — F1 and training wall clock per variant and song (the
  decomposition table). Wall clock counts only jobs that ran alone on their
  machine (job.json ``alone``); the number of such jobs is beside it;
* ``multi_song.csv`` — with a multi-song variant: specialist (reference) vs
  multi-song F1 per song (Q3);
* ``spearman.csv`` — Spearman ρ (``scipy.stats.spearmanr``) of each song feature
  against the per-song F1, for every one-song-per-policy variant;
* ``spearman.png`` (|ρ| per feature), ``f1_vs_npvi.png``, ``f1_vs_drums.png``,
  ``f1_vs_entropy.png`` (scatter with a least-squares line) for the reference
  variant, and ``f1_by_variant.png``.
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from pathlib import Path

import numpy as np

from robot_drummer.atomic import save_figure, write_text
from robot_drummer.experiments.grid import load_experiment, song_features
from robot_drummer.experiments.jobs import EVAL_FILE, JOB_FILE, JOBS_DIR, progress_rows, read_json, seconds_to_f1
from robot_drummer.experiments.spec import Job
from robot_drummer.metrics import mean_std
from robot_drummer.music.arguments import song_label

REPORT_DIR = "report"
# (key in the song report, column title) of the features ρ is computed for.
FEATURES = (("drums", "#Drums"), ("entropy", "Entropy"), ("npvi", "nPVI"), ("bpm", "BPM"), ("polyphony", "Polyphony"))
SCATTER = (("npvi", "nPVI"), ("drums", "#Drums"), ("entropy", "Entropy"))


def _fmt(ms: dict | None, digits: int = 3) -> str:
    if ms is None or ms["mean"] is None or math.isnan(ms["mean"]):
        return "—"
    return f"{ms['mean']:.{digits}f} ± {ms['std']:.{digits}f}"


def collect(exp_dir: Path) -> tuple[dict, list[dict], list[dict]]:
    """(experiment.json, one row per finished job and song, one status row per job)."""
    exp = load_experiment(exp_dir)
    rows, status = [], []
    for jd in exp["jobs"]:
        job = Job.from_json(jd)
        d = Path(exp_dir) / JOBS_DIR / job.id
        rec = read_json(d / JOB_FILE) or {}
        ev = read_json(d / EVAL_FILE)
        state = rec.get("status", "missing") if ev is not None or rec else "missing"
        if state == "done" and ev is None:
            state = "missing"
        status.append({"id": job.id, "status": state, "error": rec.get("error", ""), "record": rec})
        if state != "done" or ev is None:
            continue
        curve = progress_rows(d / "progress.csv")
        to_target = {f"s_to_{t:g}": seconds_to_f1(curve, t) for t in exp.get("target_f1") or ()}
        for song, score in ev["songs"].items():
            rows.append(
                {
                    "job": job.id,
                    "song": song,
                    "variant": job.variant,
                    "seed": job.seed,
                    "f1": score["f1"]["mean"],
                    "precision": score["precision"]["mean"],
                    "recall": score["recall"]["mean"],
                    "onset_f1": score["onset_f1"]["mean"],
                    "train_wall_s": rec.get("train_wall_s"),
                    **to_target,
                    "alone": bool(rec.get("alone", False)),
                }
            )
    return exp, rows, status


def cell(rows: list[dict], song: str, variant: str, key: str = "f1", alone_only: bool = False) -> dict | None:
    """Mean ± std over seeds of ``key`` for one song and variant (None if no finished job)."""
    vals = [
        r[key]
        for r in rows
        if r["song"] == song and r["variant"] == variant and r[key] is not None and (r["alone"] or not alone_only)
    ]
    return mean_std(vals) | {"n": len(vals)} if vals else None


def spearman(features: dict[str, dict], f1: dict[str, float]) -> list[dict]:
    """ρ and p of each feature against F1 over the songs that have an F1 (NaN where a feature is constant)."""
    from scipy.stats import spearmanr

    songs = [s for s in f1 if s in features]
    out = []
    for key, title in FEATURES:
        x = [float(features[s][key]) for s in songs]
        y = [f1[s] for s in songs]
        rho = p = float("nan")
        if len(songs) >= 3:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # constant input: ρ undefined, reported as NaN
                res = spearmanr(x, y)
            rho, p = float(res.statistic), float(res.pvalue)
        out.append({"feature": title, "key": key, "rho": rho, "p": p, "n": len(songs)})
    return out


def write_report(exp_dir: Path) -> list[Path]:
    """Write every table and figure (module docstring); returns the files written."""
    exp_dir = Path(exp_dir)
    exp, rows, status = collect(exp_dir)
    out = exp_dir / REPORT_DIR
    out.mkdir(exist_ok=True)
    songs = list(exp["songs"])
    variants = exp["variants"]
    names = list(variants)
    specialist = [v for v in names if not variants[v]["multi_song"]]
    multi = [v for v in names if variants[v]["multi_song"]]
    ref = exp["reference"]
    feats = exp.get("features") or song_features(songs)  # older experiment directories: from the MIDI
    labels = {s: song_label(s) for s in songs}
    written: list[Path] = []
    md = [f"# {exp['title']}", ""]
    bv = exp["budget_values"]
    md += [
        f"Budget **{exp['budget']}** ({bv['num_envs']} envs × {bv['iterations']} iterations, seeds {bv['seeds']},"
        f" {bv['rollouts']} evaluation rollouts), device {exp['device']}. F1: the paper's metric on full-song"
        " rollouts, mean ± std over seeds.",
        "",
    ]
    counts = {k: sum(s["status"] == k for s in status) for k in ("done", "failed", "running", "missing")}
    md += [f"Jobs: {len(status)} — " + ", ".join(f"{v} {k}" for k, v in counts.items() if v), ""]
    for s in status:
        if s["status"] != "done":
            md.append(f"* `{s['id']}`: {s['status']}" + (f" — {s['error']}" if s["error"] else ""))
    if counts["done"] != len(status):
        md.append("")

    # Q1: per-song features and the reference variant's F1.
    header = ["Song", "#Drums", "Entropy", "nPVI", "BPM", "Polyphony (%)", "Hits", "Duration (s)", f"F1 ({ref})"]
    table = []
    for s in songs:
        f = feats[s]
        table.append(
            [
                labels[s],
                f["drums"],
                f"{f['entropy']:.2f}",
                f"{f['npvi']:.2f}",
                f"{f['bpm']:.1f}",
                f"{f['polyphony']:.2f}",
                f["hits"],
                f"{f['duration_s']:.1f}",
                _fmt(cell(rows, s, ref)),
            ]
        )
    md += ["## Songs: features and F1", "", *_md_table(header, table), ""]
    csv_rows = [
        {
            "song": s,
            **{k: feats[s][k] for k in ("drums", "entropy", "npvi", "bpm", "polyphony", "hits", "duration_s")},
            "variant": ref,
            **_ms_cols(cell(rows, s, ref), "f1"),
        }
        for s in songs
    ]
    written.append(_write_csv(out / "songs.csv", csv_rows))

    # Q2: every variant on every song.
    header = ["Variant", *[labels[s] for s in songs]]
    table = [[f"{variants[v]['label']} (`{v}`)", *[_fmt(cell(rows, s, v)) for s in songs]] for v in names]
    md += ["## F1 by variant", "", *_md_table(header, table), ""]
    csv_rows = [
        {
            "variant": v,
            "label": variants[v]["label"],
            "song": s,
            **_ms_cols(cell(rows, s, v), "f1"),
            **{
                f"{k}_mean": (c or {}).get("mean")
                for k, c in ((k, cell(rows, s, v, k)) for k in ("precision", "recall", "onset_f1"))
            },
        }
        for v in names
        for s in songs
    ]
    written.append(_write_csv(out / "variants.csv", csv_rows))

    # Decomposition-style table: F1 and wall clock of jobs that ran alone.
    header = ["Song", *[f"F1 {v}" for v in names], *[f"train wall clock (s) {v}" for v in names]]
    table, csv_rows = [], []
    for s in songs:
        walls = [cell(rows, s, v, "train_wall_s", alone_only=True) for v in names]
        n_all = [len([r for r in rows if r["song"] == s and r["variant"] == v]) for v in names]
        table.append(
            [
                labels[s],
                *[_fmt(cell(rows, s, v)) for v in names],
                *[f"{_fmt(w, 0)} ({w['n'] if w else 0}/{n} alone)" for w, n in zip(walls, n_all, strict=True)],
            ]
        )
        for v, w, n in zip(names, walls, n_all, strict=True):
            csv_rows.append(
                {
                    "song": s,
                    "variant": v,
                    **_ms_cols(cell(rows, s, v), "f1"),
                    **_ms_cols(w, "train_wall_s"),
                    "jobs_alone": w["n"] if w else 0,
                    "jobs": n,
                }
            )
    md += [
        "## F1 and training wall clock",
        "",
        "Wall clock: mean ± std over the jobs that ran alone on their machine (no other process used more than"
        " 10 % of its CPU capacity); `(k/n alone)` counts them.",
        "",
        *_md_table(header, table),
        "",
    ]
    written.append(_write_csv(out / "wall_clock.csv", csv_rows))
    if exp.get("target_f1") and bv.get("eval_every"):  # a budget that validates: the learning curve
        time_md, time_csv = _time_to_f1(rows, songs, labels, names, exp["target_f1"])
        md += time_md
        written.append(_write_csv(out / "time_to_f1.csv", time_csv))

    # Q3: specialists vs multi-song policies.
    if multi:
        header = ["Song", f"specialist ({ref})", *[f"multi-song ({v})" for v in multi]]
        table = [[labels[s], _fmt(cell(rows, s, ref)), *[_fmt(cell(rows, s, v)) for v in multi]] for s in songs]
        md += ["## Specialists vs multi-song policy", "", *_md_table(header, table), ""]
        csv_rows = [
            {"song": s, "policy": v, "multi_song": v in multi, **_ms_cols(cell(rows, s, v), "f1")}
            for s in songs
            for v in [ref, *multi]
        ]
        written.append(_write_csv(out / "multi_song.csv", csv_rows))

    # Feature–F1 rank correlation, per one-song-per-policy variant.
    csv_rows = []
    rho_ref: list[dict] = []
    for v in specialist:
        f1 = {s: c["mean"] for s in songs if (c := cell(rows, s, v)) is not None}
        res = spearman(feats, f1)
        if v == ref:
            rho_ref = res
        csv_rows += [
            {"variant": v, "feature": r["feature"], "rho": r["rho"], "p": r["p"], "songs": r["n"]} for r in res
        ]
    if csv_rows:
        written.append(_write_csv(out / "spearman.csv", csv_rows))
        header = ["Variant", *[t for _, t in FEATURES]]
        table = [[v, *[_rho(r["rho"]) for r in csv_rows if r["variant"] == v]] for v in specialist]
        md += [
            "## Spearman ρ of song features vs F1",
            "",
            "ρ over the songs' mean F1 (scipy.stats.spearmanr); — where a feature is constant or fewer than 3 songs"
            " have an F1.",
            "",
            *_md_table(header, table),
            "",
        ]
    jobs_md, jobs_csv = _jobs_table(status)
    md += jobs_md
    written.append(_write_csv(out / "jobs.csv", jobs_csv))
    written += _plots(out, songs, labels, feats, rows, names, variants, ref, rho_ref)
    md += ["## Figures", ""]
    md += [f"![{p.stem}]({p.name})" for p in written if p.suffix == ".png"]
    md.append("")
    written.insert(0, write_text(out / "report.md", "\n".join(md)))
    return written


def _time_to_f1(rows, songs, labels, names, targets) -> tuple[list[str], list[dict]]:
    """Per song and variant: train's wall clock to the first full-song validation of at least each target."""
    header = ["Song", "Variant", "final F1", *[f"s to F1 ≥ {t:g}" for t in targets]]
    table, csv_rows = [], []
    for s in songs:
        for v in names:
            alone = [r for r in rows if r["song"] == s and r["variant"] == v and r["alone"]]
            cells = []
            csv_row = {"song": s, "variant": v, "jobs_alone": len(alone), **_ms_cols(cell(rows, s, v), "f1")}
            for t in targets:
                reached = [r[f"s_to_{t:g}"] for r in alone if r[f"s_to_{t:g}"] is not None]
                ms = mean_std(reached) | {"n": len(reached)} if reached else None
                cells.append(f"{_fmt(ms, 0)} ({len(reached)}/{len(alone)})")
                csv_row |= {f"s_to_{t:g}_mean": ms["mean"] if ms else "", f"reached_{t:g}": len(reached)}
            table.append([labels[s], v, _fmt(cell(rows, s, v)), *cells])
            csv_rows.append(csv_row)
    md = [
        "## Wall clock to a validation F1",
        "",
        "Train's wall clock (s) at the first full-song validation (`eval_every`) of at least each F1: mean ± std"
        " over the jobs that ran alone and reached it, `(reached/alone)`.",
        "",
        *_md_table(header, table),
        "",
    ]
    return md, csv_rows


def _jobs_table(status: list[dict]) -> tuple[list[str], list[dict]]:
    """Every job's iterations, env-steps and wall clock, and whether it had the machine to itself."""
    rows = []
    for s in status:
        rec = s["record"]
        attempts = [a for a in rec.get("attempts", []) if not a.get("discarded")]  # a fresh start's earlier tries
        share = max((a.get("others_cpu_share") or 0.0 for a in attempts), default=None)
        rows.append(
            {
                "job": s["id"],
                "status": s["status"],
                "iterations": rec.get("iterations", ""),
                "env_steps": rec.get("env_steps", ""),
                "train_wall_s": rec.get("train_wall_s", ""),
                "eval_s": sum(a.get("eval_s") or 0.0 for a in attempts) if attempts else "",
                "attempts": len(attempts),
                "others_cpu_share_max": share if share is not None else "",
                "alone": rec.get("alone", ""),
                "reused_from": rec.get("reused_from", ""),
            }
        )
    header = ["Job", "Status", "Iterations", "Env-steps", "Train wall clock (s)", "Eval (s)", "Machine"]

    def machine(r: dict) -> str:
        if r["status"] != "done":
            return ""
        where = "alone" if r["alone"] else f"shared (others up to {float(r['others_cpu_share_max'] or 0):.0%})"
        if r["attempts"] > 1:
            where += f", {r['attempts']} attempts"
        return where + (f"; trained as `{r['reused_from']}`" if r["reused_from"] else "")

    table = [
        [
            f"`{r['job']}`",
            r["status"],
            r["iterations"],
            f"{r['env_steps']:,}" if isinstance(r["env_steps"], int) else "",
            f"{r['train_wall_s']:.0f}" if isinstance(r["train_wall_s"], float | int) else "",
            f"{r['eval_s']:.0f}" if isinstance(r["eval_s"], float | int) else "",
            machine(r),
        ]
        for r in rows
    ]
    md = [
        "## Jobs",
        "",
        "Train wall clock: progress.csv's `wall_s` of the last iteration (env build and training, resumed runs"
        " included); a job is alone when no other process used more than 10 % of the machine's CPU in any attempt"
        " that trained what it kept and none of those was killed (an attempt killed before the first checkpoint"
        " is discarded).",
        "",
        *_md_table(header, table),
        "",
    ]
    return md, rows


def _rho(x: float) -> str:
    return "—" if math.isnan(x) else f"{x:+.2f}"


def _ms_cols(c: dict | None, key: str) -> dict:
    return {f"{key}_mean": c["mean"] if c else "", f"{key}_std": c["std"] if c else "", "seeds": c["n"] if c else 0}


def _md_table(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(x) for x in r) + " |" for r in rows]
    return lines


def _write_csv(path: Path, rows: list[dict]) -> Path:
    buf = io.StringIO()
    fields = list(dict.fromkeys(k for r in rows for k in r))
    w = csv.DictWriter(buf, fieldnames=fields)
    w.writeheader()
    w.writerows(rows)
    return write_text(path, buf.getvalue())


def _plots(out, songs, labels, feats, rows, names, variants, ref, rho_ref) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    f1 = {s: c["mean"] for s in songs if (c := cell(rows, s, ref)) is not None}
    if rho_ref:
        fig, ax = plt.subplots(figsize=(5, 3.2), dpi=100)
        vals = [0.0 if math.isnan(r["rho"]) else abs(r["rho"]) for r in rho_ref]
        ax.bar([r["feature"] for r in rho_ref], vals, color="#4c72b0")
        ax.set_ylabel("|Spearman ρ| with F1")
        ax.set_ylim(0, 1)
        ax.set_title(f"Song features vs F1 ({ref}, {len(f1)} songs)")
        written.append(save_figure(fig, out / "spearman.png"))
    for key, title in SCATTER:
        fig, ax = plt.subplots(figsize=(4, 3.2), dpi=100)
        x = np.array([float(feats[s][key]) for s in f1])
        y = np.array([f1[s] for s in f1])
        ax.scatter(x, y, color="#dd8452")
        for s, xi, yi in zip(f1, x, y, strict=True):
            ax.annotate(labels[s], (xi, yi), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if len(x) >= 2 and np.ptp(x) > 0:
            k, c = np.polyfit(x, y, 1)
            xs = np.linspace(x.min(), x.max(), 2)
            ax.plot(xs, k * xs + c, color="#555555", lw=1)
        ax.set_xlabel(title)
        ax.set_ylabel(f"F1 ({ref})")
        ax.set_ylim(-0.05, 1.05)
        written.append(save_figure(fig, out / f"f1_vs_{key}.png"))
    fig, ax = plt.subplots(figsize=(max(5, 1.2 * len(songs)), 3.4), dpi=100)
    width = 0.8 / max(1, len(names))
    for i, v in enumerate(names):
        cells = [cell(rows, s, v) for s in songs]
        ax.bar(
            np.arange(len(songs)) + i * width,
            [c["mean"] if c else 0 for c in cells],
            width,
            yerr=[c["std"] if c else 0 for c in cells],
            label=variants[v]["label"],
        )
    ax.set_xticks(np.arange(len(songs)) + 0.4 - width / 2, [labels[s] for s in songs], rotation=20, fontsize=8)
    ax.set_ylabel("F1")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    written.append(save_figure(fig, out / "f1_by_variant.png"))
    return written
