"""The options commands share, each declared once as a dataclass field (its flag generated like a run's).

``--device``, ``--gpu-ids``, ``--no-progress``, ``--seed`` (of rollouts), ``--checkpoint``,
``--run-dir``/``--resume`` and the song-reading ``--mapping`` are fields here; ``--backend``,
``--merge-articulations`` and ``--kit`` are the run's own fields (``RunConfig.backend``,
``RunConfig.merge_articulations``, ``TaskOptions.drum_kit``), read from there; ``--planner-timing``
and ``--no-planner-dynamics`` are :class:`~robot_drummer.options.evaluate.BaselineOptions`'.
A command picks the ones it has (``cli.common.add_options``); the flags that are no option
of anything (a positional song, ``--iterations``, ``--rollouts``, …) stay with their command.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from robot_drummer.options.fields import knob

Device = Literal["cpu", "cuda"]
DEVICES: tuple[str, ...] = get_args(Device)


@dataclass
class DeviceOptions:
    """Where a command computes."""

    device: Device = knob("cpu", "cpu, or cuda (an NVIDIA GPU)")
    gpu_ids: tuple[int, ...] | None = knob(
        None, "with --device cuda: the GPU index (one; several → mjlab's launcher, docs/training.md)", shown="0"
    )


@dataclass
class ProgressOptions:
    no_progress: bool = knob(False, "no progress bars")


@dataclass
class RolloutOptions:
    """How evaluate, play and view roll a policy out."""

    seed: int = knob(0, "seed of the rollouts (the random policy, sampled actions, perturbed worlds)")
    stochastic: bool = knob(False, "sample actions instead of the mean action")


@dataclass
class CheckpointOptions:
    checkpoint: str | None = knob(
        None,
        "of a run: best, latest, iteration N, model_N.pt or a path",
        shown="model_best.pt if training kept one (train --eval-every), else the latest",
        metavar="CKPT",
    )


@dataclass
class RunDirOptions:
    """Where a command that writes a run writes it (train, generalist)."""

    run_dir: str | None = knob(None, "where to write the run", shown="runs/<name>-<time>")
    resume: str | None = knob(
        None, "continue the run in RUN_DIR where it stopped, with the settings it was started with", metavar="RUN_DIR"
    )


@dataclass
class SongOptions:
    """How a command reads MIDI notes as drums (with ``--merge-articulations`` and ``--kit``)."""

    mapping: str | None = knob(None, "TOML file overriding the note → drum mapping", metavar="F")
