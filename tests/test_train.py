"""A short PPO run on CPU through the CLI writes a complete run directory; --resume continues it."""

import csv
import json

import pytest
import torch

from robot_drummer.cli import main
from robot_drummer.music.chain import ContactChain
from robot_drummer.runs import latest_checkpoint


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["native", "mjlab"])
def test_train_stopped_by_its_budget_then_resumed(tmp_path, capsys, backend):
    """A run stopped by --max-minutes is a complete run directory, saved although its save interval is not due;
    --resume continues it (on the backend run.json records) with one progress row per iteration; evaluate plays it."""
    run = tmp_path / "run"
    args = ["train", "--song", "builtin:rock-beat", "--num-envs", "8", "--iterations", "50", "--run-dir", str(run)]
    rc = main([*args, "--max-minutes", "0.0001", "--save-interval", "100", "--no-progress", "--backend", backend])
    out = capsys.readouterr().out
    assert rc == 0 and "budget of 0.0001 min reached: stopped after iteration 0" in out
    meta = json.loads((run / "run.json").read_text())
    assert meta["backend"] == backend
    assert meta["song"] == "builtin:rock-beat" and meta["seed"] == 1 and meta["version"]
    assert meta["task"]["num_envs"] == 8 and meta["ppo"]["hidden_dims"] == [128, 64, 32]
    assert ContactChain.load(run / "chain.npz").num_hits == 40
    assert latest_checkpoint(run).name == "model_0.pt"  # saved although the save interval is 100
    assert list(run.glob("events.out.tfevents.*"))
    assert [int(r["iteration"]) for r in csv.DictReader(open(run / "progress.csv"))] == [0]
    assert not list(run.glob("*.tmp"))

    rc = main(["train", "--resume", str(run), "--iterations", "2", "--no-progress"])
    assert rc == 0, capsys.readouterr().err
    assert latest_checkpoint(run).name == "model_2.pt"
    assert [int(r["iteration"]) for r in csv.DictReader(open(run / "progress.csv"))] == [0, 1, 2]
    assert json.loads((run / "run.json").read_text())["backend"] == backend
    assert main(["evaluate", str(run), "--rollouts", "1", "--no-progress"]) == 0
    assert "F1" in capsys.readouterr().out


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


def test_resolve_checkpoint_prefers_the_best_then_the_latest(tmp_path):
    from robot_drummer.runs import BEST_CHECKPOINT, BEST_FILE, resolve_checkpoint

    for name in ("model_0.pt", "model_3.pt"):
        (tmp_path / name).write_bytes(b"")
    assert resolve_checkpoint(tmp_path).name == "model_3.pt"  # no best kept: the latest
    assert resolve_checkpoint(tmp_path, "0").name == "model_0.pt"
    assert resolve_checkpoint(tmp_path, "model_0.pt").name == "model_0.pt"
    with pytest.raises(FileNotFoundError, match="^checkpoint best: no such checkpoint"):
        resolve_checkpoint(tmp_path, "best")
    (tmp_path / BEST_CHECKPOINT).write_bytes(b"")
    assert resolve_checkpoint(tmp_path).name == "model_3.pt"  # a model_best.pt without its best.json is not a best
    (tmp_path / BEST_FILE).write_text(json.dumps({"iterations_trained": 2, "f1": 0.5}))
    assert resolve_checkpoint(tmp_path).name == BEST_CHECKPOINT
    assert resolve_checkpoint(tmp_path, "latest").name == "model_3.pt"
    with pytest.raises(FileNotFoundError, match="has no checkpoint"):
        resolve_checkpoint(tmp_path / "empty")


