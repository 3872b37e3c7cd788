"""Training entry: PPO (rsl_rl through mjlab) on a song, with run directories and resume.

The run directory layout is described in :mod:`robot_drummer.runs`.
``--resume RUN_DIR`` rebuilds the env from run.json/chain.npz, loads the last
checkpoint and continues for K more iterations. The logs continue from the
checkpoint's iteration: progress.csv keeps its rows up to the checkpoint's
(the rows an interrupted run wrote after it are dropped; the file is rewritten
atomically), ``wall_s`` goes on from the checkpoint row's value, the TensorBoard
event files are merged into one without the later steps (:func:`truncate_events`),
and ``mean_reward`` is written empty until rsl_rl's episode buffer (100
episodes) has refilled, rather than as the mean of the first few episodes.

Given a ``validation`` (``train --eval-every N`` passes
:class:`robot_drummer.evaluate.validation.FullSongValidation`), the actor is
also played on the whole song before the first update and after every
``RunConfig.eval_every``-th iteration and the last: the score goes into
progress.csv (``eval_f1``; a validation in several worlds adds a column per world and its selection
score), the best actor into ``model_best.pt``, and the validation's wall clock counts in ``max_minutes``.

A non-finite value anywhere in training stops it with
:class:`~robot_drummer.tasks.drumming.rl.runner.NonFiniteError` (one line:
the iteration, what went non-finite, the last good checkpoint).
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

from robot_drummer.atomic import write_bytes, write_json
from robot_drummer.metrics import PRF
from robot_drummer.music.chain import ContactChain
from robot_drummer.options.task import check_rate
from robot_drummer.runs import RUN_FILE, RunConfig, latest_checkpoint, make_env, make_runner, quiet, save_chains

PROGRESS_FILE = "progress.csv"


class Validation(Protocol):
    """Scores the runner's actor after ``iterations_trained`` PPO updates (and keeps the best)."""

    last_seconds: float  # wall clock of the last call
    last_columns: dict[str, float]  # the values of :attr:`columns` at the last call

    @property
    def columns(self) -> tuple[str, ...]: ...  # progress.csv columns besides eval_f1 (e.g. each world's F1)

    def __call__(self, runner, iterations_trained: int, wall_s: float) -> float: ...

    def close(self) -> None: ...


class BudgetExhaustedError(Exception):
    """Raised when the next iteration would end past a wall-clock budget (training stops there, saved)."""


