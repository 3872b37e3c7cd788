"""tests/floors.json: every floor is a recorded measurement with its command, commit, date and a stated margin,
and every one is read by a test (a floor nobody reads, or a test reading a floor nobody recorded, fails here)."""

import datetime
import re
from pathlib import Path

import pytest

from tests import floors

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent


def test_every_floor_is_a_recorded_measurement_with_a_margin():
    bad = []
    for key, e in floors._entries().items():
        if set(e) != set(floors.FIELDS):
            bad.append(f"{key}: fields {sorted(e)}")
            continue
        if e["bound"] not in ("at least", "at most") or not 0 < e["margin"] < abs(e["measured"]) + 1:
            bad.append(f"{key}: bound {e['bound']!r}, margin {e['margin']}")
        if not re.fullmatch(r"[0-9a-f]{7,40}", e["commit"]) or not e["note"]:
            bad.append(f"{key}: commit {e['commit']!r}, note {e['note']!r}")
        datetime.date.fromisoformat(e["date"])
        # The command is a test of this suite (its file::name) or a script in bench/ or the CLI.
        command = e["command"]
        if command.startswith("pytest "):
            path, _, name = command.removeprefix("pytest ").partition("::")
            name = name.split("[")[0]
            source = ROOT / path
            if not source.is_file() or f"def {name}(" not in source.read_text():
                bad.append(f"{key}: no test {path}::{name}")
        elif command.startswith("python bench/"):
            if not (ROOT / command.split()[1]).is_file():
                bad.append(f"{key}: no script {command.split()[1]}")
        elif not command.startswith("robot-drummer "):
            bad.append(f"{key}: command {command!r}")
    assert not bad, bad


def test_every_floor_is_read_by_a_test_and_every_read_floor_is_recorded():
    used = set()
    for source in TESTS.rglob("*.py"):
        if source.name not in ("floors.py", "test_floors.py"):
            used |= set(re.findall(r"(?:at_least|at_most|floor|ceiling)\(\s*f?\"([^\"]+)\"", source.read_text()))
    recorded = set(floors._entries())
    # A key built with an f-string ({song}) matches the recorded keys it can stand for.
    patterns = [re.compile(re.sub(r"\\\{[^}]*\\\}", "[^/]+", re.escape(k))) for k in used]
    assert {k for k in recorded if not any(p.fullmatch(k) for p in patterns)} == set()
    assert {p.pattern for p in patterns if not any(p.fullmatch(k) for k in recorded)} == set()


def test_at_least_and_at_most_name_the_measurement_they_failed(monkeypatch):
    key = next(k for k, e in floors._entries().items() if e["bound"] == "at least")
    monkeypatch.delenv(floors.RECORD_ENV, raising=False)
    floors.at_least(key, floors.floor(key))
    with pytest.raises(AssertionError, match=re.escape(key) + ".*measured .* margin .*tests/floors.json"):
        floors.at_least(key, floors.floor(key) - 1e-3)
    with pytest.raises(KeyError, match="not recorded in floors.json"):
        floors.floor("no/such/floor")