@pytest.mark.slow
def test_validation_keeps_the_best_full_song_actor(tmp_path, capsys):
    """--eval-every: the residual's actor before PPO plays exactly the planner; model_best.pt is what evaluate plays."""
    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.music.song import load_song
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.runs import read_best

    run = tmp_path / "run"
    argv = ["train", "--song", "builtin:funk-16ths", "--guidance", "residual", "--num-envs", "8", "--iterations", "2"]
    rc = main([*argv, "--eval-every", "1", "--run-dir", str(run), "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0
    planner = score_rollouts(rollout(load_song("builtin:funk-16ths").chain, TaskOptions(), "planner", 1))
    assert f"validation before PPO: full-song F1 {planner['f1']['mean']:.3f}" in out  # zero output = the planner
    rows = list(csv.DictReader(open(run / "progress.csv")))
    evals = [float(r["eval_f1"]) for r in rows]
    assert len(evals) == 2
    best = read_best(run)
    scores = [planner["f1"]["mean"], *evals]
    assert best["f1"] == pytest.approx(max(scores), abs=1e-4)
    # progress.csv rounds eval_f1 to 4 decimals: the best is the first score that ties the max at that precision.
    assert best["iterations_trained"] == next(i for i, f in enumerate(scores) if f >= max(scores) - 1e-4)
    assert "best: " in out and "model_best.pt" in out

    rc = main(["evaluate", str(run), "--rollouts", "1", "--no-progress", "--json", str(tmp_path / "best.json")])
    out = capsys.readouterr().out
    assert rc == 0 and f"checkpoint played: {run}: model_best.pt" in out
    played = json.loads((tmp_path / "best.json").read_text())["runs"][str(run)]
    assert played["checkpoint"] == "model_best.pt" and played["f1"]["mean"] == pytest.approx(best["f1"], abs=1e-9)
    rc = main(["evaluate", str(run), "--rollouts", "1", "--no-progress", "--checkpoint", "latest"])
    assert rc == 0 and f"checkpoint played: {run}: model_1.pt" in capsys.readouterr().out


@pytest.mark.slow
def test_checkpoint_usage_errors(tmp_path_factory, capsys):
    from tests.trained_run import tiny_run  # train() with eval_every=0 and no validation: no best kept

    run = tiny_run(tmp_path_factory)
    assert json.loads((run / "run.json").read_text())["eval_every"] == 0  # what the run did, not the default
    for argv, fragment in [
        (["evaluate", str(run), "--checkpoint", "best"], "--checkpoint best: no such checkpoint"),
        (["evaluate", str(run), "--checkpoint", "9"], "--checkpoint 9: no such checkpoint"),
        (["evaluate", "--policy", "planner", "--song", "builtin:rock-beat", "--checkpoint", "1"], "--policy has none"),
        (["train", "--song", "builtin:rock-beat", "--eval-every", "-1"], "--eval-every"),
    ]:
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == 2 and len(err.strip().splitlines()) == 1 and fragment in err, (argv, err)


@pytest.mark.slow
def test_critic_warmup_freezes_the_actor_for_its_iterations(tmp_path):
    """PPOOptions.critic_warmup = 2: iterations 0 and 1 change only the critic, iteration 2 the actor too."""
    from robot_drummer.music.song import load_song
    from robot_drummer.options.ppo import PPOOptions
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.runs import new_run_config
    from robot_drummer.train import train

    cfg = new_run_config("builtin:rock-beat", TaskOptions(num_envs=4), PPOOptions(save_interval=1, critic_warmup=2))
    train(cfg, load_song("builtin:rock-beat").chain, tmp_path, 3, progress=False)
    ckpt = [torch.load(tmp_path / f"model_{i}.pt", map_location="cpu", weights_only=False) for i in range(3)]

    def changed(model: str, i: int) -> bool:  # learned parameters (not the observation normalizer's statistics)
        a, b = ckpt[i][f"{model}_state_dict"], ckpt[i + 1][f"{model}_state_dict"]
        return any(not torch.equal(a[k], b[k]) for k in a if "normalizer" not in k)

    assert not changed("actor", 0) and changed("critic", 0)
    assert changed("actor", 1)


def test_songs_are_read_at_the_tasks_control_rate_and_a_chain_at_another_is_refused_before_writing(tmp_path):
    """--decimation sets the control rate: the CLI reads the song at it; train() refuses a chain at another
    rate with a UsageError naming decimation, before it writes anything into the run directory."""
    from robot_drummer.cli import prepare
    from robot_drummer.errors import UsageError
    from robot_drummer.music.song import load_song
    from robot_drummer.runs import new_run_config
    from robot_drummer.train import train

    run = tmp_path / "run"
    cmd = prepare(["train", "--song", "builtin:rock-beat", "--decimation", "2", "--run-dir", str(run)])
    assert cmd.cfg.task.fps == 100.0 and [c.fps for c in cmd.chains] == [100.0]
    assert not run.exists()
    cfg = new_run_config("builtin:rock-beat", changes={"task.decimation": 2, "eval_every": 0})
    with pytest.raises(UsageError, match="runs the policy at 100 Hz .* chain is at 50 Hz") as bad:
        train(cfg, load_song("builtin:rock-beat").chain, run, 1, progress=False)
    assert bad.value.setting == "decimation"
    assert not run.exists()
