"""Full-song validation during training, and the best checkpoint it keeps.

``robot-drummer train --eval-every N`` plays the whole song (every song of a
multi-song run) from rest with the actor being trained — deterministic
actions, one rollout, the native plain-MuJoCo backend that ``evaluate`` uses —
before the first PPO update and after every N-th iteration (and the last one).
It scores the performance with the paper metric and, when the run's selection
score beats the best so far, writes the actor as ``model_best.pt`` and its
scores as ``best.json`` (both atomically). ``evaluate --run`` then plays
``model_best.pt`` unless ``--checkpoint`` says otherwise.

The selection score: in the nominal world, the mean F1 over the run's songs.
A run trained with domain randomization (``task.randomize`` > 0) is validated
in every world of the robustness suite (``evaluate --perturb robustness``: the
nominal world, each perturbation alone, all together; one rollout each, all
worlds in one batched play env, each seeded as ``evaluate`` seeds it) and
selected by :func:`robust_score`: the mean F1 over the suite's worlds, for a
checkpoint whose nominal F1 is within :data:`NOMINAL_SLACK` of the guide's (the
run's first validation, before the first update, of a residual or warm-started
run; a run from scratch has no floor); a checkpoint below that floor scores
below every one above it. The guide is scored the same way, so it is kept only
if it is also the most robust.

Why: PPO's training F1 is measured with exploration noise on short segments,
and the deterministic full-song score is not monotone in the iterations (a
residual or warm-started actor can end below the planner it started from).
The selection uses the same score ``evaluate`` reports, on the song being
learned — what a musician wants (the best performance of this song the run
found), and how the project's training budgets are measured: the validation
rollouts' wall clock counts in ``--max-minutes``. A randomized run is trained
to be robust, and a nominal tie (the guide at F1 1.000 and a robust policy at
1.000) must not keep the brittle one. For studies that compare training
methods, ``evaluate --checkpoint latest`` scores the last iteration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from robot_drummer.atomic import write_json
from robot_drummer.music.chain import ContactChain
from robot_drummer.options.perturb import Perturbation, suite
from robot_drummer.runs import BEST_CHECKPOINT, BEST_FILE, read_best

NOMINAL = "nominal"
SUITE = "robustness"  # the suite a randomized run is validated in
# How far below the run's first nominal validation (the guide's) a checkpoint's nominal F1 may be and
# still be selected for its robustness: robustness must not cost nominal F1.
NOMINAL_SLACK = 0.02


def robust_score(f1: Mapping[str, float], floor: float | None) -> float:
    """The selection score of a checkpoint validated in several worlds (``f1``: world → F1, with
    ``"nominal"``): the mean F1 over the worlds when the nominal F1 is at least ``floor``; else the
    nominal F1 − 1, below every checkpoint that meets the floor (and ordered by nominal F1 among
    those that do not; None: no floor). One world (the nominal one): its F1."""
    if len(f1) == 1:
        return float(f1[NOMINAL])
    if floor is not None and f1[NOMINAL] < floor:
        return float(f1[NOMINAL]) - 1.0
    return sum(f1.values()) / len(f1)


def column(world: str) -> str:
    """progress.csv's column of a world's validation F1."""
    return f"eval_f1[{world}]"


class FullSongValidation:
    """Deterministic full-song rollouts of a runner's actor; keeps the best as ``model_best.pt``.

    ``chains``: the run's songs; ``task``: its TaskOptions (the play env is built
    from it as ``evaluate`` builds it). ``worlds``: (name, perturbation) pairs to
    validate in (default: the nominal world; :meth:`for_run`: the suite's for a
    randomized run). ``guided``: the first validation is a guide's, whose nominal
    F1 sets the floor (False: no floor). One native play env per song, all worlds in it, built at the
    first validation (inside ``train``'s clock: a residual play env sets up its
    planner). Passed to :func:`robot_drummer.train.train` as ``validation``.
    """

    def __init__(
        self,
        chains: Sequence[ContactChain],
        task,
        run_dir: str | Path,
        device: str = "cpu",
        worlds: Sequence[tuple[str, Perturbation]] | None = None,
        guided: bool = True,
    ) -> None:
        self.chains, self.task, self.run_dir, self.device = list(chains), task, Path(run_dir), device
        self.worlds = list(worlds) if worlds else [(NOMINAL, Perturbation())]
        if self.worlds[0][0] != NOMINAL:
            raise ValueError("the first world of a validation is the nominal one")
        self.envs: list = []
        best = read_best(run_dir)  # a resumed run goes on from the best it kept, and from its floor
        self.best_score = float(best.get("score", best["f1"])) if best else -math.inf
        self.guided = guided
        self.floor: float | None = best.get("floor") if best else None
        self.started = best is not None  # the floor is set (a resumed run: by its first validation)
        self.last_seconds = 0.0  # of the last validation (train keeps that much of its budget for a final one)
        self.last_columns: dict[str, float] = {}  # the last validation's per-world F1 and score (progress.csv)

    @classmethod
    def for_run(cls, cfg, chains: Sequence[ContactChain], run_dir: str | Path) -> FullSongValidation | None:
        """The validation a run's config asks for (None: ``eval_every`` 0): the robustness suite's worlds
        for a run with domain randomization, the nominal world otherwise."""
        if cfg.eval_every < 1:
            return None
        worlds = suite(SUITE) if cfg.task.randomize > 0 else None
        return cls(chains, cfg.task, run_dir, cfg.device, worlds, guided=cfg.task.guidance != "none")

    @property
    def columns(self) -> tuple[str, ...]:
        """The extra progress.csv columns of this validation (none in the nominal world alone)."""
        if len(self.worlds) == 1:
            return ()
        return (*(column(name) for name, _ in self.worlds), "eval_score")

    def score(self, actor) -> list[dict[str, dict[str, float]]]:
        """Per song, per world: the paper-metric and onset scores of one deterministic full-song rollout."""
        from robot_drummer.evaluate.report import score_rollouts
        from robot_drummer.evaluate.rollout import make_play_env, rollout

        names = [name for name, _ in self.worlds]
        if not self.envs:
            worlds = [p for _, p in self.worlds] if len(self.worlds) > 1 else None
            self.envs = [make_play_env(c, self.task, len(names), "native", worlds=worlds) for c in self.chains]

        def act(obs):
            return actor(obs.to(self.device), stochastic_output=False).to("cpu")

        was_training = actor.training
        actor.eval()
        try:
            out = []
            for chain, env in zip(self.chains, self.envs, strict=True):
                per = score_rollouts(rollout(chain, self.task, act, num_rollouts=len(names), env=env))["per_rollout"]
                keys = ("f1", "precision", "recall", "onset_f1")
                out.append({name: {k: float(s[k]) for k in keys} for name, s in zip(names, per, strict=True)})
            return out
        finally:
            actor.train(was_training)

    def __call__(self, runner, iterations_trained: int, wall_s: float) -> float:
        """Validate the runner's actor after ``iterations_trained`` PPO updates; the mean F1 over the songs
        in the nominal world (the other worlds' and the selection score: :attr:`last_columns`)."""
        t0 = time.time()
        per_song = self.score(runner.alg.get_policy())
        f1 = {name: sum(s[name]["f1"] for s in per_song) / len(per_song) for name, _ in self.worlds}
        if not self.started:  # the run's first validation (a guided run's: the guide) sets the nominal floor
            self.started = True
            self.floor = f1[NOMINAL] - NOMINAL_SLACK if self.guided else None
        score = robust_score(f1, self.floor)
        self.last_columns = {column(w): v for w, v in f1.items()} | {"eval_score": score} if self.columns else {}
        if score > self.best_score:
            self.best_score = score
            runner.save(str(self.run_dir / BEST_CHECKPOINT))  # atomic (DrummerRunner.save)
            nominal = [s[NOMINAL] for s in per_song]
            mean = {k: sum(s[k] for s in nominal) / len(nominal) for k in ("precision", "recall", "onset_f1")}
            record: dict[str, Any] = {
                "iterations_trained": iterations_trained,
                "f1": f1[NOMINAL],
                **mean,
                "wall_s": round(wall_s, 2),
            }
            if len(per_song) > 1:
                record["per_song"] = nominal
            if len(self.worlds) > 1:
                record |= {"score": score, "floor": self.floor, "worlds": f1}
            write_json(self.run_dir / BEST_FILE, record)
        self.last_seconds = time.time() - t0
        return f1[NOMINAL]

    def close(self) -> None:
        for env in self.envs:
            env.close()
        self.envs = []
