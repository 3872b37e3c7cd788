"""Checking a command's arguments imports no simulator: ``--help`` and bad input answer at once.

One fresh interpreter parses and checks every command's arguments — good ones and bad ones
(bad numbers, a missing song, a directory that is not a run, …) — with
:func:`robot_drummer.cli.prepare`, the first half of ``main``, and reports which of torch,
mjlab, warp, mujoco_warp and mujoco got imported: none may be. Before any song or run is
read (``--help``, bad numbers, a missing file), not even numpy or the MIDI libraries load.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "mjlab", "warp", "mujoco_warp", "mujoco")

SCRIPT = r"""
import contextlib, io, json, sys
from pathlib import Path

from robot_drummer.cli import prepare
from robot_drummer.errors import UsageError

tmp = Path(sys.argv[1])
run = tmp / "run"
spec = sys.argv[2]
good = [
    ["songs"],
    ["analyze", "builtin:rock-beat", "--json"],
    ["train", "--song", "builtin:rock-beat", "--run-dir", str(tmp / "new"), "--lookahead", "0.3",
     "--restrike-weight", "-0.5", "--guidance", "residual", "--lr", "1e-3", "--no-decomposition"],
    ["train", "--resume", str(run)],
    ["evaluate", str(run), "--rollouts", "2"],
    ["evaluate", "--policy", "planner", "--song", "builtin:rock-beat"],
    ["play", str(run), "--song", "builtin:rock-beat"],
    ["play", "--policy", "zero", "--song", "builtin:rock-beat", "--out", str(tmp / "out")],
    ["export", str(run), "--checkpoint", "3"],
    ["view", str(run)],
    ["view", "--policy", "planner", "--song", "builtin:rock-beat"],
    ["experiment", spec, "--budget", "smoke", "--dry-run", "--out", str(tmp / "exp")],
    ["bench", "--num-envs", "4"],
]
bad = [
    ["songs", "--export", str(tmp / "file")],
    ["analyze", "builtin:rock-beat", "--fps", "0"],
    ["train", "--help"],
    ["train", "--song", "builtin:rock-beat", "--num-envs", "-3"],
    ["train", "--song", str(tmp / "missing.mid")],
    ["train", "--song", "builtin:rock-beat", "--observation", "pixels"],
    ["train", "--resume", str(tmp)],
    ["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "0"],
    ["evaluate", str(run), "--checkpoint", "99"],
    ["play", "--policy", "zero"],
    ["export", str(tmp / "file")],
    ["view", "/nonexistent"],
    ["view", str(run), "--song", "builtin:five-four"],
    ["view", "--policy", "zero", "--song", "builtin:rock-beat", "--viewer", "native"],  # no display
    ["experiment", str(tmp / "missing.toml")],
    ["report", str(tmp / "missing")],
    ["bench", "--steps", "0"],
]
light = [["--help"], *[[c, "--help"] for c in ("songs", "analyze", "train", "evaluate", "play", "export",
          "view", "experiment", "report", "bench")],
         ["train", "--song", "builtin:rock-beat", "--num-envs", "-3"], ["train", "--song", str(tmp / "missing.mid")],
         ["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "0"],
         ["evaluate", "--policy", "zero", "--song", str(tmp / "missing.mid")],
         ["export", str(tmp)], ["view", "/nonexistent"], ["bench", "--steps", "0"]]
outcome = {}
for argv in light + good + bad:
    if argv is good[0]:
        data_libraries = [m for m in ("numpy", "mido", "pretty_midi") if m in sys.modules]
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        try:
            prepare(argv)
            outcome[" ".join(argv)] = "ok"
        except UsageError as exc:
            outcome[" ".join(argv)] = f"usage error: {exc}"
        except SystemExit as exc:
            outcome[" ".join(argv)] = f"exit {exc.code}"
print(json.dumps({"good": [" ".join(a) for a in good], "outcome": outcome, "data_libraries": data_libraries,
                  "heavy": [m for m in HEAVY if m in sys.modules]}))
"""


def test_checking_every_command_imports_no_simulator(tmp_path):
    from robot_drummer.music.song import load_song
    from robot_drummer.runs import RunConfig

    run = tmp_path / "run"  # a run directory as train writes it (the checkpoint's content is not read)
    run.mkdir()
    (run / "run.json").write_text(json.dumps(RunConfig(song="builtin:rock-beat").to_json()))
    load_song("builtin:rock-beat").chain.save(run / "chain.npz")
    (run / "model_3.pt").write_bytes(b"")
    (tmp_path / "file").write_text("x")
    spec = str(ROOT / "experiments" / "guidance.toml")
    code = f"HEAVY = {HEAVY!r}\n" + SCRIPT
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    argv = [sys.executable, "-c", code, str(tmp_path), spec]
    p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout.splitlines()[-1])
    for argv, result in report["outcome"].items():
        if argv in report["good"]:
            assert result == "ok", (argv, result)
        else:
            assert result.startswith("usage error") or result in ("exit 0", "exit 2"), (argv, result)
    assert report["outcome"]["train --help"] == "exit 0"
    assert report["data_libraries"] == [], f"--help and bad numbers imported {report['data_libraries']}"
    assert report["heavy"] == [], f"checking the arguments imported {report['heavy']}"
