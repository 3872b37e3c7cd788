"""The command line as a shell sees it: one-line errors with exit 2, a quiet CPU run, quiet closed pipes.

One subprocess test holds the stderr/exit-status contract of the installed script; the bad inputs of
every simulator command are checked in-process (``main([...])``), as the other CLI tests do.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from robot_drummer.cli import main
from robot_drummer.cli.common import cuda_driver_present
from robot_drummer.console import CUDA_DRIVER_WARNING, EXIT_BROKEN_PIPE, filter_fd

CLI = str(Path(sys.executable).with_name("robot-drummer"))


def _run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([CLI, *args], capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


@pytest.mark.slow
def test_the_script_prints_one_error_line_and_a_quiet_cpu_run():
    bad = _run("train", "--song", "builtin:rock-beat", "--num-envs", "-3")
    assert bad.returncode == 2 and bad.stdout == "", bad.stderr
    assert bad.stderr == "robot-drummer: error: --num-envs must be positive\n"
    good = _run("evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "1", "--no-progress")
    assert good.returncode == 0, good.stderr
    assert "policy:zero" in good.stdout
    assert good.stderr == ""  # no "Warp CUDA warning: Could not find or load the NVIDIA CUDA driver"


def test_bad_input_is_one_stderr_line_and_exit_2_for_every_simulator_command(tmp_path, capsys):
    cases = [
        (["train", "--song", "builtin:nope"], "unknown built-in song"),
        (["train", "--song", "builtin:rock-beat", "--lookahead", "-1"], "--lookahead must be >= 0"),
        (["train", "--song", "builtin:rock-beat", "--restrike-weight", "x"], "invalid float value"),
        (["train", "--song", "builtin:rock-beat", "--lr", "0"], "--lr must be positive"),
        (["train", "--song", "builtin:rock-beat", "--disable-reward", "bogus"], "--disable-reward bogus"),
        (["train", "--resume", str(tmp_path / "missing-run")], "not a Robot Drummer run directory"),
        # A resumed run keeps its run.json: a setting flag would be ignored, so it is refused.
        (["train", "--resume", str(tmp_path / "run"), "--lr", "1e-4"], "give no setting flags (got --lr)"),
        (
            ["train", "--resume", str(tmp_path / "run"), "--song", "builtin:rock-beat", "--preset", "fast"],
            "(got --song --preset)",
        ),
        (["evaluate", str(tmp_path / "missing-run")], "not a Robot Drummer run directory"),
        (["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "0"], "--rollouts must be"),
        (["play", "--policy", "zero"], "needs --song"),
        (["export", str(tmp_path)], "not a Robot Drummer run directory"),
        (["view", "--policy", "planner"], "needs --song"),
        (["view", str(tmp_path / "nonexistent")], "not a Robot Drummer run directory"),
        (["bench", "--steps", "0"], "must be >= 1"),
        (["evaluate", "--policy", "generalist"], "needs --song"),
        (["play", "--policy", "generalist", "--song", "builtin:nope"], "unknown built-in song"),
        (["export", "--policy", "generalist", "--checkpoint", "1"], "--policy has none"),
        (["export"], "give RUN_DIR or --policy generalist"),
        (["generalist"], "needs --gmd DIR"),
        (["generalist", "--gmd", str(tmp_path / "nope")], "no Groove MIDI Dataset here"),
        (["generalist", "--gmd", str(tmp_path), "--max-seconds", "1"], "--max-seconds must be more than"),
        (["generalist", "--gmd", str(tmp_path), "--rollouts", "0"], "--rollouts must be >= 1"),
        (["generalist", "--resume", str(tmp_path / "run")], "not a generalist run to resume"),
        (["generalist", "--resume", str(tmp_path / "run"), "--epochs", "3"], "give none (got --epochs)"),
        (
            ["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--perturb", "robustness"]
            + ["--backend", "mjlab"],
            "--perturb perturbed worlds are simulated on the native backend",
        ),
        (["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--perturb", "bogus"], "invalid choice"),
        (["bench", "--ppo-iterations", "-1"], "--ppo-iterations must be >= 0"),
        (["bench", "--rollout", "--backend", "mjlab"], "--rollout benchmarks the native play env"),
        (["bench", "--device", "cuda", "--backend", "native"], "native backend runs on the CPU"),
        (["train", "--song", "builtin:rock-beat", "--device", "cuda", "--backend", "native"], "runs on the CPU"),
        (["train", "--song", "builtin:rock-beat", "--backend", "warp"], "invalid choice"),
        (["train", "--song", "builtin:rock-beat", "--randomize", "-1"], "--randomize must be >= 0"),
        (["train", "--song", "builtin:rock-beat", "--guide-edge-margin", "-1"], "--guide-edge-margin must be >= 0"),
        # One default per flag: the guide's planner is train's --guide-*, --planner-* the standalone planner's.
        (["train", "--song", "builtin:rock-beat", "--planner-timing", "best"], "is --guide-timing on train"),
        # The standalone planner's flags with another policy would be ignored: refused.
        (
            ["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--planner-timing", "open-loop"],
            "--planner-timing: sets the standalone planner (--policy planner); --policy zero plays without it",
        ),
        (
            ["play", "--policy", "generalist", "--song", "builtin:rock-beat", "--no-planner-dynamics"],
            "--no-planner-dynamics: sets the standalone planner (--policy planner); --policy generalist plays",
        ),
        # One backend check, one message, whichever command asks.
        (
            ["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--device", "cuda", "--backend", "native"],
            "--backend the native backend runs on the CPU, not cuda (use the mjlab backend)",
        ),
        (
            ["train", "--song", "builtin:rock-beat", "--observe-velocity", "--observation", "phase"],
            "--observe-velocity target velocities are shown with the contact goals",
        ),
        (
            ["train", "--song", "builtin:rock-beat", "--randomize", "1", "--randomize-latency", "-1"],
            "--randomize-latency must be >= 0",
        ),
    ]
    if not cuda_driver_present():  # on a GPU machine --device cuda is no error but a training run
        cases.append((["train", "--song", "builtin:rock-beat", "--device", "cuda"], "--device cuda: no CUDA GPU"))
    for argv, fragment in cases:
        assert main(argv) == 2, argv
        out, err = capsys.readouterr()
        lines = err.strip().splitlines()
        assert len(lines) == 1 and fragment in lines[0] and lines[0].startswith("robot-drummer"), (argv, lines)
        assert out == "", (argv, out)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv", [["songs", "--export", "{tmp}"], ["analyze", "--json", "builtin:rock-beat"], ["songs"]]
)
def test_closed_stdout_exits_quietly(argv, tmp_path):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    p = subprocess.Popen([CLI, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # the reader is gone before the first write: every write fails
    err = p.stderr.read().decode()
    rc = p.wait(timeout=120)
    assert rc in (0, EXIT_BROKEN_PIPE), err
    assert err == "", err


def test_songs_export_piped_into_head(tmp_path):
    p = subprocess.run(
        f"set -o pipefail; '{CLI}' songs --export '{tmp_path}' | head -2",
        shell=True,
        executable="/bin/bash",
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode in (0, EXIT_BROKEN_PIPE), p.stderr
    assert p.stderr == "" and len(p.stdout.splitlines()) == 2


def test_filter_fd_drops_only_the_cuda_line(capfd):
    import os

    with filter_fd(2):
        os.write(2, f"Warp CUDA warning: {CUDA_DRIVER_WARNING}. GPU execution will not be available.\n".encode())
        os.write(2, b"something else\n")
    assert capfd.readouterr().err == "something else\n"
