"""Learning the generalist: behaviour cloning of the planner on many songs, then DAgger.

Round 0 records the teacher playing every training song (:func:`~robot_drummer.generalist.demos.record`)
and leaves out the songs it plays below ``min_planner_f1`` (the weighting rule: a file
the planner plays badly would teach its mistakes). Each round then fits the network to
every labelled observation recorded so far (the aggregate, as DAgger does) and saves
``model_<round>.pt``; rounds 1, 2, … record the *network* playing the kept songs, each
visit labelled by the teacher (the closed loop from it, or the table at its step). After every round the network plays
the validation songs alone (no planner: what ``evaluate --policy generalist`` does) and
the round's row goes to ``progress.csv`` and ``generalist.json``.

A run directory is a run like any other (``run.json``, ``chain.npz``, checkpoints with
``actor_state_dict``): ``evaluate``, ``play`` and ``export`` read it. Killed, it resumes
(``resume=True``) from the last finished round and the demonstrations already on disk.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict

from robot_drummer.atomic import write_json
from robot_drummer.errors import UsageError
from robot_drummer.generalist import STATE_FILE
from robot_drummer.generalist.demos import Demo, RecordJob, needs_set_up, play_f1, play_steps, play_window
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.gmd import GmdFile
from robot_drummer.music.song import load_track, song_from_track
from robot_drummer.options.generalist import (
    GENERALIST_EDGE_MARGIN,
    GENERALIST_HIDDEN_DIMS,
    GENERALIST_LOOKAHEAD_S,
    GeneralistOptions,
)
from robot_drummer.options.perturb import Perturbation, randomized_world
from robot_drummer.options.ppo import PPOOptions
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.plan import Planner
from robot_drummer.planner.variants import planner_workers, run_jobs
from robot_drummer.runs import CHAIN_FILE, RUN_FILE, RunConfig, make_actor
from robot_drummer.sim.robot import ACTUATED_JOINTS

PROGRESS_FILE = "progress.csv"
DEMOS = "demos"


def generalist_task() -> TaskOptions:
    """The generalist's MDP: the paper's observation and the contact goals' velocities (no planner term); its
    teacher the standalone planner (timing ``best``) with strikes kept off the edges of their steps."""
    planner = PlannerParams(edge_margin=GENERALIST_EDGE_MARGIN)
    return TaskOptions(
        guidance="none", planner=planner, lookahead_s=GENERALIST_LOOKAHEAD_S, observe_velocity=True, observe_sticks=True
    )


def generalist_ppo() -> PPOOptions:
    return PPOOptions(hidden_dims=GENERALIST_HIDDEN_DIMS)


@dataclass
class Song:
    """A song of the run: where it came from, at which tempo (× the file's), and its chain."""

    file: GmdFile
    chain: ContactChain
    tempo: float = 1.0

    @property
    def source(self) -> str:
        return str(self.file.path) + ("" if self.tempo == 1.0 else f"@{self.tempo:g}x")


def load_songs(files: list[GmdFile], fps: float, stretch: float = 0.0) -> list[Song]:
    """Each file as written, and (``stretch`` > 0) at ``1 - stretch`` and ``1 + stretch`` × its tempo."""
    tempos = (1.0,) if not stretch else (1.0, 1.0 - stretch, 1.0 + stretch)
    out = []
    for f in files:
        track, source = load_track(f.path)
        out += [Song(f, song_from_track(track.stretched(t), source, fps=fps).chain, t) for t in tempos]
    return out


@dataclass
class Trainer:
    """One generalist run in ``run_dir`` (see module docstring)."""

    run_dir: Path
    opts: GeneralistOptions
    train_files: list[GmdFile]
    val_files: list[GmdFile]
    task: TaskOptions = field(default_factory=generalist_task)
    ppo: PPOOptions = field(default_factory=generalist_ppo)
    command: str = ""
    progress: bool = True
    log: list[dict] = field(default_factory=list)
    kept: list[int] | None = None  # indices of the train songs round 0 kept
    planner_f1: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        fps = self.task.fps
        self.train = load_songs(self.train_files, fps, self.opts.tempo_stretch)
        self.val = load_songs(self.val_files, fps)
        if not self.train:
            raise UsageError("no training file matches the selection", "split")
        torch.manual_seed(self.opts.seed)
        self.actor: Any = None  # the rsl_rl actor, built at the first fit (its size comes from the data)
        self.optimizer: Any = None
        self.started = time.monotonic()
        self.wall_before = 0.0

    # ------------------------------------------------------------ run files
    def state(self) -> dict:
        return {
            "command": self.command,
            "options": self.opts.to_dict(),
            "train_files": [s.source for s in self.train],  # the songs (a stretched copy: its file @ tempo)
            "files": [str(f.path) for f in self.train_files],
            "planner_f1": self.planner_f1,
            "kept": self.kept,
            "validation_files": [s.source for s in self.val],
            "rounds": self.log,
        }

    def write_run(self) -> None:
        """run.json and chain.npz: the run as ``evaluate``/``play``/``export`` read it."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        first = self.train[0]
        cfg = RunConfig(song=first.source, task=self.task, ppo=self.ppo, seed=self.opts.seed, eval_every=0,
                        command=self.command)  # fmt: skip
        write_json(self.run_dir / RUN_FILE, cfg.to_json())
        first.chain.save(self.run_dir / CHAIN_FILE)

    def resume(self) -> None:
        """Read the finished rounds and the last checkpoint back (UsageError if there is nothing to resume)."""
        path = self.run_dir / STATE_FILE
        if not path.is_file():
            raise UsageError(f"{self.run_dir}: nothing to resume (no {STATE_FILE})", "resume")
        state = json.loads(path.read_text())
        if state["train_files"] != [s.source for s in self.train]:
            raise UsageError(f"{self.run_dir}: trained on other files than this selection", "resume")
        self.log, self.kept, self.planner_f1 = state["rounds"], state["kept"], state["planner_f1"]
        self.wall_before = self.log[-1]["wall_s"] if self.log else 0.0
        if self.log:
            # The observation size from one demo; the normalizer's statistics come with the checkpoint.
            obs = torch.from_numpy(self.load_demos(0, self.kept[:1])[0].obs)
            self.actor, self.optimizer = new_actor(self.ppo, obs, self.opts.learning_rate)
            ckpt = torch.load(self.checkpoint(len(self.log) - 1), weights_only=False)
            self.actor.load_state_dict(ckpt["actor_state_dict"])
            self.optimizer.load_state_dict(ckpt["optimizer_state_dict"])

    def checkpoint(self, round_: int) -> Path:
        return self.run_dir / f"model_{round_}.pt"

    # ---------------------------------------------------------------- rounds
    def run(self) -> list[dict]:
        """Every round not yet finished; returns the log (one row per round)."""
        self.write_run()
        for k in range(len(self.log), self.opts.dagger_rounds + 1):
            f1s = self.collect(k)
            if k == 0:
                self.choose_songs(f1s)
            loss, samples = self.fit(k)
            row = {"round": k, "samples": samples, "loss": loss}
            row["train_f1"] = float(np.mean([f[0] for f in f1s])) if k else float("nan")
            row["validation_f1"] = self.validate()
            row["wall_s"] = round(self.wall_before + time.monotonic() - self.started, 1)
            self.log.append(row)
            self.save(k)
        return self.log

    def collect(self, k: int) -> list[np.ndarray]:
        """Round k's demos of the songs it plays (recorded now, side by side on the cores, unless on disk
        from a killed run): each song's rollout F1s."""
        from tqdm import tqdm

        folder = self.run_dir / DEMOS / f"round_{k}"
        folder.mkdir(parents=True, exist_ok=True)
        idx = list(range(len(self.train))) if k == 0 else self.kept or []
        actor = None if k == 0 else self.policy()
        o = self.opts
        jobs = [RecordJob(folder / f"{i:04d}.npz", self.train[i].chain, self.task, actor, o.rollouts, o.noise_std,
                          o.seed * 1000 + k, o.teacher, self.world(k, i)) for i in idx]  # fmt: skip
        if needs_set_up(o.teacher, self.task):
            self.set_up([i for i, job in zip(idx, jobs, strict=True) if not job.path.is_file()])
        who = "teacher demos" if k == 0 else "DAgger"
        total = sum(o.rollouts * play_steps(self.train[i].chain, self.task) for i in idx)
        desc = f"round {k}: {who} ({len(idx)} songs)"
        with tqdm(total=total, desc=desc, unit="step", disable=not self.progress) as bar:
            return run_jobs(jobs, planner_workers(), bar.update)

    def world(self, k: int, song: int) -> Perturbation | None:
        """The world round k's rollouts of a song play in: nominal in round 0 (and without ``randomize``),
        else one drawn for the round and song (seeded: a resumed run draws the same)."""
        if k == 0 or not self.opts.randomize:
            return None
        rng = np.random.default_rng([self.opts.seed, k, song])
        return randomized_world(self.opts.randomize, rng)

    def set_up(self, songs: list[int]) -> None:
        """The planner set-ups of ``songs`` (each on every core, cached), before their recordings share the cores."""
        from tqdm import tqdm

        cfg = self.task.planner_cfg()
        for i in tqdm(songs, desc="planner set-ups", unit="song", disable=not self.progress or not songs):
            chain = self.train[i].chain
            Planner(chain, cfg, *play_window(chain, self.task), progress=self.progress)

    def choose_songs(self, f1s: list[np.ndarray]) -> None:
        self.planner_f1 = [float(f[0]) for f in f1s]
        self.kept = [i for i, f in enumerate(self.planner_f1) if f >= self.opts.min_planner_f1]
        if not self.kept:
            raise UsageError(
                f"the planner plays no training file at F1 >= {self.opts.min_planner_f1}", "min_planner_f1"
            )

    def load_demos(self, k: int, songs: list[int]) -> list[Demo]:
        """Round k's demos of the train songs ``songs`` (a recorded round: UsageError if one is unreadable)."""
        out = []
        for i in songs:
            path = self.run_dir / DEMOS / f"round_{k}" / f"{i:04d}.npz"
            if (d := Demo.load(path)) is None:
                raise UsageError(f"{path}: a demonstration of a finished round is missing or unreadable", "resume")
            out.append(d)
        return out

    def all_demos(self, k: int) -> list[Demo]:
        """The kept songs' demos of every round up to round k (the aggregate each fit sees)."""
        return [d for j in range(k + 1) for d in self.load_demos(j, self.kept or [])]

    # ------------------------------------------------------------------- fit
    def fit(self, k: int) -> tuple[float, int]:
        """MSE behaviour cloning over the aggregate (``epochs`` passes after round 0, ``dagger_epochs``
        after the others): the last pass's mean loss and the number of samples."""
        demos = self.all_demos(k)
        x = torch.from_numpy(np.concatenate([d.obs for d in demos]))
        y = torch.from_numpy(np.concatenate([d.labels for d in demos]))
        if self.actor is None:  # round 0: the normalizer's statistics are the planner's demonstrations'
            self.actor, self.optimizer = new_actor(self.ppo, x, self.opts.learning_rate)
        epochs = self.opts.epochs if k == 0 else self.opts.dagger_epochs
        loss = fit_actor(self.actor, self.optimizer, x, y, epochs, self.opts, self.progress, f"round {k}: fit")
        return loss, len(x)

    def policy(self) -> Callable[[TensorDict], torch.Tensor]:
        actor = self.actor
        actor.eval()
        return lambda obs: actor(obs)

    def validate(self) -> float:
        """Mean paper-metric F1 of the network alone on the validation songs (NaN without any)."""
        if not self.val:
            return float("nan")
        policy = self.policy()
        f1 = [play_f1(s.chain, self.task, policy) for s in self.val]
        self.actor.train()
        return float(np.mean(f1))

    def save(self, k: int) -> None:
        tmp = self.checkpoint(k).with_suffix(".pt.tmp")
        torch.save(
            {"actor_state_dict": self.actor.state_dict(), "optimizer_state_dict": self.optimizer.state_dict(),
             "iter": k}, tmp,
        )  # fmt: skip
        tmp.replace(self.checkpoint(k))
        write_json(self.run_dir / STATE_FILE, self.state())
        write_progress(self.run_dir / PROGRESS_FILE, self.log)


