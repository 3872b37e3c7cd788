"""Demonstrations of the planner drummer, and DAgger's relabelled visits.

A song is played from rest to its tail in the native play env, as ``evaluate``
plays it, by either the teacher itself (behaviour cloning's demonstrations) or the
network being learned (DAgger). Every observation is labelled by one of two teachers
(``GeneralistOptions.teacher``):

- ``corrective``: the planner's closed loop acting from the player's own state
  (:mod:`robot_drummer.generalist.teacher`): off the planner's path its label is the
  action that brings the strikes back into their steps.
- ``table``: what the planner's table does at that song step, whatever the state (the
  table's strikes were timed in closed-loop simulation; its PD controller is the only feedback).

Rollout 0 plays without noise (its F1 is the player's own); the others add Gaussian action
noise, which widens the states the labels cover (DART, Laskey et al. 2017: with the
corrective teacher the labels are the noise-free actions at the noisy states).
:class:`RecordJob` is one song's recording, written atomically, so that a round's songs are
recorded side by side on the cores (:func:`robot_drummer.planner.variants.run_jobs`).
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import torch
from tensordict import TensorDict

from robot_drummer.evaluate.rollout import rollout
from robot_drummer.generalist.teacher import Teacher, world_scene
from robot_drummer.mdp.episode import split_song
from robot_drummer.mdp.sticks import stick_assignment
from robot_drummer.metrics import timestep_prf
from robot_drummer.music.chain import ContactChain
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.generalist import TEACHERS
from robot_drummer.options.perturb import Perturbation
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.assign import Assignment
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.planner.plan import Planner
from robot_drummer.planner.poses import build_poses
from robot_drummer.planner.scene import Scene
from robot_drummer.runs import make_env

Actor = Callable[[TensorDict], torch.Tensor]


@dataclass(frozen=True)
class Demo:
    """One song's recorded rollouts (N = rollouts × steps)."""

    obs: np.ndarray  # [N, D] the actor observations the player saw
    labels: np.ndarray  # [N, 15] the planner's action at each observation's song step
    f1: np.ndarray  # [R] paper-metric F1 of each rollout (rollout 0: noise-free)

    def save(self, path: Path) -> None:
        """Write ``path`` (.npz) atomically: a killed run leaves no half-written demo."""
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, obs=self.obs, labels=self.labels, f1=self.f1)
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path) -> Demo | None:
        """The demo in ``path``, or None if it is missing or unreadable (then it is recorded again)."""
        try:
            with np.load(path, allow_pickle=False) as z:
                return cls(z["obs"], z["labels"], z["f1"])
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            return None


class TableTeacher:
    """The planner's table over a play env's window: the label of any state is its action at that step."""

    def __init__(self, plan: Planner):
        self.plan = plan

    def labels(self, env: NativePlayEnv) -> torch.Tensor:
        return torch.as_tensor(self.plan.action_at(env.song_step), dtype=torch.float32)


class CorrectiveTeacher:
    """One closed-loop :class:`~robot_drummer.generalist.teacher.Teacher` per rollout of a play env:
    the label of each rollout's state is the action the planner's closed loop takes from it, with
    ``assignment`` and ``waist_damping``, simulated in the env's own world (its motors, damping, kit and
    sticks)."""

    def __init__(self, cfg: PlannerCfg, env: NativePlayEnv, assignment: Assignment, waist_damping: float):
        if env.sim.feet is not None or len(env.sim.models) != 1 or env.perturbation.action_latency:
            raise ValueError("the corrective teacher simulates one world of the paper kit, without latency")
        window = (env.start_step, env.end_step)
        scene, poses = Scene(cfg), build_poses(cfg)
        if scene.model.nq != env.model.nq or scene.model.nv != env.model.nv:
            raise ValueError("the play env's scene is not the planner's")
        if not env.perturbation.is_nominal():
            scene = world_scene(scene, env.model)
        self.teachers = [Teacher(cfg, assignment, waist_damping, window, scene, poses) for _ in range(env.num_envs)]
        self.scale = env.scale

    def labels(self, env: NativePlayEnv) -> torch.Tensor:
        steps, state, engaged = env.song_step, env.sim.state, env.sim.hit_state.engaged
        played = env.action.double().numpy() * self.scale + self.teachers[0].rest  # each rollout's last row
        rows = [t.label(int(steps[r]), state[r], engaged[r], played[r]) for r, t in enumerate(self.teachers)]
        return torch.as_tensor((np.stack(rows) - self.teachers[0].rest) / self.scale, dtype=torch.float32)


Labels = TableTeacher | CorrectiveTeacher


def needs_set_up(kind: str, task: TaskOptions) -> bool:
    """Whether the ``kind`` teacher of ``task`` reads the planner's set-up of the song. The corrective teacher
    of a player shown the stick schedule does not: it keeps that assignment, with the first waist feedback."""
    return kind == "table" or not task.observe_sticks


