"""A randomized run is validated in every world of the robustness suite and keeps its most robust checkpoint.

:func:`robust_score` is the documented selection score (known values); a play env in several worlds plays
each as a play env of that world alone would; the validation keeps the checkpoint whose robust score peaks,
never one below the nominal floor its first validation (the guide's) set; ``train --randomize`` writes every
world's F1 into progress.csv.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from robot_drummer.evaluate.validation import NOMINAL_SLACK, FullSongValidation, column, robust_score
from robot_drummer.options.perturb import Perturbation, suite
from robot_drummer.options.task import TaskOptions


def test_robust_score_is_the_mean_over_worlds_above_the_nominal_floor():
    assert robust_score({"nominal": 0.8}, floor=0.9) == 0.8  # one world: its F1, whatever the floor
    assert robust_score({"nominal": 0.1, "a": 0.9}, floor=None) == pytest.approx(0.5)  # a run from scratch: none
    worlds = {"nominal": 1.0, "a": 0.5, "b": 0.9}
    assert robust_score(worlds, floor=0.98) == pytest.approx(0.8)
    assert robust_score({**worlds, "nominal": 0.97}, floor=0.98) == pytest.approx(-0.03)  # below: nominal − 1
    # Every checkpoint above the floor beats every one below it, and below it the better nominal wins.
    above = robust_score({"nominal": 0.98, "a": 0.0, "b": 0.0}, floor=0.98)
    below = [robust_score({"nominal": n, "a": 1.0, "b": 1.0}, floor=0.98) for n in (0.5, 0.97)]
    assert above > below[1] > below[0]
    assert NOMINAL_SLACK == 0.02


class _Runner:
    """What the validation uses of rsl_rl's runner: the policy, and save() (records the iteration)."""

    def __init__(self):
        self.saved: list[str] = []
        self.iteration = 0
        self.alg = type("Alg", (), {"get_policy": lambda _: None})()

    def save(self, path: str) -> None:
        Path(path).write_text(str(self.iteration))
        self.saved.append(path)


def _scripted(validation: FullSongValidation, script: list[dict[str, float]]) -> None:
    """Make each call of validation.score return the next per-world F1s of the script (one song)."""
    calls = iter(script)

    def score(actor):
        f1 = next(calls)
        return [
            {w: {"f1": f1[w], "precision": f1[w], "recall": f1[w], "onset_f1": f1[w]} for w, _ in validation.worlds}
        ]

    validation.score = score  # ty: ignore[invalid-assignment]


def test_the_checkpoint_whose_robust_score_peaks_is_kept_and_the_guide_only_if_most_robust(tmp_path):
    worlds = [("nominal", Perturbation()), ("weak", Perturbation(actuator_strength=0.85)), ("all", Perturbation())]
    v = FullSongValidation([], TaskOptions(), tmp_path, worlds=worlds)
    assert v.columns == ("eval_f1[nominal]", "eval_f1[weak]", "eval_f1[all]", "eval_score")
    script = [
        {"nominal": 1.0, "weak": 0.7, "all": 0.7},  # iteration 0: the guide, nominally perfect, brittle
        {"nominal": 1.0, "weak": 0.99, "all": 0.95},  # 25: as good nominally, robust: kept
        {"nominal": 0.95, "weak": 1.0, "all": 1.0},  # 50: more robust, but 0.05 below the guide's nominal
        {"nominal": 0.99, "weak": 0.9, "all": 0.9},  # 75: within the slack, less robust
    ]
    _scripted(v, script)
    runner = _Runner()
    for it, want in zip((0, 25, 50, 75), script, strict=True):
        runner.iteration = it
        assert v(runner, it, wall_s=float(it)) == want["nominal"]  # eval_f1: the nominal world's
        assert v.last_columns[column("weak")] == want["weak"]
    best = json.loads((tmp_path / "best.json").read_text())
    assert (tmp_path / "model_best.pt").read_text() == "25" and best["iterations_trained"] == 25
    assert best["f1"] == 1.0 and best["floor"] == pytest.approx(0.98)
    assert best["score"] == pytest.approx((1.0 + 0.99 + 0.95) / 3)
    assert best["worlds"] == script[1]
    assert v.last_columns["eval_score"] == pytest.approx(0.93)

    # Resumed, the validation goes on from the kept score and the run's floor (not a new first validation).
    again = FullSongValidation([], TaskOptions(), tmp_path, worlds=worlds)
    _scripted(again, [{"nominal": 0.97, "weak": 1.0, "all": 1.0}, {"nominal": 1.0, "weak": 1.0, "all": 1.0}])
    runner.iteration = 100
    again(runner, 100, 100.0)
    assert (tmp_path / "model_best.pt").read_text() == "25"  # below the floor 0.98
    runner.iteration = 125
    again(runner, 125, 125.0)
    assert (tmp_path / "model_best.pt").read_text() == "125"


