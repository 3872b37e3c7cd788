"""A 3-song × 2-variant × 1-seed grid at smoke budget, end to end on the CPU.

It is killed mid-job (the re-run resumes that job from its checkpoint), one
job fails (reported, the others go on; the next re-run retries only it), and
``report`` writes every table and figure from the jobs' own eval.json.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from robot_drummer.cli import main
from tests.helpers import csv_rows, job_record, sigkill_when

CLI = str(Path(sys.executable).with_name("robot-drummer"))
SONGS = ["builtin:funk-16ths", "builtin:five-four", "builtin:rock-beat"]
SPEC = f"""
name = "smoke-grid"
title = "smoke grid"
songs = {json.dumps(SONGS)}
reference = "full"

[budgets.smoke]
num_envs = 8
iterations = 4
seeds = [1]
rollouts = 2
save_interval = 1
[budgets.cpu]
num_envs = 128
iterations = 400
seeds = [1, 2]
rollouts = 20
save_interval = 25
[budgets.paper]
num_envs = 8192
iterations = 1500
seeds = [1, 2, 3, 4, 5]
rollouts = 20
save_interval = 50

[variants.full]
label = "full reward"
[variants.correct-only]
label = "correct only"
task = {{ rewards = {{ wrong = 0.0, missed = 0.0 }} }}
"""
FIRST = "funk-16ths__full__seed1"
FAILING = "rock-beat__correct-only__seed1"


@pytest.mark.slow
def test_smoke_grid_killed_resumed_failed_retried_and_reported(tmp_path, monkeypatch, capsys):
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC)
    exp = tmp_path / "exp"
    args = ["experiment", str(spec), "--budget", "smoke", "--out", str(exp), "--no-progress"]

    # 1. Killed (SIGKILL) while its first job trains, after that job's second checkpoint.
    log = open(tmp_path / "grid.log", "w")
    proc = subprocess.Popen([CLI, *args], stdout=log, stderr=log, stdin=subprocess.DEVNULL)
    sigkill_when(
        proc,
        exp / "jobs" / FIRST / "model_1.pt",
        log,
        tmp_path / "grid.log",
        180,
        "the first job did not reach its second checkpoint",
        poll=0.05,
    )
    assert job_record(exp, FIRST)["status"] == "running"
    assert not (exp / "jobs" / FIRST / "eval.json").exists()

    # 2. Re-run, in this process, with one job failing: reported, not fatal.
    from robot_drummer import train as train_module

    real_train = train_module.train

    def failing_train(cfg, chains, run_dir, *a, **kw):
        if Path(run_dir).name == FAILING:
            raise RuntimeError("simulated failure")
        return real_train(cfg, chains, run_dir, *a, **kw)

    monkeypatch.setattr(train_module, "train", failing_train)
    assert main(args) == 1
    out, err = capsys.readouterr()
    assert err.strip().splitlines() == [
        f"robot-drummer: error: 1 of 6 jobs failed ({FAILING}); re-run the command to retry them"
    ]
    assert f"FAILED {FAILING}: RuntimeError: simulated failure" in out
    assert job_record(exp, FAILING)["status"] == "failed"
    first = job_record(exp, FIRST)
    assert first["status"] == "done" and len(first["attempts"]) == 2
    assert first["attempts"][0]["interrupted"] is True
    resumed = first["attempts"][1]["resumed_from_iteration"]
    assert resumed >= 2  # model_1.pt existed: iterations 0 and 1 were not trained again
    assert first["attempts"][1]["iterations"] == 4 - resumed
    assert first["alone"] is False  # the killed attempt's machine share is unknown
    rows = csv_rows(exp / "jobs" / FIRST / "progress.csv")
    assert [int(r["iteration"]) for r in rows] == [0, 1, 2, 3]  # one row per iteration, none twice

    # 3. Re-run: only the failed job runs.
    monkeypatch.setattr(train_module, "train", real_train)
    done_before = {j: job_record(exp, j) for j in (FIRST, "five-four__full__seed1")}
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "6 jobs, 5 done already, running 1" in out and f"done   {FAILING}" in out
    assert {j: job_record(exp, j) for j in done_before} == done_before  # finished jobs are skipped, untouched

    # 4. The report, computed from the runs.
    assert main(["report", str(exp)]) == 0
    rep = exp / "report"
    names = {"report.md", "songs.csv", "variants.csv", "wall_clock.csv", "spearman.csv"}
    names |= {"spearman.png", "f1_vs_npvi.png", "f1_vs_drums.png", "f1_vs_entropy.png", "f1_by_variant.png"}
    assert names <= {p.name for p in rep.iterdir()}
    for png in rep.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 1000

    def f1_of(job_id: str, song: str) -> float:
        ev = json.loads((exp / "jobs" / job_id / "eval.json").read_text())
        per = ev["songs"][song]["per_rollout"]
        assert len(per) == 2
        return sum(r["f1"] for r in per) / 2  # the mean over rollouts of the paper's F1

    cells = {(r["variant"], r["song"]): r for r in csv_rows(rep / "variants.csv")}
    for variant in ("full", "correct-only"):
        for song in SONGS:
            job = f"{song.split(':')[1]}__{variant}__seed1"
            assert float(cells[variant, song]["f1_mean"]) == pytest.approx(f1_of(job, song), abs=1e-12)
            assert float(cells[variant, song]["f1_std"]) == 0.0  # one seed
    md = (rep / "report.md").read_text()
    funk = f1_of(FIRST, "builtin:funk-16ths")
    assert f"| funk-16ths | 3 | 0.59 | 5.16 | 96.0 | 0.00 | 43 | 5.1 | {funk:.3f} ± 0.000 |" in md

    # 5. Spearman ρ. Four smoke iterations leave the songs' F1s about constant, where ρ is undefined; so give
    # the reference variant's songs distinct F1s in their eval.json and report again: ρ comes from those files.
    from scipy.stats import spearmanr

    from robot_drummer.music.song import load_song

    f1 = dict(zip(SONGS, (0.2, 0.9, 0.5), strict=True))
    for song, value in f1.items():
        path = exp / "jobs" / f"{song.split(':')[1]}__full__seed1" / "eval.json"
        ev = json.loads(path.read_text())
        ev["songs"][song]["f1"]["mean"] = value
        path.write_text(json.dumps(ev))
    assert main(["report", str(exp)]) == 0
    feats = [load_song(s).report() for s in SONGS]
    rho = {(r["variant"], r["feature"]): r["rho"] for r in csv_rows(rep / "spearman.csv")}
    for key, title in (("npvi", "nPVI"), ("drums", "#Drums"), ("entropy", "Entropy"), ("bpm", "BPM")):
        want = spearmanr([f[key] for f in feats], [f1[s] for s in SONGS]).statistic
        assert not math.isnan(want), key  # every feature varies over these three songs
        assert float(rho["full", title]) == pytest.approx(want, abs=1e-12), (key, rho["full", title], want)


@pytest.mark.slow
def test_local_pool_runs_jobs_in_worker_processes(tmp_path, capsys):
    songs = SONGS[:2]
    spec = tmp_path / "pool.toml"
    text = SPEC.replace(json.dumps(SONGS), json.dumps(songs)).replace("iterations = 4", "iterations = 1")
    spec.write_text(text.split("[variants.correct-only]")[0])
    exp = tmp_path / "exp"
    assert main(["experiment", str(spec), "--budget", "smoke", "--out", str(exp), "--jobs", "2", "--no-progress"]) == 0
    assert "all 2 jobs done" in capsys.readouterr().out
    for song in songs:
        rec = job_record(exp, f"{song.split(':')[1]}__full__seed1")
        assert rec["status"] == "done" and rec["attempts"][0]["pid"] != os.getpid()  # in a pool worker
