"""Score floors read from recorded measurements (``tests/floors.json``).

Each entry of the file is one measured number — an F1, a gain, a timing error — with the command that measured
it, the commit and date, and the margin a test allows: a test asserts ``value >= measured - margin`` (``at_least``)
or ``value <= measured + margin`` (``at_most``). The native backend is deterministic, so the margin is not for
noise between runs of one commit: it is how far an unintended change may move the score before the test fails
(a strike or two of the song, said per entry). A change that is meant to move a score re-records it::

    ROBOT_DRUMMER_RECORD_FLOORS=1 .venv/bin/python -m pytest -p no:xdist tests/planner/test_strokes.py

which writes each measured value of the tests run, the test's id as its command, ``git rev-parse --short HEAD``
and today's date into the file (margins and notes are kept) instead of asserting; review the diff and commit it.
"""

from __future__ import annotations

import datetime
import fcntl
import json
import os
import subprocess
from pathlib import Path

FILE = Path(__file__).with_name("floors.json")
RECORD_ENV = "ROBOT_DRUMMER_RECORD_FLOORS"
FIELDS = ("measured", "margin", "bound", "command", "commit", "date", "note")


def _entries() -> dict[str, dict]:
    return json.loads(FILE.read_text())["floors"]


def entry(key: str) -> dict:
    """The recorded measurement ``key`` (a KeyError names the file when it has none)."""
    entries = _entries()
    if key not in entries:
        raise KeyError(f"{key!r} is not recorded in {FILE.name}")
    return entries[key]


def floor(key: str) -> float:
    """``measured - margin`` of ``key`` (an ``at least`` bound)."""
    e = entry(key)
    assert e["bound"] == "at least", (key, e["bound"])
    return round(e["measured"] - e["margin"], 6)


def ceiling(key: str) -> float:
    """``measured + margin`` of ``key`` (an ``at most`` bound)."""
    e = entry(key)
    assert e["bound"] == "at most", (key, e["bound"])
    return round(e["measured"] + e["margin"], 6)


def _describe(key: str, value: float, bound: float) -> str:
    e = entry(key)
    sign = "-" if e["bound"] == "at least" else "+"
    return (
        f"{key} = {value:.4f}, bound {e['bound']} {bound:.4f} (measured {e['measured']} {sign} margin {e['margin']}"
        f" by `{e['command']}` at {e['commit']} on {e['date']}; tests/floors.json)"
    )


def at_least(key: str, value: float) -> None:
    """Assert ``value`` is no lower than ``key``'s floor (or record it, under $ROBOT_DRUMMER_RECORD_FLOORS)."""
    if _recording():
        _record(key, value, "at least")
        return
    bound = floor(key)
    assert value >= bound, _describe(key, value, bound)


def at_most(key: str, value: float) -> None:
    """Assert ``value`` is no higher than ``key``'s ceiling (or record it, under $ROBOT_DRUMMER_RECORD_FLOORS)."""
    if _recording():
        _record(key, value, "at most")
        return
    bound = ceiling(key)
    assert value <= bound, _describe(key, value, bound)


def _recording() -> bool:
    return os.environ.get(RECORD_ENV, "") not in ("", "0")


def _record(key: str, value: float, bound: str) -> None:
    """Write ``value`` as ``key``'s measurement, with the running test as its command (file-locked)."""
    test = os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" ", 1)[0]
    root = FILE.parents[1]
    commit = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    with open(FILE, "r+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        data = json.load(fh)
        old = data["floors"].get(key, {})
        data["floors"][key] = {
            "measured": round(float(value), 4),
            "margin": old.get("margin", 0.0),
            "bound": bound,
            "command": f"pytest {test}" if test else old.get("command", ""),
            "commit": commit,
            "date": datetime.date.today().isoformat(),
            "note": old.get("note", ""),
        }
        fh.seek(0)
        fh.truncate()
        fh.write(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
