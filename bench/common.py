"""Helpers shared by the benchmark scripts (run as ``python bench/NAME.py``, so this imports as ``common``)."""

from __future__ import annotations

import csv
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def git_commit(root: Path = ROOT) -> str:
    """The checked-out commit (short hash, ``+dirty`` with uncommitted changes), or ``unknown`` outside git."""

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=True).stdout.strip()

    try:
        commit = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def machine_meta(command: str, **extra) -> dict:
    """What every results file records: the command, the machine, the date (UTC) and the commit measured."""
    return {
        "command": command,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "commit": git_commit(),
        **extra,
    }


def write_json(path: str | Path, name: str, **payload) -> None:
    """``{meta, **payload}`` into ``path`` (``--json PATH`` of ``bench/<name>.py``; meta: this command line's)."""
    meta = machine_meta(f"python bench/{name}.py " + " ".join(sys.argv[1:]), **payload.pop("meta_extra", {}))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps({"meta": meta, **payload}, indent=2))


def write_results(out: Path, name: str, meta: dict, rows: list[dict]) -> None:
    """``out/name.json`` ({meta, rows}) and ``out/name.csv`` (the rows)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    with open(out / f"{name}.csv", "w", newline="") as fh:
        # Every key of every row, in first-seen order (trained rows have columns the planner's lack).
        w = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
        w.writeheader()
        w.writerows(rows)


def save_song_rows(out: str | Path, name: str, rows: list[dict], **extra) -> dict | None:
    """Write the rows of ``bench/<name>.py`` with the command line's meta (returned); with no rows
    (no song could be read) print one error line and return None."""
    if not rows:
        print("error: no song could be read", file=sys.stderr)
        return None
    meta = machine_meta(f"python bench/{name}.py " + " ".join(sys.argv[1:]), **extra)
    write_results(Path(out), name, meta, rows)
    return meta


def load_songs(arguments: list[str]):
    """The songs of MIDI files, folders and builtin:NAME ``arguments``, one at a time, in order; an
    argument or file that cannot be read is skipped with one line on stderr."""
    from robot_drummer.music.arguments import expand_song_arguments
    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import load_song

    specs, problems = expand_song_arguments(arguments)
    for problem in problems:
        print(f"skipped: {problem}", file=sys.stderr)
    for spec in specs:
        try:
            song = load_song(spec)
        except MidiError as exc:
            print(f"skipped: {exc}", file=sys.stderr)
            continue
        yield song


def train_job(song: str, run_dir: Path, changes: dict, minutes: float) -> bool:
    """Train a run of ``song`` for ``minutes`` of wall clock (``train --max-minutes``) in ``run_dir``
    with the experiments' job launcher (:func:`robot_drummer.experiments.jobs.train_run`): a new run
    with the dotted settings ``changes`` (``{"task.guidance": "residual", "eval_every": 25}``, the
    default preset under them, as ``robot-drummer train``), or the run already there resumed from its
    latest checkpoint for the new budget. Keeps the run's best full-song actor when its ``eval_every``
    says so (``train --eval-every``). False, with one line on stderr, when training failed."""
    import contextlib
    import io
    import shlex
    from functools import partial

    from robot_drummer.experiments.jobs import job_validation, new_run_chains, prepare_run_dir, train_run
    from robot_drummer.experiments.launch import init_worker
    from robot_drummer.runs import new_run_config

    def start():
        command = shlex.join([Path(sys.executable).name, *sys.argv])
        cfg = new_run_config(song, changes=changes, command=command)
        return cfg, new_run_chains(cfg, [song])

    init_worker()  # warp quiet, as the CLI starts it
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # train's own lines (warm start, validation)
            train_run(run_dir, start, 1_000_000, prepare_run_dir(run_dir), minutes, partial(job_validation, run_dir))
    except Exception as exc:  # one run's failure is reported; the benchmark goes on with the next
        message = (str(exc).splitlines() or [""])[0]
        print(f"{run_dir.name}: training failed: {type(exc).__name__}: {message}", file=sys.stderr)
        return False
    return True
