"""The drumming runner: mjlab's on-policy runner with atomic checkpoints, training F1 and a NaN/Inf guard.

:class:`DrummerRunner` is what ``robot-drummer train`` and mjlab's own
``train RobotDrummer-G1-v0`` use. Its logger writes, after rsl_rl's
statistics, the paper's P/R/F1 of the song steps played during the
iteration (``Drumming/train_f1`` …) — pooled TP/FP/FN from the song command,
turned into scores by the same :func:`~robot_drummer.metrics.prf_from_counts`
that ``evaluate`` uses — and then calls the registered iteration callbacks.
A multi-song run also logs each song's score (``Drumming/train_f1/<song>`` …;
the callbacks find them in :attr:`DrummingLogger.song_scores`).

Resume (:meth:`DrummingLogger.resume`; ``train`` has already cut the
TensorBoard history at the checkpoint, :func:`robot_drummer.train.truncate_events`): until rsl_rl's episode
buffer (the last 100 episodes) has refilled, ``Train/mean_reward`` and
``Train/mean_episode_length`` are not logged (a mean of the first few short
episodes after a restart would mislead).

NaN/Inf guard: every env step's actions, observations (per group; the term
is named), rewards and joint state (the physics state: the drummer's joint
positions and velocities), every update's losses and the policy's parameters
after it are checked; the first non-finite value stops training with
:class:`NonFiniteError` naming the iteration and what went non-finite, before
the iteration is logged or saved. :meth:`DrummerRunner.save` refuses
non-finite parameters too, so no non-finite checkpoint is ever written.
rsl_rl's own ``check_for_nan`` looks at NaN only (not Inf) and names no
iteration; mjlab's ``NanGuardCfg`` dumps simulation states for debugging and
stays off.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
from collections import deque
from collections.abc import Callable
from typing import Any

import torch
from mjlab.rl import MjlabOnPolicyRunner
from rsl_rl.utils.logger import Logger

from robot_drummer.mdp.song import SongTimeline
from robot_drummer.metrics import PRF, prf_from_counts
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND

IterationCallback = Callable[[int, PRF, Logger], None]


def song_state(env) -> SongTimeline:
    """The song state of a training env of either backend (mjlab: its song command; native: ``env.song``)."""
    base = env.unwrapped
    song = getattr(base, "song", None)
    if isinstance(song, SongTimeline):
        return song
    return base.command_manager.get_term(SONG_COMMAND)


def joint_state(env) -> tuple[torch.Tensor, torch.Tensor]:
    """(joint positions, joint velocities) of a training env of either backend (the physics state)."""
    base = env.unwrapped
    sim = getattr(base, "sim", None)
    if getattr(base, "backend", None) == "native" and sim is not None:
        return torch.from_numpy(sim.joint_pos), torch.from_numpy(sim.joint_vel)
    data = base.scene["robot"].data
    return data.joint_pos, data.joint_vel


def observation_values(env, group: str) -> dict[str, torch.Tensor]:
    """Each observation term of ``group`` recomputed, by name (a term that fails to compute is left out)."""
    base = env.unwrapped
    if getattr(base, "backend", None) == "native":
        return base.term_values()
    manager = base.observation_manager
    out = {}
    for name in manager.active_terms.get(group, []):
        cfg = manager.get_term_cfg(group, name)
        with contextlib.suppress(Exception):
            out[name] = torch.as_tensor(cfg.func(base, **cfg.params))
    return out


class DrummingLogger(Logger):
    """rsl_rl's logger, quiet on stdout, plus training F1 and per-iteration callbacks."""

    def __init__(self, song: SongTimeline, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.song = song
        self.callbacks: list[IterationCallback] = []
        self.last_logged: int | None = None  # the last iteration logged
        self.refilling = False  # resume: episode statistics withheld until the buffer is full again
        self.song_scores: dict[str, PRF] = {}  # the last iteration's score per song (name → P/R/F1)

    def resume(self) -> None:
        """The run continues after a checkpoint: episode statistics are withheld until the buffer refills."""
        self.refilling = True

    @property
    def episode_stats_ready(self) -> bool:
        """False while the episode buffer refills after a resume (then mean reward is reported empty)."""
        if self.refilling and len(self.rewbuffer) >= (self.rewbuffer.maxlen or 0):
            self.refilling = False
        return not self.refilling and len(self.rewbuffer) > 0

    def log(
        self,
        it: int,
        start_it: int,
        total_it: int,
        collect_time: float,
        learn_time: float,
        loss_dict: dict,
        learning_rate: float,
        action_std: torch.Tensor,
        rnd_weight: float | None,
        print_minimal: bool = False,
        width: int = 80,
        pad: int = 40,
    ) -> None:
        hidden = None
        if not self.episode_stats_ready and len(self.rewbuffer):  # rsl_rl logs any non-empty buffer
            hidden = self.rewbuffer, self.lenbuffer
            self.rewbuffer, self.lenbuffer = deque(maxlen=hidden[0].maxlen), deque(maxlen=hidden[1].maxlen)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl's per-iteration wall of text
                super().log(
                    it,
                    start_it,
                    total_it,
                    collect_time,
                    learn_time,
                    loss_dict,
                    learning_rate,
                    action_std,
                    rnd_weight,
                    print_minimal=print_minimal,
                    width=width,
                    pad=pad,
                )
        finally:
            if hidden is not None:
                self.rewbuffer, self.lenbuffer = hidden
        self.last_logged = it
        per_song = self.song.pop_song_counts()
        score = prf_from_counts(*(sum(c) for c in zip(*per_song, strict=True)))
        self.song_scores = {
            name: prf_from_counts(*counts) for name, counts in zip(self.song.song_names, per_song, strict=True)
        }
        if self.writer is not None:
            self.writer.add_scalar("Drumming/train_f1", score.f1, it)
            self.writer.add_scalar("Drumming/train_precision", score.precision, it)
            self.writer.add_scalar("Drumming/train_recall", score.recall, it)
            if len(self.song_scores) > 1:
                for name, s in self.song_scores.items():
                    self.writer.add_scalar(f"Drumming/train_f1/{name}", s.f1, it)
                    self.writer.add_scalar(f"Drumming/train_precision/{name}", s.precision, it)
                    self.writer.add_scalar(f"Drumming/train_recall/{name}", s.recall, it)
        for callback in self.callbacks:
            callback(it, score, self)


class NonFiniteError(RuntimeError):
    """Training produced a NaN/Inf; the message names the iteration and what went non-finite (one line)."""

    exit_status = 1  # the CLI reports it in one line (not a usage error)


def non_finite(x: torch.Tensor) -> str | None:
    """None if every value is finite, else a short description ("NaN in 3 of 120 values")."""
    bad = ~torch.isfinite(x)
    n = int(bad.sum())
    if not n:
        return None
    kinds = [k for k, m in (("NaN", torch.isnan(x)), ("Inf", torch.isinf(x))) if bool(m.any())]
    return f"{'/'.join(kinds)} in {n} of {x.numel()} values"


class DrummerRunner(MjlabOnPolicyRunner):
    """mjlab's runner with atomic checkpoint writes, :class:`DrummingLogger` and the NaN/Inf guard."""

    logger: DrummingLogger
    critic_warmup: int = 0  # iterations < this update only the critic (PPOOptions.critic_warmup)

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
        super().__init__(env, train_cfg, log_dir, device)
        self.logger = DrummingLogger(
            song_state(env),
            log_dir=log_dir,
            cfg=self.cfg,
            env_cfg=self.env.cfg,
            num_envs=self.env.num_envs,
            is_distributed=self.is_distributed,
            gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank,
            device=self.device,
        )
        self._guard()

    # ------------------------------------------------------------- NaN/Inf guard
    @property
    def iteration(self) -> int:
        """The iteration being collected or updated (for the guard's message)."""
        last = self.logger.last_logged
        return self.current_learning_iteration if last is None else last + 1

    def _fail(self, what: str) -> None:
        raise NonFiniteError(f"training stopped at iteration {self.iteration}: {what}")

    def _guard(self) -> None:
        """Wrap env.step and alg.update (instance attributes) with finiteness checks."""
        env_step, alg_update = self.env.step, self.alg.update

        def step(actions: torch.Tensor):
            if bad := non_finite(actions):
                self._fail(f"non-finite actions from the policy ({bad})")
            obs, rewards, dones, extras = env_step(actions)
            for key in obs.keys():
                if bad := non_finite(obs[key]):
                    group = key if isinstance(key, str) else "/".join(key)
                    self._fail(f"non-finite observation {self._obs_terms(group)} ({bad})")
            if bad := non_finite(rewards):
                self._fail(f"non-finite rewards ({bad})")
            for name, x in zip(("joint positions", "joint velocities"), joint_state(self.env), strict=True):
                if bad := non_finite(x):
                    self._fail(f"non-finite physics state: {name} ({bad})")
            return obs, rewards, dones, extras

        def update():
            # Critic warm-up: no gradient reaches the actor, so Adam skips it and its KL stays 0.
            frozen = list(self.alg.actor.parameters()) if self.iteration < self.critic_warmup else []
            for p in frozen:
                p.requires_grad_(False)
            try:
                losses = alg_update()
            finally:
                for p in frozen:
                    p.requires_grad_(True)
            bad = [k for k, v in losses.items() if not math.isfinite(float(v))]
            if bad:
                self._fail(f"non-finite losses {', '.join(bad)}")
            if bad := self._non_finite_parameters():
                self._fail(f"non-finite parameters after the update ({bad})")
            return losses

        self.env.step = step
        self.alg.update = update

    def _obs_terms(self, group: str) -> str:
        """The group and its non-finite terms (recomputed from the env's observation terms), e.g. actor/stick_tips."""
        names = [name for name, x in observation_values(self.env, group).items() if non_finite(x)]
        return f"{group}/{','.join(names)}" if names else f"group {group}"

    def _non_finite_parameters(self) -> str | None:
        models = {"actor": self.alg.actor, "critic": self.alg.critic}
        for model_name, model in models.items():
            for name, p in model.state_dict().items():
                if p.is_floating_point() and (bad := non_finite(p)):
                    return f"{model_name}.{name}: {bad}"
        return None

    def save(self, path: str, infos=None) -> None:
        # Never a non-finite checkpoint: the last good one stays the latest.
        if bad := self._non_finite_parameters():
            self._fail(f"non-finite parameters ({bad}); {os.path.basename(path)} not written")
        # A run killed mid-save keeps its previous checkpoint, never half a file.
        tmp = path + ".tmp"
        super().save(tmp, infos)
        os.replace(tmp, path)
