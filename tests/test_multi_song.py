"""Multi-song training: one policy over two songs' segments, per-song training F1, evaluation per song."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from robot_drummer.cli import main
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.segments import segment_chain
from robot_drummer.music.song import load_song
from robot_drummer.runs import FORMAT_VERSION, RunConfig, upgrade_run_json
from tests.helpers import check_eval_report

SONGS = ("builtin:funk-16ths", "builtin:five-four")  # the two shortest built-ins (5.1 s, 7.2 s)


@pytest.fixture(scope="module")
def multi_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("multi") / "run"
    argv = ["train", "--song", SONGS[0], "--song", SONGS[1], "--num-envs", "8", "--iterations", "2"]
    assert main([*argv, "--save-interval", "1", "--run-dir", str(run), "--no-progress"]) == 0
    return run


def test_layout_keeps_songs_apart():
    from robot_drummer.mdp.episode import song_layout
    from robot_drummer.mdp.layout import SongLayout
    from robot_drummer.options.task import TaskOptions

    chains = [load_song(s).chain for s in SONGS]
    opts = TaskOptions()
    layout = song_layout(chains, opts)
    assert layout.chain.num_hits == sum(c.num_hits for c in chains)
    segs, song_of = layout.segments(lambda c: segment_chain(c, segment_seconds=2.0))
    for s, i in zip(segs, song_of, strict=True):
        first, end = layout.offsets[i], layout.offsets[i] + chains[i].num_steps
        # Every segment's contact steps, and its episode from lead-in to tail, stay inside its own song's
        # stretch of the timeline plus the silent gap: no other song's target is in reach.
        assert first <= s.first_step <= s.last_step < end
        lo, hi = s.first_step - opts.lead_in_steps, s.last_step + opts.tail_steps + int(opts.lookahead_s * 50)
        others = [j for j in range(len(chains)) if j != i]
        for j in others:
            o, e = layout.offsets[j], layout.offsets[j] + chains[j].num_steps
            assert hi < o or lo >= e, (s, j)
    # The song's targets are where the layout says.
    t = layout.chain.targets
    for c, o in zip(chains, layout.offsets, strict=True):
        assert np.array_equal(t[o : o + c.num_steps], c.targets)
        onsets = layout.chain.dense_onset_times[o : o + c.num_steps]
        assert np.allclose(onsets, c.dense_onset_times + o / c.fps, equal_nan=True)
    assert SongLayout.of(chains[0], 99).chain is chains[0]  # one song: the song itself


@pytest.mark.slow
def test_multi_song_run_stores_every_song_and_logs_per_song_f1(multi_run):
    meta = json.loads((multi_run / "run.json").read_text())
    assert meta["songs"] == list(SONGS) and meta["song"] == SONGS[0] and meta["format_version"] == FORMAT_VERSION
    assert meta["command"].startswith(f"robot-drummer train --song {SONGS[0]} --song {SONGS[1]} --num-envs 8")
    for i, s in enumerate(SONGS):
        chain = ContactChain.load(multi_run / ("chain.npz" if i == 0 else f"chain_{i}.npz"))
        assert chain == load_song(s).chain
    rows = list(csv.DictReader(open(multi_run / "progress.csv")))
    assert [int(r["iteration"]) for r in rows] == [0, 1]
    assert {"train_f1[funk-16ths]", "train_f1[five-four]"} <= set(rows[0])
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(multi_run))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"Drumming/train_f1", "Drumming/train_f1/funk-16ths", "Drumming/train_f1/five-four"} <= tags
    per_song = {
        name: [e.value for e in acc.Scalars(f"Drumming/train_f1/{name}")] for name in ("funk-16ths", "five-four")
    }
    for name, vals in per_song.items():
        assert vals == pytest.approx([float(r[f"train_f1[{name}]"]) for r in rows]), name


@pytest.mark.slow
def test_resume_multi_song_run(multi_run, capsys):
    assert main(["train", "--resume", str(multi_run), "--iterations", "1", "--no-progress"]) == 0
    rows = list(csv.DictReader(open(multi_run / "progress.csv")))
    assert [int(r["iteration"]) for r in rows] == [0, 1, 2]


@pytest.mark.slow
def test_evaluate_multi_song_run_scores_each_song(multi_run, tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["evaluate", str(multi_run), "--rollouts", "2", "--json", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    rep = json.loads(out.read_text())
    assert list(rep["songs"]) == list(SONGS)
    for s in SONGS:
        song_rep = rep["songs"][s]
        assert song_rep["song"] == s
        run = check_eval_report(song_rep, str(multi_run), load_song(s).chain.num_hits)
        assert f"{run['f1']['mean']:.3f} ± {run['f1']['std']:.3f}" in printed
    assert "funk-16ths" in printed and "five-four" in printed


@pytest.mark.slow
def test_evaluate_on_another_song_warns(multi_run, tmp_path, capsys):
    out = tmp_path / "other.json"
    rc = main(
        [
            "evaluate",
            str(multi_run),
            "--song",
            "builtin:rock-beat",
            "--rollouts",
            "1",
            "--json",
            str(out),
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "warning" in lines[0] and "not a song" in lines[0] and "rock-beat" in lines[0]
    rep = json.loads(out.read_text())
    assert rep["song"] == "builtin:rock-beat"
    check_eval_report(rep, str(multi_run), load_song("builtin:rock-beat").chain.num_hits)
    # One of its own songs: that song only, no warning.
    assert (
        main(["evaluate", str(multi_run), "--song", SONGS[1], "--rollouts", "1", "--json", str(out), "--no-progress"])
        == 0
    )
    assert capsys.readouterr().err == ""
    assert json.loads(out.read_text())["song"] == SONGS[1]


def test_old_run_json_upgrades_to_one_song():
    old = RunConfig(song="builtin:rock-beat").to_json()
    old.pop("songs")
    old["format_version"] = 3
    assert upgrade_run_json(old)["songs"] == ["builtin:rock-beat"]
    assert RunConfig.from_json(old).songs == ["builtin:rock-beat"]


def test_train_song_list_file_and_errors(tmp_path, capsys):
    (tmp_path / "list.txt").write_text("builtin:rock-beat\n# a comment\nbuiltin:nope\n")
    rc = main(["train", "--song", str(tmp_path / "list.txt"), "--run-dir", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "unknown built-in song" in err
    rc = main(["train", "--song", "builtin:rock-beat", "--song", "builtin:rock-beat", "--run-dir", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert rc == 2 and "twice" in err
    assert not (tmp_path / "r").exists()


def test_residual_guidance_has_one_plan_per_song():
    from robot_drummer.mdp.episode import plan_for_env, song_layout
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.plan import Planner
    from robot_drummer.tasks.drumming.drumming_env_cfg import make_drumming_env_cfg
    from robot_drummer.tasks.drumming.mdp import ACTION_NAME

    chains = [load_song(s).chain for s in SONGS]
    opts = TaskOptions(num_envs=4, guidance="residual")
    action = make_drumming_env_cfg(chains, opts, plan=plan_for_env(chains, opts)).actions[ACTION_NAME]
    table, start = np.asarray(action.plan), action.plan_start_step
    layout = song_layout(chains, opts)
    for c, o in zip(chains, layout.offsets, strict=True):
        plan = Planner(c, opts.planner_cfg())
        a = plan.actions()
        first = plan.start_step + o - start
        # Each song's own planner table, at the song's place on the timeline.
        assert np.array_equal(table[first : first + len(a)], a)
