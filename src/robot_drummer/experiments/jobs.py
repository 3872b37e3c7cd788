"""One job of a grid: train (or resume) its run, evaluate it on each of its songs, record what happened.

An experiment directory::

    experiment.json           the spec (as parsed), its budget and device, and the job list
    jobs/<job id>/            the job's run directory (run.json, chain*.npz, model_*.pt, progress.csv, …)
    jobs/<job id>/job.json    status (running, done, failed), attempts with their machine share, error
    jobs/<job id>/eval.json   the evaluation: {"songs": {song: scores}} (what ``evaluate --json`` reports)
    report/                   written by ``robot-drummer report``

:func:`run_job` is idempotent: a finished job (eval.json and status done) is
skipped, an interrupted one resumes from its latest checkpoint for the
iterations it still lacks (or, killed before its first checkpoint, starts
again), and a job that trained but was not evaluated is only evaluated. Every
file is written atomically. :func:`run_job_safely` turns any failure into a
``failed`` record, so one bad job never stops a grid.

Its training step is :func:`prepare_run_dir` then :func:`train_run` (resume the run from its latest
checkpoint, or start it afresh): the bench scripts that train runs call the same two.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
import traceback
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from robot_drummer.atomic import write_json
from robot_drummer.experiments.machine import MachineShare
from robot_drummer.experiments.spec import Job, Spec

if TYPE_CHECKING:
    from robot_drummer.music.chain import ContactChain
    from robot_drummer.runs import RunConfig
    from robot_drummer.train import Validation

EXPERIMENT_FILE = "experiment.json"
JOBS_DIR = "jobs"
JOB_FILE = "job.json"
EVAL_FILE = "eval.json"


def job_dir(exp_dir: Path, job: Job) -> Path:
    return Path(exp_dir) / JOBS_DIR / job.id


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def job_status(exp_dir: Path, job: Job) -> str:
    """done, failed, partial (has a run directory) or new."""
    d = job_dir(exp_dir, job)
    rec = read_json(d / JOB_FILE) or {}
    if rec.get("status") == "done" and (d / EVAL_FILE).is_file():
        return "done"
    if rec.get("status") == "failed":
        return "failed"
    return "partial" if d.exists() else "new"


def completed_iterations(run_dir: Path) -> int:
    """Iterations a run has finished and checkpointed (0 without a checkpoint)."""
    from robot_drummer.runs import CKPT_RE, latest_checkpoint

    ckpt = latest_checkpoint(run_dir)
    m = CKPT_RE.search(ckpt.name) if ckpt else None
    return int(m.group(1)) + 1 if m else 0


def prepare_run_dir(run_dir: Path) -> int:
    """Make ``run_dir`` ready to train: returns the iterations its run has checkpointed (0: none); a
    directory without a checkpoint (killed before its first: nothing worth keeping) is emptied."""
    from robot_drummer.runs import RUN_FILE

    run_dir = Path(run_dir)
    done_its = completed_iterations(run_dir) if (run_dir / RUN_FILE).is_file() else 0
    if done_its == 0 and run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    return done_its


def new_run_chains(cfg: RunConfig, songs: Sequence[str]) -> list[ContactChain]:
    """The chains of a new run's songs, read at its control rate; the first song's mapping goes into ``cfg``."""
    from robot_drummer.music.song import load_song

    loaded = [load_song(s, fps=cfg.task.fps) for s in songs]  # at the run's (the variant's) control rate
    cfg.mapping = loaded[0].mapping.as_json()
    return [s.chain for s in loaded]


def train_run(
    run_dir: Path,
    start: Callable[[], tuple[RunConfig, list[ContactChain]]],
    iterations: int,
    done_iterations: int,
    max_minutes: float | None = None,
    validation: Callable[[RunConfig, list[ContactChain]], Validation | None] | None = None,
    progress: bool = False,
) -> dict:
    """Train the run in ``run_dir`` (made ready by :func:`prepare_run_dir`, which says its
    ``done_iterations``) for ``iterations`` more: resumed from its latest checkpoint when it has one,
    else a new run from ``start()`` (its RunConfig and chains). ``max_minutes``: train's wall-clock
    budget; ``validation``: the run's full-song validation, from its config and chains (as ``train
    --eval-every``). Returns train's last statistics."""
    from robot_drummer.runs import load_run_chains
    from robot_drummer.train import train

    resume = done_iterations > 0
    cfg, chains = load_run_chains(run_dir) if resume else start()
    check = validation(cfg, chains) if validation is not None else None
    return train(
        cfg, chains, run_dir, iterations, resume=resume, progress=progress, max_minutes=max_minutes, validation=check
    )