def new_actor(ppo: PPOOptions, obs: torch.Tensor, learning_rate: float):
    """(rsl_rl actor of ``ppo``'s layers, its observation normalizer set from ``obs [N, D]``; Adam over it)."""
    actor = make_actor(ppo, obs.shape[1], len(ACTUATED_JOINTS))
    actor.train()
    actor.update_normalization(TensorDict({"actor": obs}, batch_size=[len(obs)]))
    return actor, torch.optim.Adam(actor.parameters(), lr=learning_rate)


def fit_actor(actor, optimizer, x: torch.Tensor, y: torch.Tensor, epochs: int, opts: GeneralistOptions,
              progress: bool, desc: str) -> float:  # fmt: skip
    """``epochs`` minibatch passes of the actor's mean action against ``y``, the learning rate
    cosine-annealed from ``opts.learning_rate`` to a 20th of it; returns the last pass's mean loss."""
    from tqdm import tqdm

    gen = torch.Generator().manual_seed(opts.seed)
    actor.train()
    batches = (len(x) + opts.batch_size - 1) // opts.batch_size
    total = epochs * batches
    bar = tqdm(total=total, desc=desc, unit="batch", disable=not progress, leave=False)
    loss_sum, done = 0.0, 0
    for _ in range(epochs):
        perm = torch.randperm(len(x), generator=gen)
        loss_sum = 0.0
        for i in range(batches):
            for group in optimizer.param_groups:
                group["lr"] = opts.learning_rate * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * done / total)))
            idx = perm[i * opts.batch_size : (i + 1) * opts.batch_size]
            pred = actor(TensorDict({"actor": x[idx]}, batch_size=[len(idx)]))
            loss = ((pred - y[idx]) ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            loss_sum += loss.item() * len(idx)
            done += 1
            bar.update()
    bar.close()
    return loss_sum / len(x)


def write_progress(path: Path, log: list[dict]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for r in log for k in r)))
        w.writeheader()
        w.writerows(log)
    tmp.replace(path)


