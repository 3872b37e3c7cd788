"""Planner-guided training modes train on CPU and give checkpoints that evaluate and play accept."""

import json

import pytest

from robot_drummer.cli import main
from tests.helpers import make_midi

NOTES = [(38 if i % 2 else 42, 0.2 + 0.2 * i, 100) for i in range(7)]


@pytest.fixture(scope="module")
def song(tmp_path_factory):
    return make_midi(tmp_path_factory.mktemp("song") / "short.mid", [NOTES])


@pytest.mark.parametrize("guidance", ["residual", "warm-start"])
def test_guided_training_runs_and_is_playable(guidance, song, tmp_path, capsys):
    run = tmp_path / guidance
    rc = main(
        [
            "train",
            "--song",
            str(song),
            "--num-envs",
            "4",
            "--iterations",
            "1",
            "--guidance",
            guidance,
            "--run-dir",
            str(run),
            "--no-progress",
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0, out
    meta = json.loads((run / "run.json").read_text())
    if guidance == "residual":
        assert meta["task"]["guidance"] == "residual" and not meta["warm_start"]
    else:
        assert meta["warm_start"] and "behaviour-cloned the planner" in out
    assert (run / "model_0.pt").is_file()
    rep = tmp_path / "eval.json"
    assert main(["evaluate", str(run), "--rollouts", "1", "--json", str(rep)]) == 0
    assert 0 <= json.loads(rep.read_text())["f1"]["mean"] <= 1
    assert main(["play", str(run), "--midi", "--out", str(tmp_path / "play"), "--no-progress"]) == 0
    assert (tmp_path / "play" / "performance.mid").is_file()


def test_play_planner_policy(song, tmp_path, capsys):
    out = tmp_path / "planner"
    assert (
        main(
            ["play", "--policy", "planner", "--song", str(song), "--midi", "--plot", "--out", str(out), "--no-progress"]
        )
        == 0
    )
    assert "F1" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["drumroll.png", "hits.json", "performance.mid"]