def test_in_the_nominal_world_alone_a_tie_keeps_the_earlier_checkpoint(tmp_path):
    v = FullSongValidation([], TaskOptions(), tmp_path)
    assert v.columns == ()
    _scripted(v, [{"nominal": 1.0}, {"nominal": 1.0}])
    runner = _Runner()
    for it in (0, 25):
        runner.iteration = it
        v(runner, it, 0.0)
        assert v.last_columns == {}
    assert (tmp_path / "model_best.pt").read_text() == "0"


def test_a_randomized_run_is_validated_in_the_robustness_suite():
    from robot_drummer.runs import new_run_config

    plain = new_run_config("builtin:rock-beat", TaskOptions(), eval_every=25)
    randomized = new_run_config("builtin:rock-beat", TaskOptions(randomize=1.0), eval_every=25)
    assert FullSongValidation.for_run(plain, [], "/tmp/x").worlds == [("nominal", Perturbation())]
    assert FullSongValidation.for_run(randomized, [], "/tmp/x").worlds == list(suite("robustness"))
    assert not FullSongValidation.for_run(randomized, [], "/tmp/x").guided  # pure PPO: no guide, no floor
    residual = new_run_config("builtin:rock-beat", TaskOptions(randomize=1.0, guidance="residual"), eval_every=25)
    assert FullSongValidation.for_run(residual, [], "/tmp/x").guided
    assert FullSongValidation.for_run(new_run_config("builtin:rock-beat", TaskOptions(), eval_every=0), [], "x") is None


@pytest.mark.slow
def test_a_play_env_in_several_worlds_plays_each_as_that_world_alone():
    from robot_drummer.evaluate.rollout import make_play_env
    from robot_drummer.music.song import load_song

    chain = load_song("builtin:rock-beat").chain
    task = TaskOptions()
    worlds = [
        Perturbation(),
        Perturbation(actuator_strength=0.85),
        Perturbation(action_latency=1),
        Perturbation(kit_shift_m=0.015),
        Perturbation(stick_mass=1.3, joint_damping=2.0),
        Perturbation(observation_noise=0.01),
        dict(suite("robustness"))["all together"],
    ]
    multi = make_play_env(chain, task, len(worlds), "native", seed=3, worlds=worlds)
    alone = [make_play_env(chain, task, 1, "native", seed=3, perturbation=w) for w in worlds]
    try:
        obs = [multi.reset(), *(e.reset() for e in alone)]
        for t in range(60):
            a = torch.full((1, 15), 0.4 * math.sin(t / 4.0))
            obs = [multi.step(a.expand(len(worlds), 15)), *(e.step(a) for e in alone)]
            for w in range(len(worlds)):
                np.testing.assert_allclose(obs[0]["actor"][w].numpy(), obs[1 + w]["actor"][0].numpy(), atol=1e-5)
        assert not np.allclose(obs[0]["actor"][0].numpy(), obs[0]["actor"][1].numpy(), atol=1e-3)
    finally:
        for e in (multi, *alone):
            e.close()


@pytest.mark.slow
def test_train_with_randomize_writes_every_worlds_validation_and_keeps_the_most_robust(tmp_path):
    from robot_drummer.cli import main

    run = tmp_path / "run"
    argv = ["train", "--song", "builtin:rock-beat", "--num-envs", "8", "--iterations", "2", "--eval-every", "1"]
    assert main([*argv, "--randomize", "1", "--run-dir", str(run), "--no-progress"]) == 0
    with open(run / "progress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    names = [name for name, _ in suite("robustness")]
    assert [c for c in rows[0] if c.startswith("eval_f1[")] == [column(n) for n in names]
    for r in rows:  # validated after each iteration: every world's F1, the nominal one also as eval_f1
        assert r["eval_f1"] == r[column("nominal")] and all(r[column(n)] != "" for n in names)
        f1 = {n: float(r[column(n)]) for n in names}
        assert 0 <= min(f1.values()) and max(f1.values()) <= 1
    best = json.loads((run / "best.json").read_text())
    assert set(best["worlds"]) == set(names) and "floor" in best and "score" in best
    scores = [float(r["eval_score"]) for r in rows]
    assert best["score"] >= max(scores) - 1e-4  # the kept one is the best (the first validation, before PPO, too)
