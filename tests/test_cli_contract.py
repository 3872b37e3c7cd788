"""The command line as a shell sees it (subprocesses): quiet CPU runs, one-line errors, quiet closed pipes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from robot_drummer.console import CUDA_DRIVER_WARNING, EXIT_BROKEN_PIPE, filter_fd

CLI = str(Path(sys.executable).with_name("robot-drummer"))


def _run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([CLI, *args], capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def test_cpu_evaluate_prints_no_cuda_warning():
    p = _run("evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "1", "--no-progress")
    assert p.returncode == 0, p.stderr
    assert "policy:zero" in p.stdout
    assert p.stderr == ""  # no "Warp CUDA warning: Could not find or load the NVIDIA CUDA driver"


def test_bad_input_is_one_stderr_line_and_exit_2_for_every_simulator_command(tmp_path):
    cuda = not torch.cuda.is_available()  # on a GPU machine --device cuda is no error but a training run
    cases = [
        (["train", "--song", "builtin:rock-beat", "--device", "cuda"], "no CUDA GPU")
        if cuda
        else (["train", "--song", "builtin:nope"], "unknown built-in song"),
        (["evaluate", str(tmp_path / "missing-run")], "not a Robot Drummer run directory"),
        (["play", "--policy", "zero"], "needs --song"),
        (["export", str(tmp_path)], "not a Robot Drummer run directory"),
        (["view", "--policy", "planner"], "needs --song"),
    ]
    for argv, fragment in cases:
        p = _run(*argv)
        assert p.returncode == 2, (argv, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and fragment in lines[0] and lines[0].startswith("robot-drummer: error:"), (argv, lines)
        assert "CUDA driver" not in p.stderr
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
