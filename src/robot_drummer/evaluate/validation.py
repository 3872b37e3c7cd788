"""Full-song validation during training, and the best checkpoint it keeps.

``robot-drummer train --eval-every N`` plays the whole song (every song of a
multi-song run) from rest with the actor being trained — deterministic
actions, one rollout, the native plain-MuJoCo backend that ``evaluate`` uses —
before the first PPO update and after every N-th iteration (and the last one).
It scores the performance with the paper metric and, when the mean F1 over the
run's songs beats the best so far, writes the actor as ``model_best.pt`` and its
scores as ``best.json`` (both atomically). ``evaluate --run`` then plays
``model_best.pt`` unless ``--checkpoint`` says otherwise.

Why: PPO's training F1 is measured with exploration noise on short segments,
and the deterministic full-song score is not monotone in the iterations (a
residual or warm-started actor can end below the planner it started from).
The selection uses the same score ``evaluate`` reports, on the song being
learned — what a musician wants (the best performance of this song the run
found), and how the project's training budgets are measured: the validation
rollouts' wall clock counts in ``--max-minutes``. For studies that compare
training methods, ``evaluate --checkpoint latest`` scores the last iteration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path

from robot_drummer.atomic import write_json
from robot_drummer.music.chain import ContactChain
from robot_drummer.runs import BEST_CHECKPOINT, BEST_FILE, read_best


class FullSongValidation:
    """Deterministic full-song rollouts of a runner's actor; keeps the best as ``model_best.pt``.

    ``chains``: the run's songs; ``task``: its TaskOptions (the play env is built
    from it as ``evaluate`` builds it). One native play env per song, built at
    the first validation (inside ``train``'s clock: a residual play env sets up
    its planner). Passed to :func:`robot_drummer.train.train` as ``validation``.
    """

    def __init__(self, chains: Sequence[ContactChain], task, run_dir: str | Path, device: str = "cpu") -> None:
        self.chains, self.task, self.run_dir, self.device = list(chains), task, Path(run_dir), device
        self.envs: list = []
        best = read_best(run_dir)  # a resumed run goes on from the best it kept
        self.best_f1 = float(best["f1"]) if best else -math.inf
        self.last_seconds = 0.0  # of the last validation (train keeps that much of its budget for a final one)

    def score(self, actor) -> list[dict]:
        """Per song: the paper-metric and onset scores of one deterministic full-song rollout."""
        from robot_drummer.evaluate.report import score_rollouts
        from robot_drummer.evaluate.rollout import make_play_env, rollout

        if not self.envs:
            self.envs = [make_play_env(c, self.task, 1, "native") for c in self.chains]

        def act(obs):
            return actor(obs.to(self.device), stochastic_output=False).to("cpu")

        was_training = actor.training
        actor.eval()
        try:
            out = []
            for chain, env in zip(self.chains, self.envs, strict=True):
                s = score_rollouts(rollout(chain, self.task, act, num_rollouts=1, env=env))["per_rollout"][0]
                out.append({k: float(s[k]) for k in ("f1", "precision", "recall", "onset_f1")})
            return out
        finally:
            actor.train(was_training)

    def __call__(self, runner, iterations_trained: int, wall_s: float) -> float:
        """Validate the runner's actor after ``iterations_trained`` PPO updates; the mean F1 over the songs."""
        t0 = time.time()
        per_song = self.score(runner.alg.get_policy())
        f1 = sum(s["f1"] for s in per_song) / len(per_song)
        if f1 > self.best_f1:
            self.best_f1 = f1
            runner.save(str(self.run_dir / BEST_CHECKPOINT))  # atomic (DrummerRunner.save)
            mean = {k: sum(s[k] for s in per_song) / len(per_song) for k in ("precision", "recall", "onset_f1")}
            write_json(
                self.run_dir / BEST_FILE,
                {"iterations_trained": iterations_trained, "f1": f1, **mean, "wall_s": round(wall_s, 2)}
                | ({"per_song": per_song} if len(per_song) > 1 else {}),
            )
        self.last_seconds = time.time() - t0
        return f1

    def close(self) -> None:
        for env in self.envs:
            env.close()
        self.envs = []
