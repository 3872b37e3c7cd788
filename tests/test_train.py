"""A short PPO run on CPU through the CLI writes a complete run directory; --resume continues it."""

import csv
import json

import torch

from robot_drummer.cli import main
from robot_drummer.music.chain import ContactChain
from robot_drummer.runs import latest_checkpoint


def test_train_then_resume(tmp_path, capsys):
    run = tmp_path / "run"
    rc = main(
        [
            "train",
            "--song",
            "builtin:rock-beat",
            "--num-envs",
            "8",
            "--iterations",
            "2",
            "--run-dir",
            str(run),
            "--save-interval",
            "1",
            "--no-progress",
        ]
    )
    assert rc == 0, capsys.readouterr().err
    meta = json.loads((run / "run.json").read_text())
    assert meta["song"] == "builtin:rock-beat" and meta["seed"] == 1 and meta["version"]
    assert meta["task"]["num_envs"] == 8 and meta["ppo"]["hidden_dims"] == [128, 64, 32]
    assert ContactChain.load(run / "chain.npz").num_hits == 40
    assert latest_checkpoint(run).name == "model_1.pt"
    assert list(run.glob("events.out.tfevents.*"))
    rows = list(csv.DictReader(open(run / "progress.csv")))
    assert [int(r["iteration"]) for r in rows] == [0, 1]
    assert not list(run.glob("*.tmp"))

    rc = main(["train", "--resume", str(run), "--iterations", "2", "--no-progress"])
    assert rc == 0, capsys.readouterr().err
    assert latest_checkpoint(run).name == "model_3.pt"
    rows = list(csv.DictReader(open(run / "progress.csv")))
    assert [int(r["iteration"]) for r in rows] == [0, 1, 2, 3]


def test_wall_clock_budget_stops_training_with_a_checkpoint(tmp_path, capsys):
    """--max-minutes ends the run after the iteration in which the budget ran out, saved and resumable."""
    run = tmp_path / "run"
    args = ["train", "--song", "builtin:rock-beat", "--num-envs", "8", "--iterations", "50", "--run-dir", str(run)]
    rc = main([*args, "--max-minutes", "0.0001", "--save-interval", "100", "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0 and "budget of 0.0001 min reached: stopped after iteration 0" in out
    assert latest_checkpoint(run).name == "model_0.pt"  # saved although the save interval is 100
    assert [int(r["iteration"]) for r in csv.DictReader(open(run / "progress.csv"))] == [0]
    assert main(["train", "--resume", str(run), "--iterations", "1", "--no-progress"]) == 0
    assert latest_checkpoint(run).name == "model_1.pt"


def test_train_usage_errors(tmp_path, capsys):
    cases = [
        (["train"], "--song"),
        (["train", "--song", "builtin:nope"], "unknown built-in song"),
        (["train", "--song", str(tmp_path / "x.mid")], "no such file"),
        (["train", "--resume", str(tmp_path)], "not a Robot Drummer run directory"),
        (["train", "--song", "builtin:rock-beat", "--num-envs", "0"], "--num-envs"),
        (["train", "--song", "builtin:rock-beat", "--max-minutes", "0"], "--max-minutes"),
        (["train", "--song", "builtin:rock-beat", "--disable-reward", "bogus"], "unknown term"),
    ]
    if not torch.cuda.is_available():  # on a GPU machine `--device cuda` is no error but a training run
        cuda = ["--device", "cuda", "--iterations", "1", "--run-dir", str(tmp_path / "cuda")]
        cases.append((["train", "--song", "builtin:rock-beat", *cuda], "CUDA"))
    for argv, fragment in cases:
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == 2, argv
        assert len(err.strip().splitlines()) == 1 and fragment in err, (argv, err)
    assert not list(tmp_path.iterdir())
