"""Every grid committed under bench/results/experiments/ regenerates its committed report from the committed
files alone (no checkpoint, no MIDI): the tables are the same, every figure is drawn."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from robot_drummer.cli import main

ROOT = Path(__file__).resolve().parents[2]
RESULTS = "bench/results/experiments"


def _committed() -> list[str]:
    """The committed files of the committed grids (paths relative to the repository)."""
    try:
        out = subprocess.run(["git", "ls-files", RESULTS], cwd=ROOT, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return []
    return out.stdout.split()


FILES = _committed()
GRIDS = sorted({Path(f).parts[3] for f in FILES if Path(f).name == "experiment.json"})


@pytest.mark.skipif(not GRIDS, reason="no grid is committed under bench/results/experiments")
@pytest.mark.parametrize("grid", GRIDS)
def test_a_committed_grid_regenerates_its_report(grid, tmp_path):
    here = tmp_path / grid
    inputs = [f for f in FILES if Path(f).parts[3] == grid and Path(f).parts[4] != "report"]
    for f in inputs:
        dst = here / Path(f).relative_to(Path(RESULTS) / grid)
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / f, dst)
    assert main(["report", str(here)]) == 0
    committed = ROOT / RESULTS / grid / "report"
    tables = sorted(p.name for p in committed.iterdir() if p.suffix in (".csv", ".md"))
    assert tables, f"{grid}: no committed report tables"
    for name in tables:
        assert (here / "report" / name).read_text() == (committed / name).read_text(), f"{grid}: {name} differs"
    figures = {p.name for p in committed.glob("*.png")}
    assert figures <= {p.name for p in (here / "report").glob("*.png")}


JOB_FILES = {"run.json", "progress.csv", "job.json", "eval.json"}


@pytest.mark.skipif(not GRIDS, reason="no grid is committed under bench/results/experiments")
@pytest.mark.parametrize("grid", GRIDS)
def test_only_finished_jobs_are_committed(grid):
    """A job still training when its grid was committed would make a clean clone's report differ."""
    jobs: dict[str, set[str]] = {}
    for f in FILES:
        parts = Path(f).parts
        if parts[3] == grid and parts[4] == "jobs":
            jobs.setdefault(parts[5], set()).add(parts[-1])
    for job, names in jobs.items():
        assert names == JOB_FILES, f"{grid}/{job}: committed {sorted(names)}, want {sorted(JOB_FILES)}"
        status = json.loads((ROOT / RESULTS / grid / "jobs" / job / "job.json").read_text())["status"]
        assert status == "done", f"{grid}/{job}: committed with status {status}"
