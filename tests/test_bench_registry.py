"""`robot-drummer bench` output and mjlab's view of the registered task."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from robot_drummer.cli import main


@pytest.mark.slow
def test_bench_json(capsys):
    """The CPU default is the native backend; each row: env-only and PPO training env-steps/s beside the raw rate."""
    rc = main(["bench", "--num-envs", "2", "--steps", "2", "--ppo-iterations", "1", "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    (row,) = json.loads(out)
    assert set(row) == {
        "backend",
        "num_envs",
        "env_steps_per_s",
        "raw_mj_env_steps_per_s",
        "ratio",
        "train_env_steps_per_s",
        "train_ratio",
    }
    assert row["backend"] == "native" and row["num_envs"] == 2
    assert row["env_steps_per_s"] > 0 and row["raw_mj_env_steps_per_s"] > 0 and row["train_env_steps_per_s"] > 0
    assert abs(row["ratio"] - row["env_steps_per_s"] / row["raw_mj_env_steps_per_s"]) < 0.01
    assert abs(row["train_ratio"] - row["train_env_steps_per_s"] / row["raw_mj_env_steps_per_s"]) < 0.01
    assert row["train_env_steps_per_s"] < row["env_steps_per_s"]  # the updates take time too


def test_bench_env_only_on_mjlab(capsys):
    assert main(["bench", "--backend", "mjlab", "--num-envs", "2", "--steps", "2", "--ppo-iterations", "0"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].split("|")[0].strip() == "backend" and lines[1].split("|")[0].strip() == "mjlab"
    assert lines[1].split("|")[3].strip() == "-"  # no PPO column


@pytest.mark.slow
def test_mjlab_list_envs_shows_the_task():
    exe = Path(sys.executable).parent / "list-envs"
    p = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300)
    # (mjlab's list-envs exits with the number of tasks it listed, not 0.)
    assert "RobotDrummer-G1-v0" in p.stdout
    assert "Failed to load task package" not in p.stderr


@pytest.mark.slow
def test_bench_rollout_json_reports_native_rate_and_raw_rate(capsys):
    rc = main(["bench", "--rollout", "--num-rollouts", "1", "3", "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    rows = json.loads(out)
    assert [r["num_rollouts"] for r in rows] == [1, 3]
    for r in rows:
        assert set(r) == {"num_rollouts", "threads", "rollout_env_steps_per_s", "raw_mj_env_steps_per_s", "ratio"}
        assert r["rollout_env_steps_per_s"] > 0 and r["raw_mj_env_steps_per_s"] > 0
        assert abs(r["ratio"] - r["rollout_env_steps_per_s"] / r["raw_mj_env_steps_per_s"]) < 0.01
    assert rows[0]["threads"] == 1
