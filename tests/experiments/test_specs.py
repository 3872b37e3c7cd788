"""Every shipped spec validates (dry run, every budget); bad specs and directories are one-line usage errors."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest

from robot_drummer.cli import main
from robot_drummer.experiments.spec import BUDGETS, SongRule, load_spec

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "experiments").glob("*.toml"))
GOOD = (ROOT / "experiments" / "reward-ablation.toml").read_text()


def test_the_paper_grids_ship():
    names = {p.stem for p in SPECS}
    assert {"specialists", "reward-ablation", "observation-ablation", "decomposition-ablation", "multi-song"} <= names
    paper = load_spec(ROOT / "experiments" / "specialists.toml", check_songs=False).budgets["paper"]
    assert (paper.num_envs, paper.iterations, len(paper.seeds), paper.rollouts) == (8192, 1500, 5, 20)


@pytest.mark.parametrize("spec", SPECS, ids=lambda p: p.stem)
def test_dry_run_validates_every_shipped_spec(spec, tmp_path, capsys):
    out = tmp_path / "exp"
    s = load_spec(spec)
    for budget in BUDGETS:
        if isinstance(s.budgets[budget].songs, SongRule) and not s.budgets[budget].songs.root.is_dir():
            continue  # a budget on the Groove MIDI Dataset, which this machine does not have (../shared/gmd)
        assert main(["experiment", str(spec), "--budget", budget, "--dry-run", "--out", str(out)]) == 0
        text = capsys.readouterr().out
        jobs = s.jobs(budget)
        assert f"{len(jobs)} jobs at budget {budget}" in text
        assert all(j.id in text for j in jobs)
        b = s.budgets[budget]
        n_songs = len(s.songs_for(budget))
        assert len(jobs) == sum(1 if v.multi_song else n_songs for v in s.variants) * len(b.seeds)
    assert main(["experiment", str(spec), "--budget", "paper", "--dry-run", "--device", "cuda", "--out", str(out)]) == 0
    assert not out.exists()  # a dry run writes nothing


def _bad(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (
            lambda s: s.replace("rewards = { missed = 0.0 }", "rewards = { bogus = 0.0 }"),
            "task.rewards.bogus: unknown setting",
        ),
        (lambda s: s.replace('"builtin:tom-fills"', '"builtin:nope"'), "unknown built-in song"),
        (lambda s: s.replace('"builtin:tom-fills"', '"missing.mid"'), "missing.mid"),
        (lambda s: s.replace("[budgets.cpu", "[budgets.cpux"), "missing budget(s) cpu"),
        (lambda s: s.replace("iterations = 1000", "iterations = 0"), "budgets.cpu.iterations: must be >= 1"),
        (lambda s: s.replace("count = 3", "count = 0"), "budgets.cpu.songs.count: must be >= 1"),
        (lambda s: s.replace('label = "correct strikes only"', 'label = "x"\npreset = "slow"'), "unknown preset"),
        (lambda s: s + '\n[variants.obs]\ntask = { observation = "pixels" }\n', "variants.obs.task.observation"),
        (lambda s: s + "\n[variants.envs]\ntask = { num_envs = 4 }\n", "set by the budget"),
        (lambda s: s + '\n[variants.lr]\nppo = { learning_rate = "fast" }\n', "variants.lr.ppo.learning_rate"),
        (lambda s: s + "\n[variants.lr]\nppo = { learning_rate = -1.0 }\n", "variants.lr.ppo.learning_rate: must be"),
        (lambda s: s + "\n[variants.la]\ntask = { lookahead = 0.2 }\n", "variants.la.task.lookahead: unknown setting"),
        (
            lambda s: s + '\n[variants.g]\nguidance = "residual"\n',
            "variants.g.guidance: unknown key (moved into task = { guidance = … })",
        ),
        (
            lambda s: s + "\n[variants.r]\nrewards = { wrong = -1.0 }\n",
            "variants.r.rewards: unknown key (moved into task",
        ),
        (lambda s: s.replace('name = "reward-ablation"', 'name = "reward-ablation"\nseed = 3'), "seed: unknown key"),
        (lambda s: s + "\n[[oops\n", "not valid TOML"),
    ],
)
def test_bad_spec_is_one_line_exit_2_nothing_written(edit, fragment, tmp_path, capsys):
    spec = _bad(tmp_path, edit(GOOD))
    out = tmp_path / "exp"
    for extra in (["--dry-run"], []):
        rc = main(["experiment", str(spec), "--budget", "smoke", "--out", str(out), *extra])
        err = capsys.readouterr().err
        assert rc == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("robot-drummer: error:") and fragment in lines[0], lines
    assert not out.exists()


def test_usage_errors_of_experiment_and_report(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default --out (runs/experiments/…) would land here
    spec = ROOT / "experiments" / "reward-ablation.toml"
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "something").write_text("x")
    cases = [
        (["experiment", str(tmp_path / "nope.toml")], "no such spec file"),
        (["experiment", str(spec), "--launcher", "ray"], "--address"),
        (
            ["experiment", str(spec), "--budget", "smoke", "--launcher", "ray", "--address", "127.0.0.1:1"],
            "no Ray cluster answers",
        ),
        (["experiment", str(spec), "--out", str(tmp_path / "full")], "not an experiment directory"),
        (["report", str(tmp_path / "missing")], "not an experiment directory"),
        (["experiment", str(spec), "--budget", "huge"], "invalid choice"),
    ]
    for argv, fragment in cases:
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == 2, (argv, err)
        assert len(err.strip().splitlines()) == 1 and fragment in err, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]  # nothing written, not even the default --out


def test_another_grid_in_the_same_directory_is_refused(tmp_path, capsys):
    spec = ROOT / "experiments" / "reward-ablation.toml"
    from robot_drummer.experiments.grid import start_experiment

    out = tmp_path / "exp"
    start_experiment(out, load_spec(spec), "smoke", "cpu")
    rc = main(["experiment", str(spec), "--budget", "cpu", "--out", str(out), "--dry-run"])
    err = capsys.readouterr().err
    assert rc == 2 and "with another spec or budget" in err


def test_a_busy_process_marks_the_machine_shared():
    import sys

    from robot_drummer.experiments.machine import MachineShare

    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        share = MachineShare()
        time.sleep(1.5)
        rec = share.stop()
    finally:
        busy.kill()
        busy.wait(timeout=10)
    # One spinning core of rec["cores"] is at least 1/cores of the capacity (minus scheduling noise).
    assert rec["others_cpu_share"] > 0.8 / rec["cores"] and rec["shared"] is True, rec
    assert any("python" in p for p in rec["busy_at_start"]), rec
