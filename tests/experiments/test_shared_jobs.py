"""Grids on real beats chosen by a rule, jobs shared between grids, learning curves and the jobs table.

A budget's songs can be a rule over the Groove MIDI Dataset's info.csv (the first N of a split, kind and
duration range); a job that another grid beside this one has finished with the same settings is adopted,
not trained again; a budget's ``eval_every`` validates during training while the job still scores its last
iteration, and the report reads the wall clock to the spec's ``target_f1`` from the learning curve.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from robot_drummer.cli import main
from robot_drummer.experiments.jobs import adopt_twin, seconds_to_f1
from robot_drummer.experiments.spec import Job, load_spec
from tests.helpers import csv_rows, job_record, make_midi

BUDGETS = """
[budgets.smoke]
num_envs = 8
iterations = {its}
seeds = [1]
rollouts = 1
save_interval = 1
eval_every = {eval_every}
[budgets.cpu]
num_envs = 128
iterations = 400
seeds = [1, 2]
rollouts = 20
save_interval = 25
{cpu_songs}
[budgets.paper]
num_envs = 8192
iterations = 1500
seeds = [1, 2, 3, 4, 5]
rollouts = 20
save_interval = 50
"""


def _spec(name: str, variants: str, its: int = 2, eval_every: int = 0, cpu_songs: str = "", head: str = "") -> str:
    budgets = BUDGETS.format(its=its, eval_every=eval_every, cpu_songs=cpu_songs)
    return f'name = "{name}"\nsongs = ["builtin:rock-beat"]\n{head}\n{budgets}\n{variants}'


def _gmd(root: Path, durations: list[tuple[str, str, float]]) -> Path:
    """info.csv rows (split, kind, duration) with a small MIDI file each, in this order."""
    root.mkdir(parents=True)
    rows = []
    for i, (split, kind, seconds) in enumerate(durations):
        name = f"{i}_rock_120_{kind}_4-4.mid"
        make_midi(root / name, [[(38, 0.5 * k, 100) for k in range(4)]])
        rows.append({"drummer": "d", "session": "d/s", "id": str(i), "style": "rock", "bpm": "120",
                     "beat_type": kind, "time_signature": "4-4", "midi_filename": name, "audio_filename": "",
                     "duration": str(seconds), "split": split})  # fmt: skip
    with open(root / "info.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return root


RULE = """[budgets.cpu.songs]
gmd = "gmd"
split = "validation"
kind = "beat"
min_seconds = 8
max_seconds = 20
count = {count}
"""


def test_a_budget_song_rule_takes_the_first_matching_files_in_info_csv_order(tmp_path, capsys):
    _gmd(
        tmp_path / "gmd",
        [("validation", "beat", 12.0), ("train", "beat", 10.0), ("validation", "fill", 9.0),
         ("validation", "beat", 30.0), ("validation", "beat", 8.0), ("validation", "beat", 19.5)],
    )  # fmt: skip
    path = tmp_path / "rule.toml"
    path.write_text(_spec("rule", "[variants.full]\n", cpu_songs=RULE.format(count=2)))
    spec = load_spec(path)
    assert [Path(s).name for s in spec.songs_for("cpu")] == ["0_rock_120_beat_4-4.mid", "4_rock_120_beat_4-4.mid"]
    assert spec.songs_for("smoke") == ("builtin:rock-beat",)  # the other budgets keep the spec's songs
    assert [j.id for j in spec.jobs("cpu")] == [
        "0_rock_120_beat_4-4__full__seed1", "0_rock_120_beat_4-4__full__seed2",
        "4_rock_120_beat_4-4__full__seed1", "4_rock_120_beat_4-4__full__seed2",
    ]  # fmt: skip
    assert main(["experiment", str(path), "--budget", "cpu", "--dry-run", "--out", str(tmp_path / "x")]) == 0
    assert "4 jobs at budget cpu" in capsys.readouterr().out

    # Fewer files than the rule asks for, or no dataset: one line, exit 2, nothing written.
    for text, fragment in (
        (RULE.format(count=4), "has 3 validation beats of 8–20 s, fewer than count = 4"),
        (RULE.format(count=2).replace('"gmd"', '"nowhere"'), "budgets.cpu.songs.gmd:"),
        (RULE.format(count=0), "budgets.cpu.songs.count: must be >= 1"),
        (RULE.format(count=2) + "style = 1\n", "budgets.cpu.songs.style: unknown key"),
    ):
        path.write_text(_spec("rule", "[variants.full]\n", cpu_songs=text))
        assert main(["experiment", str(path), "--budget", "cpu", "--out", str(tmp_path / "y")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and fragment in err[0], err
        assert not (tmp_path / "y").exists()


def test_seconds_to_f1_reads_the_first_validation_at_or_above_the_target():
    rows = [
        {"iteration": "0", "wall_s": "3.0", "eval_f1": ""},
        {"iteration": "1", "wall_s": "5.0", "eval_f1": "0.4"},
        {"iteration": "2", "wall_s": "7.5", "eval_f1": "0.81"},
        {"iteration": "3", "wall_s": "9.0", "eval_f1": "0.95"},
    ]
    assert seconds_to_f1(rows, 0.8) == 7.5
    assert seconds_to_f1(rows, 0.81) == 7.5
    assert seconds_to_f1(rows, 0.9) == 9.0
    assert seconds_to_f1(rows, 0.99) is None


def test_a_job_adopted_from_an_adopted_job_names_the_grid_that_trained_it(tmp_path):
    def finished(grid: str, job_id: str, **rec) -> Path:
        d = tmp_path / grid / "jobs" / job_id
        d.mkdir(parents=True)
        (d / "job.json").write_text(json.dumps({"id": job_id, "status": "done", **rec}))
        (d / "eval.json").write_text(json.dumps({"songs": {"a.mid": {"f1": {"mean": 0.5}}}}))
        return d

    finished("first", "a__full__seed1")
    second = finished("second", "a__goals__seed1", reused_from="first/jobs/a__full__seed1")
    third = tmp_path / "third" / "jobs" / "a__segments__seed1"
    third.parent.mkdir(parents=True)
    rec = adopt_twin(second, third, Job("a__segments__seed1", ("a.mid",), "segments", 1))
    assert rec["reused_from"] == "first/jobs/a__full__seed1"
    assert json.loads((third / "job.json").read_text())["reused_from"] == "first/jobs/a__full__seed1"
    # A twin that trained itself is named by its own directory.
    fourth = tmp_path / "fourth" / "jobs" / "a__x__seed1"
    fourth.parent.mkdir(parents=True)
    first = tmp_path / "first" / "jobs" / "a__full__seed1"
    assert (
        adopt_twin(first, fourth, Job("a__x__seed1", ("a.mid",), "x", 1))["reused_from"] == "first/jobs/a__full__seed1"
    )


@pytest.mark.slow
def test_a_job_another_grid_finished_is_adopted_not_trained_again(tmp_path, monkeypatch, capsys):
    grids = tmp_path / "experiments"
    first, second = tmp_path / "first.toml", tmp_path / "second.toml"
    first.write_text(_spec("first", "[variants.full]\n", its=3, eval_every=1))
    # The same settings under another name (observation "goals" is the default), and one other variant.
    variants = '[variants.goals]\ntask = { observation = "goals" }\n[variants.none]\ntask = { observation = "none" }\n'
    second.write_text(
        _spec("second", variants, its=3, eval_every=1, head="target_f1 = [0.01, 0.5]\nreference = 'goals'")
    )
    assert main(["experiment", str(first), "--budget", "smoke", "--out", str(grids / "first"), "--no-progress"]) == 0
    trained = grids / "first" / "jobs" / "rock-beat__full__seed1"
    rec = job_record(grids / "first", "rock-beat__full__seed1")
    assert rec["iterations"] == 3
    ev = json.loads((trained / "eval.json").read_text())
    # Validated every iteration (model_best.pt kept), but scored at its last iteration, the paper's protocol.
    assert ev["songs"]["builtin:rock-beat"]["checkpoint"] == "model_2.pt"
    curve = csv_rows(trained / "progress.csv")
    assert all(r["eval_f1"] != "" for r in curve)

    from robot_drummer import train as train_module

    real_train = train_module.train
    calls: list[str] = []

    def counting_train(cfg, chains, run_dir, *a, **kw):
        calls.append(Path(run_dir).name)
        return real_train(cfg, chains, run_dir, *a, **kw)

    monkeypatch.setattr(train_module, "train", counting_train)
    capsys.readouterr()
    # A dry run says which jobs the first grid supplies.
    assert main(["experiment", str(second), "--budget", "smoke", "--dry-run", "--out", str(grids / "second")]) == 0
    out = capsys.readouterr().out
    listed = {line.split()[0]: line for line in out.splitlines() if "__" in line}
    assert f"{2 * 3 * 8 * 24:,} env-steps in all, {3 * 8 * 24:,} still to train" in out
    assert listed["rock-beat__goals__seed1"].split()[1] == "reused"
    assert listed["rock-beat__goals__seed1"].endswith("(trained as first/jobs/rock-beat__full__seed1)")
    assert listed["rock-beat__none__seed1"].split()[1] == "new"
    assert not (grids / "second").exists()
    # "none" was killed before its first checkpoint once: it starts afresh, and that attempt does not count.
    from robot_drummer.experiments.grid import start_experiment

    start_experiment(grids / "second", load_spec(second), "smoke", "cpu")
    killed = grids / "second" / "jobs" / "rock-beat__none__seed1"
    killed.mkdir(parents=True)
    (killed / "job.json").write_text(json.dumps({"status": "running", "attempts": [{"started": "then", "pid": 1}]}))
    assert main(["experiment", str(second), "--budget", "smoke", "--out", str(grids / "second"), "--no-progress"]) == 0
    assert calls == ["rock-beat__none__seed1"]  # "goals" was first's "full": adopted
    adopted = job_record(grids / "second", "rock-beat__goals__seed1")
    assert adopted["reused_from"] == "first/jobs/rock-beat__full__seed1"
    assert adopted["id"] == "rock-beat__goals__seed1" and adopted["variant"] == "goals"
    assert adopted["train_wall_s"] == rec["train_wall_s"] and adopted["attempts"] == rec["attempts"]
    ev2 = json.loads((grids / "second" / "jobs" / "rock-beat__goals__seed1" / "eval.json").read_text())
    assert ev2["songs"] == ev["songs"] and ev2["variant"] == "goals"
    fresh = job_record(grids / "second", "rock-beat__none__seed1")
    assert "reused_from" not in fresh
    assert [a.get("discarded", False) for a in fresh["attempts"]] == [True, False]
    assert fresh["alone"] == (not fresh["attempts"][1]["shared"])

    # The report: the jobs table (env-steps, wall clock, the machine, where an adopted job was trained) and
    # the wall clock to the target F1 from each job's learning curve.
    assert main(["report", str(grids / "second")]) == 0
    rep = grids / "second" / "report"
    jobs = {r["job"]: r for r in csv_rows(rep / "jobs.csv")}
    assert jobs["rock-beat__goals__seed1"]["reused_from"] == "first/jobs/rock-beat__full__seed1"
    assert int(jobs["rock-beat__none__seed1"]["env_steps"]) == 3 * 8 * 24
    md = (rep / "report.md").read_text()
    assert "trained as `first/jobs/rock-beat__full__seed1`" in md
    times = {r["variant"]: r for r in csv_rows(rep / "time_to_f1.csv")}
    for variant, d in (("goals", trained), ("none", grids / "second" / "jobs" / "rock-beat__none__seed1")):
        for target in (0.01, 0.5):
            want = seconds_to_f1(csv_rows(d / "progress.csv"), target)
            alone = job_record(d.parents[1], d.name)["alone"]
            got = times[variant][f"s_to_{target:g}_mean"]
            assert (float(got) if got else None) == (want if alone else None), (variant, got, want, alone)