def truncate_progress(csv_path: Path, last_iteration: int) -> float:
    """Keep the rows of iterations <= ``last_iteration`` (atomically); returns that row's ``wall_s`` (0 if none)."""
    if not csv_path.is_file():
        return 0.0
    with open(csv_path, newline="") as fh:
        reader = csv.DictReader(fh)
        fields = reader.fieldnames or []
        rows = [r for r in reader if r.get("iteration", "").isdigit() and int(r["iteration"]) <= last_iteration]
    tmp = csv_path.with_name(f".{csv_path.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, csv_path)
    last = next((r for r in reversed(rows) if int(r["iteration"]) == last_iteration), None)
    try:
        return float(last["wall_s"]) if last else 0.0
    except (KeyError, TypeError, ValueError):
        return 0.0


EVENT_HISTORY = "events.out.tfevents.0000000000.history"  # sorts before every writer's file (TensorBoard reads by name)


def truncate_events(run_dir: Path, last_iteration: int) -> None:
    """Merge the run's TensorBoard event files into one holding the steps <= ``last_iteration`` (atomically).

    A writer's file is named by its start second and pid, so a resumed writer's file may sort before the
    killed run's, and TensorBoard's purge-on-restart then keeps the killed run's later steps: instead the
    history is rewritten, under a name that sorts first, and the resumed writer only appends.
    """
    from tensorboard.backend.event_processing.event_file_loader import RawEventFileLoader
    from tensorboard.compat.proto import event_pb2
    from tensorboard.summary.writer.record_writer import RecordWriter

    files = sorted(p for p in run_dir.iterdir() if "tfevents" in p.name and not p.name.startswith("."))
    if not files:
        return
    header, kept = None, {}
    for path in files:  # a step logged twice (an interrupted merge) keeps its last copy
        for record in RawEventFileLoader(str(path)).Load():  # records as written (no conversion to tensors)
            event = event_pb2.Event.FromString(record)  # ty: ignore[missing-attribute]  (generated protobuf)
            if event.HasField("file_version"):
                header = header or event
            elif event.HasField("summary") and event.step <= last_iteration:
                kept[(event.step, tuple(v.tag for v in event.summary.value))] = event
    buffer = io.BytesIO()
    writer = RecordWriter(buffer)
    for event in ([header] if header else []) + sorted(kept.values(), key=lambda e: (e.step, e.wall_time)):
        writer.write(event.SerializeToString())
    history = write_bytes(run_dir / EVENT_HISTORY, buffer.getvalue())
    for path in files:
        if path != history:
            path.unlink()


def train(
    cfg: RunConfig,
    chain: ContactChain | Sequence[ContactChain],
    run_dir: str | Path,
    iterations: int,
    resume: bool = False,
    progress: bool = True,
    max_minutes: float | None = None,
    validation: Validation | None = None,
) -> dict:
    """Train (or resume) a run; returns the last iteration's stats.

    ``max_minutes``: a wall-clock budget from the start of this call (env build and warm start
    included): training stops, with a checkpoint, after the last iteration that the budget
    holds (the next would end past it, if it took as long as the last).

    ``validation``: called before PPO and every ``cfg.eval_every`` iterations (see the module doc);
    train closes it at the end.

    Several chains (one per entry of ``cfg.songs``): one policy learns all the songs
    (envs spread over every song's segments); progress.csv then has a
    ``train_f1[<song>]`` column per song.

    ``progress``: the training bar, and the planner set-up's bars (the training env's plan, computed
    here, and the planners the validation's play envs build).
    """
    return _train(cfg, chain, run_dir, iterations, resume, progress, max_minutes, validation)


def _train(
    cfg: RunConfig,
    chain: ContactChain | Sequence[ContactChain],
    run_dir: str | Path,
    iterations: int,
    resume: bool,
    progress: bool,
    max_minutes: float | None,
    validation: Validation | None,
) -> dict:
    import torch
    from tqdm import tqdm

    from robot_drummer.mdp.episode import plan_for_env, song_layout
    from robot_drummer.mdp.layout import plan_layout
    from robot_drummer.tasks.drumming.rl.behaviour_clone import behaviour_clone
    from robot_drummer.tasks.drumming.rl.runner import NonFiniteError

    chains = [chain] if isinstance(chain, ContactChain) else list(chain)
    if len(chains) != len(cfg.songs):
        raise ValueError(f"{len(chains)} chain(s) for the {len(cfg.songs)} song(s) of the run")
    check_rate(chains, cfg.task)  # before anything is written
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not resume:
        save_chains(run_dir, chains)
        write_json(run_dir / RUN_FILE, cfg.to_json())
    torch.manual_seed(cfg.seed)
    t_start = time.time()
    plan = plan_for_env(chains, cfg.task, progress=progress)  # the planner's set-up, once
    env = make_train_env(chains, cfg, plan)
    runner = make_runner(env, cfg, run_dir, iterations)
    csv_path = run_dir / PROGRESS_FILE
    wall_before = 0.0  # wall_s of the checkpoint's row: a resumed run's clock goes on from there
    if resume:
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"{run_dir}: no checkpoint to resume from")
        with quiet():
            runner.load(str(ckpt), map_location=cfg.device)
        wall_before = truncate_progress(csv_path, runner.current_learning_iteration)
        truncate_events(run_dir, runner.current_learning_iteration)
        runner.current_learning_iteration += 1
        runner.logger.resume()
    if cfg.task.guidance == "warm-start" and not resume:
        # One planner per song, on the env's song timeline (the song command's steps).
        if plan is None:
            plan = plan_layout(song_layout(chains, cfg.task), cfg.task.planner_cfg(), progress=progress)
        with quiet():
            bc = behaviour_clone(runner, env, plan.action_at, cfg.seed, cfg.bc_steps, cfg.bc_epochs, cfg.device)
        print(
            f"warm start: behaviour-cloned the planner on {bc['samples']} samples,"
            f" action MSE {bc['mse_before']:.3f} → {bc['mse_after']:.3f}"
        )
    if validation is not None and cfg.eval_every < 1:
        raise ValueError("a validation needs RunConfig.eval_every >= 1")
    if validation is not None and not resume:  # the actor PPO starts from (residual: the planner itself)
        f1 = validation(runner, 0, time.time() - t_start)
        print(f"validation before PPO: full-song F1 {f1:.3f}")
    runner.logger.song.pop_counts()  # training F1 counts start with PPO
    steps_per_it = cfg.ppo.num_steps_per_env * cfg.task.num_envs
    stats: dict = {}
    bar = tqdm(total=iterations, desc="train", unit="it", disable=not progress, dynamic_ncols=True)
    t_last = time.time()
    header: list[str] | None = None  # progress.csv's columns (a resumed run keeps its own)
    if csv_path.is_file():
        with open(csv_path, newline="") as fh:
            header = next(csv.reader(fh), None)

    def on_iteration(it: int, score: PRF, logger) -> None:
        nonlocal t_last, header
        now = time.time()
        it_s = now - t_last  # this iteration's wall clock: the next one takes about as long
        last = it + 1 >= start_it + iterations
        eval_f1 = None
        if validation is not None and (it + 1) % cfg.eval_every == 0:
            eval_f1 = validation(runner, it + 1, wall_before + time.time() - t_start)
        # Stop before an iteration that would end past the budget, keeping time for a last validation.
        reserve = validation.last_seconds if validation is not None else 0.0
        stop = max_minutes is not None and not last and time.time() - t_start + it_s + reserve > 60 * max_minutes
        if validation is not None and eval_f1 is None and (stop or last):
            eval_f1 = validation(runner, it + 1, wall_before + time.time() - t_start)
        ready = logger.episode_stats_ready  # False while the episode buffer refills after a resume
        mean_reward = float(sum(logger.rewbuffer) / len(logger.rewbuffer)) if ready else float("nan")
        stats.update(
            iteration=it,
            # since the run began: this train() call (env build and warm start included) + the checkpoint's row
            wall_s=round(wall_before + now - t_start, 2),
            env_steps=(it + 1) * steps_per_it,
            env_steps_per_s=steps_per_it / max(now - t_last, 1e-9),
            mean_reward=mean_reward,
            train_f1=score.f1,
            train_precision=score.precision,
            train_recall=score.recall,
            eval_f1=eval_f1,
        )
        if len(logger.song_scores) > 1:
            stats.update({f"train_f1[{name}]": s.f1 for name, s in logger.song_scores.items()})
        if validation is not None and validation.columns:  # empty cells where this iteration validated not
            validated = validation.last_columns if eval_f1 is not None else {}
            stats.update({c: _cell(validated.get(c)) for c in validation.columns})
        t_last = time.time()  # validation time is not the next iteration's
        with open(csv_path, "a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=header or list(stats), extrasaction="ignore")
            if header is None:
                w.writeheader()
                header = list(stats)
            # Empty cells: no statistic (reward buffer refilling) or no validation this iteration.
            w.writerow(
                {**stats, "mean_reward": "" if math.isnan(mean_reward) else mean_reward, "eval_f1": _cell(eval_f1)}
            )
        bar.set_postfix(
            {"steps/s": f"{stats['env_steps_per_s']:.0f}", "reward": f"{mean_reward:.2f}", "F1": f"{score.f1:.3f}"},
            refresh=False,
        )
        if max_minutes is not None:  # the iterations the budget leaves, so that the bar's ETA is the budget's
            left = 60 * max_minutes - (time.time() - t_start)
            bar.total = min(iterations, bar.n + 1 + max(0, int(left / max(it_s, 1e-9))))
        bar.update(1)
        if stop:
            raise BudgetExhaustedError(it)

    start_it = runner.current_learning_iteration
    runner.logger.callbacks.append(on_iteration)
    try:
        with quiet():
            runner.learn(num_learning_iterations=iterations, init_at_random_ep_len=False)
    except BudgetExhaustedError as stop:
        it = stop.args[0]
        runner.current_learning_iteration = it
        with quiet():
            runner.save(str(run_dir / f"model_{it}.pt"))
            if runner.logger.writer is not None:
                runner.logger.stop_logging_writer()
        stats["stopped_by_budget"] = True
        print(f"budget of {max_minutes:g} min reached: stopped after iteration {it}")
    except NonFiniteError as exc:
        good = latest_checkpoint(run_dir)
        raise NonFiniteError(f"{exc}; last good checkpoint: {good if good else 'none'}") from None
    finally:
        bar.close()
        env.close()
        if validation is not None:
            validation.close()
    return stats


def make_train_env(chains: Sequence[ContactChain], cfg: RunConfig, plan=None):
    """The training env of a run on its backend (``cfg.backend``), as rsl_rl's runner steps it
    (:func:`~robot_drummer.runs.make_env`). ``plan``: the planner data the task options read
    (:func:`~robot_drummer.mdp.episode.plan_for_env`; computed when not given)."""
    return make_env(chains, cfg.task, cfg.device, seed=cfg.seed, plan=plan, backend=cfg.backend)


def _cell(x: float | None) -> float | str:
    return "" if x is None else round(x, 4)
