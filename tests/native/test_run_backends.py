"""A trained run scores the same on both backends (CLI); the hit detector's step form equals its substep form."""

import json

import numpy as np
import pytest
import torch

from robot_drummer.cli import main
from robot_drummer.functional.hits import hit_control_step, hit_substep, new_hit_state


@pytest.fixture(scope="module")
def residual_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("run") / "residual"
    argv = ["train", "--song", "builtin:rock-beat", "--num-envs", "4", "--iterations", "1", "--guidance", "residual"]
    assert main([*argv, "--run-dir", str(run), "--no-progress"]) == 0
    return run


@pytest.mark.slow
def test_trained_run_scores_alike_on_native_and_mjlab(residual_run, tmp_path, capsys):
    scores = {}
    for backend in ("native", "mjlab"):
        out = tmp_path / f"{backend}.json"
        argv = [
            "evaluate",
            str(residual_run),
            "--rollouts",
            "2",
            "--backend",
            backend,
            "--json",
            str(out),
            "--no-progress",
        ]
        assert main(argv) == 0
        assert f"simulated on the {backend} backend" in capsys.readouterr().out
        rep = json.loads(out.read_text())
        (run,) = rep["runs"].values()
        assert run["backend"] == backend
        scores[backend] = rep["f1"]["mean"]
    # A residual policy after one iteration still plays roughly the planner: a real score to compare.
    assert scores["native"] > 0.2, scores
    assert abs(scores["native"] - scores["mjlab"]) <= 0.02, scores


@pytest.mark.slow
def test_native_is_the_cpu_default_and_refuses_cuda(residual_run, capsys):
    assert main(["evaluate", str(residual_run), "--rollouts", "1", "--no-progress"]) == 0
    assert "native backend" in capsys.readouterr().out
    rc = main(["evaluate", str(residual_run), "--backend", "native", "--device", "cuda"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1


def test_hit_control_step_equals_the_substep_loop():
    rng = np.random.default_rng(0)
    for trial in range(200):
        k, b = 4, 3
        touching = rng.random((k, b, 2, 6)) < (0.0 if trial % 4 == 0 else 0.3)
        force = rng.uniform(0, 12, (k, b, 2, 6))
        start = new_hit_state(b, None)
        start.engaged = rng.random((b, 2, 6)) < 0.2
        start.substep = 4
        fast = hit_control_step(start, touching, force, 5.0, 4)
        slow = start
        for i in range(k):
            slow = hit_substep(slow, touching[i], force[i], 5.0, 4)
        for a, c in (
            (fast.engaged, slow.engaged),
            (fast.hits, slow.hits),
            (fast.peak, slow.peak),
            (fast.onset, slow.onset),
        ):
            np.testing.assert_array_equal(a, c)
        assert fast.substep == slow.substep
    # torch tensors go through the same functions
    t = hit_control_step(
        new_hit_state(1, "cpu"), torch.ones(4, 1, 2, 6, dtype=torch.bool), torch.full((4, 1, 2, 6), 9.0), 5.0, 4
    )
    assert t.hits.all() and (t.onset == 0).all()


@pytest.mark.slow
def test_run_directory_of_the_first_format_still_evaluates(residual_run, tmp_path, capsys):
    """The first run.json format had no format_version field: the loader upgrades such files."""
    import shutil

    old = tmp_path / "old"
    shutil.copytree(residual_run, old)
    meta = json.loads((old / "run.json").read_text())
    del meta["format_version"]
    (old / "run.json").write_text(json.dumps(meta))
    assert main(["evaluate", str(old), "--rollouts", "1", "--no-progress"]) == 0
    assert "F1" in capsys.readouterr().out
    meta["format_version"] = 99
    (old / "run.json").write_text(json.dumps(meta))
    assert main(["evaluate", str(old), "--rollouts", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "format_version 99" in err[0]


def test_upgrade_run_json_keeps_old_runs_on_the_planner_they_were_trained_with():
    from robot_drummer.runs import FORMAT_VERSION, upgrade_run_json

    old = {"song": "builtin:rock-beat", "task": {"guidance": "residual"}, "ppo": {}}
    new = upgrade_run_json(old)
    assert new["format_version"] == FORMAT_VERSION
    blind = {"edge_margin": 0, "dynamics": False}  # the planner of those runs: no edge margin, one intensity
    assert new["task"]["planner"] == {"timing": "open-loop", **blind} and "planner" not in old["task"]
    current = {"format_version": 3, "task": {"planner_timing": "best"}}
    assert upgrade_run_json(current)["task"]["planner"] == {"timing": "best", **blind}