def ship(run_dir: Path, dest: Path) -> Path:
    """Copy a finished generalist run into ``dest`` as the package ships it: run.json (its command the one
    that trained it), chain.npz, generalist.json, progress.csv and the last round's actor alone
    (``model_<round>.pt`` without the optimizer state). Returns the checkpoint written."""
    from robot_drummer.runs import load_run

    state = json.loads((run_dir / STATE_FILE).read_text())
    if len(state["rounds"]) != state["options"]["dagger_rounds"] + 1:
        raise UsageError(
            f"{run_dir}: has {len(state['rounds'])} finished rounds of {state['options']['dagger_rounds'] + 1}"
        )
    cfg, chain = load_run(run_dir)
    cfg.command = state["command"]
    last = len(state["rounds"]) - 1
    dest.mkdir(parents=True, exist_ok=True)
    for old in dest.glob("model_*.pt"):
        old.unlink()
    write_json(dest / RUN_FILE, cfg.to_json())
    chain.save(dest / CHAIN_FILE)
    write_json(dest / STATE_FILE, state)
    write_progress(dest / PROGRESS_FILE, state["rounds"])
    actor = torch.load(run_dir / f"model_{last}.pt", weights_only=False)["actor_state_dict"]
    ckpt = dest / f"model_{last}.pt"
    torch.save({"actor_state_dict": actor, "iter": last}, ckpt)
    return ckpt
