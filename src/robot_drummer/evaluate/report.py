"""Scores of rollouts: the paper's metric, onset F1, per-drum numbers, timing, mean ± std.

:func:`score_run` scores a trained run on each of its songs (a multi-song run:
every song on its own, one batch of full-song rollouts per song) or on songs given.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robot_drummer import __version__
from robot_drummer.evaluate.rollout import Backend, Rollouts, load_run_policy, rollout
from robot_drummer.metrics import (
    matched_velocities,
    mean_std,
    onset_prf,
    onsets_from_matrix,
    per_drum_timestep_prf,
    timestep_prf,
    timing_floor,
    timing_stats,
    two_stick_ceiling,
    velocity_onset_prf,
    velocity_stats,
)
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUMS
from robot_drummer.options.perturb import Perturbation
from robot_drummer.runs import load_run_chains

KEYS = ("precision", "recall", "f1", "onset_f1")
# Dynamics (functional.velocity; metrics.velocity_stats, velocity_onset_prf): mean ± std over rollouts.
VELOCITY_KEYS = ("velocity_mae", "velocity_pearson", "velocity_spearman", "velocity_onset_f1")


def executed_notes(ro: Rollouts, r: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """``({drum: onset times (s)}, {drum: their MIDI velocities})`` of rollout r, at physics-substep
    resolution, inside the song.

    A drum struck by both sticks in one step counts once (as in the step
    metric), at the earlier of the two onsets, with the harder strike's velocity
    (as :meth:`Rollouts.velocities` and the velocity reward).
    """
    inside = (ro.steps >= 0) & (ro.steps < ro.chain.num_steps)
    hit = ro.hits[r][inside]  # [S, 2, 6]
    sub = np.where(hit, ro.substep[r][inside], ro.decimation).min(axis=1)  # [S, 6]
    played = ro.velocities(r)[ro.steps[inside]]  # [S, 6]
    steps = ro.steps[inside]
    times, velocities = {}, {}
    for d, name in enumerate(DRUMS):
        k = np.flatnonzero(hit[:, :, d].any(axis=1))
        times[name] = (steps[k] + sub[k, d] / ro.decimation) / ro.chain.fps
        velocities[name] = played[k, d]
    return times, velocities


def executed_onsets(ro: Rollouts, r: int) -> dict[str, np.ndarray]:
    """``{drum: onset times (s)}`` of rollout r (:func:`executed_notes`)."""
    return executed_notes(ro, r)[0]


def target_velocities(chain: ContactChain) -> dict[str, np.ndarray]:
    """``{drum: MIDI velocities}`` of the targets, in the order of :func:`onsets_from_matrix`'s times."""
    dense = chain.dense_velocities
    return {d: dense[np.flatnonzero(chain.targets[:, i] > 0), i] for i, d in enumerate(DRUMS)}


def dynamics(target_on, target_vel, ex_on, ex_vel, window_s: float) -> dict[str, float]:
    """Velocity MAE and correlations of the matched onsets, and the velocity-aware onset F1."""
    stats = velocity_stats(*matched_velocities(target_on, target_vel, ex_on, ex_vel, window_s))
    prf = velocity_onset_prf(target_on, target_vel, ex_on, ex_vel, window_s)
    return {
        "velocity_mae": stats["mae"],
        "velocity_pearson": stats["pearson"],
        "velocity_spearman": stats["spearman"],
        "velocity_onset_f1": prf.f1,
    }