def make_teacher(kind: str, chain: ContactChain, task: TaskOptions, env: NativePlayEnv) -> Labels:
    """The ``kind`` teacher (``GeneralistOptions.teacher``) of a play env (a planner set-up: cached)."""
    if kind not in TEACHERS:
        raise ValueError(f"unknown teacher {kind!r}")
    cfg = task.planner_cfg()
    if not needs_set_up(kind, task):
        return CorrectiveTeacher(cfg, env, stick_assignment(chain, task), (cfg.params.waist_damping or (0.0,))[0])
    plan = Planner(chain, cfg, start_step=env.start_step, end_step=env.end_step, workers=1)
    if kind == "table":
        return TableTeacher(plan)
    return CorrectiveTeacher(cfg, env, plan.assignment, plan.waist_damping or 0.0)


class Recorder:
    """The rollout policy that records: the teacher's (or the actor's) action plus noise, each observation
    kept with the teacher's label."""

    def __init__(
        self, env: NativePlayEnv, teacher: Labels, actor: Actor | None, noise: torch.Tensor, gen: torch.Generator,
        progress: Callable[[int], None] | None = None,
    ):  # fmt: skip
        self.env, self.teacher, self.actor, self.noise, self.gen = env, teacher, actor, noise, gen
        self.progress = progress
        self.obs: list[torch.Tensor] = []
        self.labels: list[torch.Tensor] = []

    def __call__(self, obs: TensorDict) -> torch.Tensor:
        label = self.teacher.labels(self.env)
        self.obs.append(obs["actor"].clone())
        self.labels.append(label)
        if self.progress is not None:
            self.progress(self.env.num_envs)
        action = label if self.actor is None else self.actor(obs)
        return action + self.noise * torch.randn(action.shape, generator=self.gen)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``[R·S, D]`` observations and ``[R·S, 15]`` labels, rollout by rollout."""
        obs = torch.stack(self.obs, dim=1).flatten(0, 1)
        return obs.numpy().astype(np.float32), torch.stack(self.labels, dim=1).flatten(0, 1).numpy()


def record(
    chain: ContactChain,
    task: TaskOptions,
    actor: Actor | None,
    rollouts: int,
    noise_std: float,
    seed: int,
    teacher: str = "corrective",
    progress: Callable[[int], None] | None = None,
    world: Perturbation | None = None,
) -> Demo:
    """Play ``chain`` ``rollouts`` times (the teacher when ``actor`` is None), every visit labelled by the
    ``teacher`` (``progress``: called with the rollouts' steps after each step), in ``world`` (default nominal)."""
    env = cast(NativePlayEnv, make_env(chain, task, play=True, seed=seed, backend="native", num_envs=rollouts,
                                       perturbation=world))  # fmt: skip
    try:
        labels = make_teacher(teacher, chain, task, env)
        noise = torch.full((rollouts, 1), noise_std)
        noise[0] = 0.0
        rec = Recorder(env, labels, actor, noise, torch.Generator().manual_seed(seed), progress)
        ro = rollout(chain, task, rec, rollouts, backend="native", env=env, seed=seed)
    finally:
        env.close()
    f1 = np.array([timestep_prf(chain.targets, ro.executed(r)).f1 for r in range(rollouts)])
    return Demo(*rec.arrays(), f1)


def play_window(chain: ContactChain, task: TaskOptions) -> tuple[int, int]:
    """The song steps a full-song rollout of the play env plays (its ``start_step``, ``end_step``)."""
    seg = split_song(chain, task, play=True)[0]
    return seg.first_step - task.lead_in_steps, seg.last_step + task.tail_steps


def play_steps(chain: ContactChain, task: TaskOptions) -> int:
    """Control steps of one full-song rollout (a progress bar's unit)."""
    start, end = play_window(chain, task)
    return end - start + 1


@dataclass(frozen=True)
class RecordJob:
    """One song's demonstration, recorded into ``path`` (atomically) unless it is there: returns its F1s."""

    path: Path
    chain: ContactChain
    task: TaskOptions
    actor: Actor | None
    rollouts: int
    noise_std: float
    seed: int
    teacher: str
    world: Perturbation | None = None

    def __call__(self, progress: Callable[[int], None]) -> np.ndarray:
        demo = Demo.load(self.path)
        if demo is None:
            threads = torch.get_num_threads()
            torch.set_num_threads(1)  # a forked worker per core: no intra-op threads beside it
            try:
                demo = record(self.chain, self.task, self.actor, self.rollouts, self.noise_std, self.seed,
                              self.teacher, progress, self.world)  # fmt: skip
            finally:
                torch.set_num_threads(threads)
            demo.save(self.path)
        else:
            progress(self.rollouts * play_steps(self.chain, self.task))
        return demo.f1


def play_f1(chain: ContactChain, task: TaskOptions, actor: Actor, seed: int = 0) -> float:
    """Paper-metric F1 of ``actor`` (deterministic) on the whole song: no planner involved."""
    ro = rollout(chain, task, actor, 1, backend="native", seed=seed)
    return timestep_prf(chain.targets, ro.executed(0)).f1
