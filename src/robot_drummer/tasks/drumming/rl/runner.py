"""The drumming runner: mjlab's on-policy runner with atomic checkpoints and training F1.

:class:`DrummerRunner` is what ``robot-drummer train`` and mjlab's own
``train RobotDrummer-G1-v0`` use. Its logger writes, after rsl_rl's
statistics, the paper's P/R/F1 of the song steps played during the
iteration (``Drumming/train_f1`` …) — pooled TP/FP/FN from the song command,
turned into scores by the same :func:`~robot_drummer.evaluate.metrics.prf_from_counts`
that ``evaluate`` uses — and then calls the registered iteration callbacks.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Callable
from typing import Any

import torch
from mjlab.rl import MjlabOnPolicyRunner
from rsl_rl.utils.logger import Logger

from robot_drummer.evaluate.metrics import PRF, prf_from_counts
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND, SongCommand

IterationCallback = Callable[[int, PRF, Logger], None]


class DrummingLogger(Logger):
    """rsl_rl's logger, quiet on stdout, plus training F1 and per-iteration callbacks."""

    def __init__(self, song: SongCommand, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.song = song
        self.callbacks: list[IterationCallback] = []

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
        score = prf_from_counts(*self.song.pop_counts())
        if self.writer is not None:
            self.writer.add_scalar("Drumming/train_f1", score.f1, it)
            self.writer.add_scalar("Drumming/train_precision", score.precision, it)
            self.writer.add_scalar("Drumming/train_recall", score.recall, it)
        for callback in self.callbacks:
            callback(it, score, self)


class DrummerRunner(MjlabOnPolicyRunner):
    """mjlab's runner with atomic checkpoint writes and :class:`DrummingLogger`."""

    logger: DrummingLogger

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
        super().__init__(env, train_cfg, log_dir, device)
        song = env.unwrapped.command_manager.get_term(SONG_COMMAND)
        self.logger = DrummingLogger(
            song,
            log_dir=log_dir,
            cfg=self.cfg,
            env_cfg=self.env.cfg,
            num_envs=self.env.num_envs,
            is_distributed=self.is_distributed,
            gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank,
            device=self.device,
        )

    def save(self, path: str, infos=None) -> None:
        # A run killed mid-save keeps its previous checkpoint, never half a file.
        tmp = path + ".tmp"
        super().save(tmp, infos)
        os.replace(tmp, path)