def run_identity(cfg: RunConfig, iterations: int, rollouts: int) -> str:
    """What makes two jobs the same job, whichever grid lists them: the run's settings in the current
    run.json format (songs by absolute path; not the mapping its songs were read with, nor what wrote it),
    the iterations and the evaluation rollouts."""
    d = cfg.to_json()
    for key in ("command", "version", "mapping", "format_version"):
        d.pop(key, None)
    d["songs"] = [s if s.startswith("builtin:") else str(Path(s).resolve()) for s in d["songs"]]
    d["song"] = d["songs"][0]
    blob = json.dumps({"run": d, "iterations": iterations, "rollouts": rollouts}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def job_identity(spec: Spec, budget: str, job: Job, device: str) -> str:
    """:func:`run_identity` of a job of a grid."""
    b = spec.budgets[budget]
    return run_identity(spec.run_config(job, budget, device), b.iterations, b.rollouts)


def finished_identity(d: Path) -> str | None:
    """:func:`run_identity` of a finished job's directory (its run.json read in today's format; None: not
    a finished job)."""
    from robot_drummer.runs import RUN_FILE, RunConfig

    rec, exp = read_json(d / JOB_FILE) or {}, read_json(d.parents[1] / EXPERIMENT_FILE) or {}
    run = read_json(d / RUN_FILE)
    if rec.get("status") != "done" or not (d / EVAL_FILE).is_file() or run is None or not exp:
        return None
    return run_identity(RunConfig.from_json(run), int(rec["iterations"]), int(exp["budget_values"]["rollouts"]))


def find_twin(exp_dir: Path, identity: str) -> Path | None:
    """A finished job of this identity in another experiment directory beside ``exp_dir`` (None: none)."""
    exp_dir = Path(exp_dir).resolve()
    for rec_path in sorted(exp_dir.parent.glob(f"*/{JOBS_DIR}/*/{JOB_FILE}")):
        d = rec_path.parent
        if d.parents[1] != exp_dir and finished_identity(d) == identity:
            return d
    return None


def trained_as(twin: Path) -> str:
    """``GRID/jobs/ID`` of the directory that trained the finished ``twin`` (a twin may itself be adopted)."""
    rec = read_json(twin / JOB_FILE) or {}
    return rec.get("reused_from") or f"{twin.parents[1].name}/{JOBS_DIR}/{twin.name}"


def adopt_twin(twin: Path, d: Path, job: Job) -> dict:
    """Make ``d`` the finished ``twin`` (files hard-linked where the filesystem allows, else copied): the
    job is trained once and counted in every grid that lists it."""

    def link(src: str, dst: str) -> None:
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)

    tmp = d.with_name(d.name + ".adopting")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(twin, tmp, copy_function=link, ignore=shutil.ignore_patterns(JOB_FILE, EVAL_FILE))
    ev = read_json(twin / EVAL_FILE) or {}
    # The scores under this grid's song arguments (the same files, perhaps reached by another relative path).
    songs = dict(zip(job.songs, ev.get("songs", {}).values(), strict=True))
    write_json(tmp / EVAL_FILE, {**ev, "job": job.id, "variant": job.variant, "songs": songs})
    rec = {
        **(read_json(twin / JOB_FILE) or {}),
        **job.to_json(),
        "reused_from": trained_as(twin),
        "f1": {s: v["f1"]["mean"] for s, v in songs.items()},
    }
    write_json(tmp / JOB_FILE, rec)
    tmp.rename(d)
    return rec