def score_rollouts(ro: Rollouts, window_s: float = 0.05) -> dict:
    """Per-rollout scores and their mean ± std."""
    targets = ro.chain.targets
    # Timing is measured against the MIDI onsets behind the targets, not the quantized steps.
    target_onsets = onsets_from_matrix(targets, ro.chain.fps, times=ro.chain.dense_onset_times)
    target_vel = target_velocities(ro.chain)
    per_rollout: list[dict[str, Any]] = []  # JSON-like: numbers and nested dicts
    for r in range(ro.num_rollouts):
        ex = ro.executed(r)
        step = timestep_prf(targets, ex)
        ex_on, ex_vel = executed_notes(ro, r)
        onset, onset_per = onset_prf(target_onsets, ex_on, window_s)
        per_rollout.append(
            {
                "precision": step.precision,
                "recall": step.recall,
                "f1": step.f1,
                "onset_f1": onset.f1,
                "onset_precision": onset.precision,
                "onset_recall": onset.recall,
                **dynamics(target_onsets, target_vel, ex_on, ex_vel, window_s),
                "tp": step.tp,
                "fp": step.fp,
                "fn": step.fn,
                "per_drum": {
                    d: {
                        "precision": p.precision,
                        "recall": p.recall,
                        "f1": p.f1,
                        "onset_f1": onset_per[d].f1,
                        "targets": int(targets[:, i].sum()),
                    }
                    for i, (d, p) in enumerate(per_drum_timestep_prf(targets, ex).items())
                },
                "timing": timing_stats(target_onsets, ex_on, window_s),
            }
        )
    summary = {k: mean_std(x[k] for x in per_rollout) for k in KEYS + VELOCITY_KEYS}
    per_drum = {
        d: {k: mean_std(x["per_drum"][d][k] for x in per_rollout) for k in ("precision", "recall", "f1", "onset_f1")}
        | {"targets": per_rollout[0]["per_drum"][d]["targets"]}
        for d in DRUMS
    }
    timing = [x["timing"] for x in per_rollout if x["timing"]["matched"]]
    return {
        **summary,
        "per_drum": per_drum,
        "timing": {
            "mean_s": mean_std(t["mean_s"] for t in timing)["mean"] if timing else float("nan"),
            "std_s": mean_std(t["std_s"] for t in timing)["mean"] if timing else float("nan"),
        },
        "rollouts": len(per_rollout),
        "onset_window_s": window_s,
        "per_rollout": per_rollout,
        "policy": ro.policy,
        # What no two sticks can do (drums beyond two in one step): read the F1 against it.
        "two_stick_ceiling_f1": two_stick_ceiling(targets).f1,
        # The timing error that perfect play in the metric's steps still has (onsets quantized up).
        "timing_floor_s": timing_floor(*_target_cells(ro.chain), ro.chain.fps),
    }


def _target_cells(chain: ContactChain) -> tuple[np.ndarray, np.ndarray]:
    """Control step and MIDI onset time of every (step, drum) target of a chain, ``[N]`` each."""
    steps, drums = np.nonzero(chain.targets > 0)
    return steps, chain.dense_onset_times[steps, drums]


def combine_runs(run_scores: list[dict]) -> dict:
    """Mean ± std over runs (seeds) of each run's mean score."""
    return {k: mean_std(s[k]["mean"] for s in run_scores) for k in KEYS}


def report(song: str, run_scores: dict[str, dict]) -> dict:
    """The JSON report of ``robot-drummer evaluate``."""
    scores = list(run_scores.values())
    overall = scores[0] if len(scores) == 1 else combine_runs(scores)
    return {
        "version": __version__,
        "song": song,
        **{k: overall[k] for k in KEYS},
        "runs": run_scores,
        "num_runs": len(scores),
    }


def score_run(
    run_dir,
    songs: dict[str, ContactChain] | None = None,
    num_rollouts: int = 20,
    device: str = "cpu",
    seed: int = 0,
    backend: Backend | None = None,
    window_s: float = 0.05,
    stochastic: bool = False,
    progress: bool = False,
    checkpoint: str | None = None,
    perturbation: Perturbation | None = None,
) -> dict[str, dict]:
    """``{song: scores}`` of a run's policy on each of its songs, or on ``songs`` ({song argument: chain}).

    ``checkpoint``: as :func:`robot_drummer.runs.resolve_checkpoint` (default: model_best.pt, else the latest);
    ``perturbation``: a perturbed world to play in.
    """
    cfg, _, policy = load_run_policy(run_dir, device=device, stochastic=stochastic, checkpoint=checkpoint)
    if songs is None:
        _, chains = load_run_chains(run_dir)
        songs = dict(zip(cfg.songs, chains, strict=True))
    out = {}
    for spec, chain in songs.items():
        ro = rollout(
            chain, cfg.task, policy, num_rollouts, device, seed, backend, progress=progress, perturbation=perturbation
        )
        out[spec] = score_rollouts(ro, window_s) | {"backend": ro.backend, "checkpoint": policy.checkpoint.name}
    return out
