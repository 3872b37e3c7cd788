"""Planner-guided training modes train on CPU and give checkpoints that evaluate and play accept."""

import json

import pytest

from robot_drummer.cli import main
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.song import load_song
from tests.helpers import check_eval_report, check_play_summary, make_midi, zero_policy_output

NOTES = [(38 if i % 2 else 42, 0.2 + 0.2 * i, 100) for i in range(7)]
NUM_TARGETS = 7  # one drum per note, no two at once


@pytest.fixture(scope="module")
def song(tmp_path_factory):
    return make_midi(tmp_path_factory.mktemp("song") / "short.mid", [NOTES])


@pytest.mark.slow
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
    assert meta["task"]["guidance"] == guidance and "warm_start" not in meta
    if guidance == "warm-start":
        assert "behaviour-cloned the planner" in out
    assert (run / "model_0.pt").is_file()
    rep = tmp_path / "eval.json"
    assert main(["evaluate", str(run), "--rollouts", "1", "--json", str(rep)]) == 0
    scores = check_eval_report(json.loads(rep.read_text()), str(run), NUM_TARGETS)
    capsys.readouterr()
    assert main(["play", str(run), "--midi", "--out", str(tmp_path / "play"), "--no-progress"]) == 0
    assert (tmp_path / "play" / "performance.mid").is_file()
    hits = json.loads((tmp_path / "play" / "hits.json").read_text())["hits"]
    counts = check_play_summary(capsys.readouterr().out, hits, ContactChain.load(run / "chain.npz").num_steps)
    # play and a one-rollout evaluate run the same deterministic rollout.
    assert counts == tuple(scores["per_rollout"][0][k] for k in ("tp", "fp", "fn"))

    if guidance == "residual":
        # With its correction zeroed the residual policy is the planner: the very same strikes.
        zero_policy_output(run)
        assert main(["play", str(run), "--midi", "--out", str(tmp_path / "zeroed"), "--no-progress"]) == 0
        argv = ["play", "--policy", "planner", "--song", str(song), "--midi", "--out", str(tmp_path / "planner")]
        argv += ["--planner-timing", "open-loop"]  # the planner that guided the run
        assert main([*argv, "--no-progress"]) == 0
        zeroed, planned = (json.loads((tmp_path / d / "hits.json").read_text())["hits"] for d in ("zeroed", "planner"))
        assert zeroed == planned and planned


def test_play_planner_policy(song, tmp_path, capsys):
    out = tmp_path / "planner"
    assert (
        main(
            ["play", "--policy", "planner", "--song", str(song), "--midi", "--plot", "--out", str(out), "--no-progress"]
        )
        == 0
    )
    assert sorted(p.name for p in out.iterdir()) == ["drumroll.png", "hits.json", "performance.mid"]
    hits = json.loads((out / "hits.json").read_text())["hits"]
    num_steps = load_song(str(song)).chain.num_steps
    tp, fp, fn = check_play_summary(capsys.readouterr().out, hits, num_steps)
    assert tp + fn == NUM_TARGETS


@pytest.mark.slow
def test_planner_state_init_run_and_zero_initial_residual(song, tmp_path, capsys):
    """train --planner-state-init is recorded in run.json; the residual actor's first actions are 0."""
    import torch
    from tensordict import TensorDict

    from robot_drummer import runs

    run = tmp_path / "psi"
    argv = ["train", "--song", str(song), "--num-envs", "4", "--iterations", "1", "--guidance", "residual"]
    argv += ["--guide-timing", "best", "--planner-state-init", "--run-dir", str(run), "--no-progress"]
    assert main(argv) == 0, capsys.readouterr().out
    cfg, chain = runs.load_run(run)
    assert cfg.task.planner_state_init and cfg.task.planner.timing == "best" and cfg.ppo.zero_init_mean
    assert main(["evaluate", str(run), "--rollouts", "1", "--json", str(tmp_path / "e.json")]) == 0

    env = runs.make_env(chain, cfg.task, "cpu")
    try:
        actor = runs.make_runner(env, cfg, tmp_path / "fresh", 1).alg.get_policy()
        obs = env.get_observations()
        mean = actor(TensorDict({"actor": obs["actor"]}, batch_size=[obs.batch_size[0]]))
        assert torch.count_nonzero(mean) == 0
    finally:
        env.close()
