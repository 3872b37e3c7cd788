"""A grid's experiment directory: created once for a spec at a budget, then re-run until every job is done.

``experiment.json`` pins what the directory holds (the spec as parsed, the
budget, the job list); running a different spec or budget into the same
directory is refused rather than mixing two grids.
"""

from __future__ import annotations

from pathlib import Path

from robot_drummer import __version__
from robot_drummer.atomic import write_json
from robot_drummer.errors import UsageError
from robot_drummer.experiments.jobs import EXPERIMENT_FILE, job_status, read_json
from robot_drummer.experiments.spec import Job, Spec

EXPERIMENT_FORMAT = 1


class ExperimentError(UsageError, ValueError):
    """An experiment directory that does not fit the request (or is not one)."""


def default_out(spec: Spec, budget: str) -> Path:
    return Path("runs") / "experiments" / f"{spec.name}-{budget}"


def song_features(songs) -> dict[str, dict]:
    """The analyze report of every song (the paper's Table I features), kept in experiment.json so that a
    committed grid's report needs no MIDI file."""
    from robot_drummer.music.song import load_song

    return {s: load_song(s).report() for s in songs}


def experiment_record(spec: Spec, budget: str, device: str) -> dict:
    songs = spec.songs_for(budget)
    return {
        "format": EXPERIMENT_FORMAT,
        "version": __version__,
        "name": spec.name,
        "title": spec.title,
        "spec_path": str(spec.path),
        "spec": spec.raw,
        "songs": list(songs),
        "features": song_features(songs),
        "reference": spec.reference,
        "target_f1": list(spec.target_f1),
        "variants": {v.name: {"label": v.label, "multi_song": v.multi_song} for v in spec.variants},
        "budget": budget,
        "budget_values": spec.budgets[budget].to_json(),
        "device": device,
        "jobs": [j.to_json() for j in spec.jobs(budget)],
    }


def check_experiment_dir(exp_dir: Path, spec: Spec, budget: str) -> dict | None:
    """The existing experiment.json if it is this grid (None if the directory is new); else ExperimentError."""
    exp_dir = Path(exp_dir)
    if exp_dir.exists() and not exp_dir.is_dir():
        raise ExperimentError(f"{exp_dir}: exists and is not a directory")
    old = read_json(exp_dir / EXPERIMENT_FILE)
    if old is None:
        if exp_dir.is_dir() and any(exp_dir.iterdir()):
            raise ExperimentError(f"{exp_dir}: not empty and not an experiment directory (no {EXPERIMENT_FILE})")
        return None
    if old.get("spec") != spec.raw or old.get("budget") != budget:
        raise ExperimentError(
            f"{exp_dir}: holds experiment {old.get('name')!r} at budget {old.get('budget')!r}"
            f" with another spec or budget; use another --out"
        )
    return old


def start_experiment(exp_dir: Path, spec: Spec, budget: str, device: str) -> list[Job]:
    """Create (or re-open) the directory; returns the jobs that are not done yet."""
    check_experiment_dir(exp_dir, spec, budget)
    exp_dir = Path(exp_dir)
    exp_dir.mkdir(parents=True, exist_ok=True)
    write_json(exp_dir / EXPERIMENT_FILE, experiment_record(spec, budget, device))
    return [j for j in spec.jobs(budget) if job_status(exp_dir, j) != "done"]


def load_experiment(exp_dir: Path) -> dict:
    rec = read_json(Path(exp_dir) / EXPERIMENT_FILE)
    if rec is None:
        raise ExperimentError(f"{exp_dir}: not an experiment directory (no {EXPERIMENT_FILE})")
    return rec
