"""Planner set-ups in a row keep memory bounded (``bench/planner_memory.py``: the 100-song measurement)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PEAK_MB = 3072  # issue 39's bound on one process doing set-ups in a row (forked workers included)
GROWTH_MB = 15  # resident growth allowed from the first set-up to the sixth (measured: none)


@pytest.mark.slow
def test_set_ups_in_a_row_do_not_grow_memory(tmp_path):
    out = tmp_path / "memory.json"
    argv = [sys.executable, str(ROOT / "bench" / "planner_memory.py"), "builtin:rock-beat", "--repeat", "6",
            "--workers", "2", "--json", str(out)]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert done.returncode == 0, done.stderr
    summary = json.loads(out.read_text())["summary"]
    assert summary["setups"] == 6
    assert summary["growth_mb"] <= GROWTH_MB, summary
    assert summary["peak_mb"] <= PEAK_MB and summary["child_peak_mb"] <= PEAK_MB, summary