def run_job(spec: Spec, budget: str, job: Job, exp_dir: Path, device: str = "cpu", progress: bool = False) -> dict:
    """Bring one job to ``done`` (see the module docstring); returns its job.json record."""
    from robot_drummer.evaluate.report import score_run
    from robot_drummer.train import PROGRESS_FILE

    d = job_dir(exp_dir, job)
    rec_path = d / JOB_FILE
    rec = read_json(rec_path) or {}
    if rec.get("status") == "done" and (d / EVAL_FILE).is_file():
        return rec
    if not d.exists() and (twin := find_twin(exp_dir, job_identity(spec, budget, job, device))) is not None:
        return adopt_twin(twin, d, job)
    b = spec.budgets[budget]
    attempts = rec.get("attempts", [])
    for a in attempts:  # an attempt without an end was killed: its machine share is unknown
        a.setdefault("interrupted", True)
    done_its = prepare_run_dir(d)
    if done_its == 0:  # started afresh: what earlier attempts trained was discarded, their machine is not this run's
        for a in attempts:
            a["discarded"] = True
    attempt = {
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "resumed_from_iteration": done_its if done_its > 0 else None,
        "pid": os.getpid(),  # the process that ran it (a Ray worker's, with --launcher ray)
    }
    rec = {
        **job.to_json(),
        "budget": budget,
        "device": device,
        "status": "running",
        "attempts": [*attempts, attempt],
    }
    write_json(rec_path, rec)
    share = MachineShare()
    todo = b.iterations - done_its
    if todo > 0:

        def start() -> tuple[RunConfig, list[ContactChain]]:
            cfg = spec.run_config(job, budget, device)
            return cfg, new_run_chains(cfg, job.songs)

        t0 = time.monotonic()
        train_run(d, start, todo, done_its, validation=partial(job_validation, d), progress=progress)
        attempt["train_s"] = round(time.monotonic() - t0, 2)
    attempt["iterations"] = max(todo, 0)
    t0 = time.monotonic()
    scores = score_run(d, None, b.rollouts, device, seed=0, progress=progress, checkpoint="latest")
    attempt["eval_s"] = round(time.monotonic() - t0, 2)
    write_json(d / EVAL_FILE, {"job": job.id, "variant": job.variant, "seed": job.seed, "songs": scores})
    attempt.update(share.stop(), ended=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), interrupted=False)
    rows = progress_rows(d / PROGRESS_FILE)
    rec.update(
        status="done",
        iterations=int(rows[-1]["iteration"]) + 1 if rows else 0,
        env_steps=int(rows[-1]["env_steps"]) if rows else 0,
        # Training wall clock since the run began (resumed runs go on from their checkpoint's row).
        train_wall_s=float(rows[-1]["wall_s"]) if rows else None,
        # Alone only if every attempt that trained what the run kept was measured and none shared the machine.
        alone=all(
            a.get("interrupted") is False and not a.get("shared", True)
            for a in rec["attempts"]
            if not a.get("discarded")
        ),
        f1={s: v["f1"]["mean"] for s, v in scores.items()},
    )
    write_json(rec_path, rec)
    return rec


def job_validation(run_dir: Path, cfg: RunConfig, chains: list[ContactChain]) -> Validation | None:
    """The full-song validation (``eval_every``) of the run in ``run_dir``, as ``train --eval-every`` makes it
    (:meth:`FullSongValidation.for_run`: in every perturbed world for a randomized run)."""
    from robot_drummer.evaluate.validation import FullSongValidation

    return FullSongValidation.for_run(cfg, chains, run_dir)


def run_job_safely(
    spec: Spec, budget: str, job: Job, exp_dir: Path, device: str = "cpu", progress: bool = False
) -> dict:
    """:func:`run_job`, with a failure recorded as a ``failed`` job (one-line error + traceback file)."""
    try:
        return run_job(spec, budget, job, exp_dir, device, progress)
    except Exception as exc:  # one job's failure must not stop the grid; it is recorded and reported
        d = job_dir(exp_dir, job)
        d.mkdir(parents=True, exist_ok=True)
        (d / "error.txt").write_text(traceback.format_exc())
        rec = read_json(d / JOB_FILE) or job.to_json()
        message = f"{type(exc).__name__}: {exc}".splitlines()[0]
        rec.update(status="failed", error=message)
        write_json(d / JOB_FILE, rec)
        return rec


def progress_rows(path: Path) -> list[dict]:
    """The iteration rows of a run's progress.csv ([] without one)."""
    import csv

    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return [r for r in csv.DictReader(fh) if r.get("iteration", "").isdigit()]


def seconds_to_f1(rows: list[dict], target: float) -> float | None:
    """Train's wall clock at the first full-song validation of at least ``target`` (None: never reached)."""
    return next((float(r["wall_s"]) for r in rows if r.get("eval_f1") and float(r["eval_f1"]) >= target), None)
