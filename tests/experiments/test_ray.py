"""A 2-job grid through Ray: a local cluster started by the test, the CLI connecting to it with --address."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason="Ray is the optional extra robot-drummer[ray] (make test installs it)")

CLI = str(Path(sys.executable).with_name("robot-drummer"))
SPEC = """
name = "ray-grid"
songs = ["builtin:funk-16ths", "builtin:five-four"]
[budgets.smoke]
num_envs = 8
iterations = 2
seeds = [1]
rollouts = 1
save_interval = 1
[budgets.cpu]
num_envs = 128
iterations = 400
seeds = [1]
rollouts = 20
save_interval = 25
[budgets.paper]
num_envs = 8192
iterations = 1500
seeds = [1]
rollouts = 20
save_interval = 50
[variants.full]
"""


@pytest.fixture
def cluster(tmp_path):
    # Ray keeps its sockets and logs under _temp_dir; a short path stays under the socket-path limit.
    temp = Path("/tmp") / f"rd-ray-{tmp_path.name[-20:]}"
    ray.init(num_cpus=2, include_dashboard=False, _temp_dir=str(temp), log_to_driver=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()
        subprocess.run(["rm", "-rf", str(temp)], check=False)


@pytest.mark.slow
def test_two_job_grid_on_a_local_ray_cluster(cluster, tmp_path):
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC)
    exp = tmp_path / "exp"
    argv = [CLI, "experiment", str(spec), "--budget", "smoke", "--out", str(exp), "--launcher", "ray"]
    proc = subprocess.Popen(
        [*argv, "--address", cluster],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
    )
    try:
        out, err = proc.communicate(timeout=900)  # a hang guard: 37 s idle, over 300 s beside a 2-core benchmark
    finally:
        proc.kill()
    p = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "all 2 jobs done" in p.stdout
    for job in ("funk-16ths__full__seed1", "five-four__full__seed1"):
        rec = json.loads((exp / "jobs" / job / "job.json").read_text())
        assert rec["status"] == "done" and rec["iterations"] == 2, rec
        assert rec["attempts"][0]["pid"] != proc.pid  # trained in a Ray worker, not in the CLI process
        ev = json.loads((exp / "jobs" / job / "eval.json").read_text())
        assert list(ev["songs"]) == rec["songs"]
        assert (exp / "jobs" / job / "model_1.pt").is_file()
