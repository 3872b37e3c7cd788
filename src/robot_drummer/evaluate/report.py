"""Scores of rollouts: the paper's metric, onset F1, per-drum numbers, timing, mean ± std.

:func:`score_run` scores a trained run on each of its songs (a multi-song run:
every song on its own, one batch of full-song rollouts per song) or on songs given.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robot_drummer import __version__
from robot_drummer.evaluate.rollout import PEDAL_LIMBS, Backend, Rollouts, load_run_policy, rollout
from robot_drummer.metrics import (
    PRF,
    matched_velocities,
    mean_std,
    onset_prf,
    onsets_from_matrix,
    per_drum_timestep_prf,
    prf_from_counts,
    timestep_prf,
    timing_floor,
    timing_stats,
    two_stick_ceiling,
    velocity_onset_prf,
    velocity_stats,
)
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX, DRUMS, PEDALS
from robot_drummer.music.song import whole_kit_chain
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
    if ro.pedals is not None:  # the full kit: the feet's strikes too
        p = ro.pedals
        pedal_vel = ro.pedal_velocities(r)[steps]
        for d, name in enumerate(PEDALS):
            k = np.flatnonzero(p.hits[r][inside][:, d])
            times[name] = (steps[k] + p.substep[r][inside][k, d] / ro.decimation) / ro.chain.fps
            velocities[name] = pedal_vel[k, d]
    return times, velocities


def executed_onsets(ro: Rollouts, r: int) -> dict[str, np.ndarray]:
    """``{drum: onset times (s)}`` of rollout r (:func:`executed_notes`)."""
    return executed_notes(ro, r)[0]


def target_velocities(chain: ContactChain) -> dict[str, np.ndarray]:
    """``{drum: MIDI velocities}`` of the targets, in the order of :func:`onsets_from_matrix`'s times."""
    dense = chain.dense_velocities
    return {d: dense[np.flatnonzero(chain.targets[:, i] > 0), i] for i, d in enumerate(chain.drum_names)}


def scored_chain(ro: Rollouts) -> ContactChain:
    """What the rollouts are scored against: the song's chain, on the full kit with the feet's (DRUMS + PEDALS)."""
    return ro.chain if ro.pedals is None else whole_kit_chain(ro.chain, ro.pedals.feet.chain)


def executed_matrix(ro: Rollouts, r: int) -> np.ndarray:
    """``[T, D]`` what rollout r struck, over the columns of :func:`scored_chain`."""
    return ro.executed(r) if ro.pedals is None else ro.whole_kit(r)[1]


def full_kit_scores(ro: Rollouts, r: int, targets: np.ndarray, ex: np.ndarray) -> dict:
    """The full kit's extra scores of rollout r: P/R/F1 per limb (the sticks together: a score names no
    hand), and the articulation accuracy — of the hi-hat targets the sticks struck, the share played in
    the right state (closed, or open with the pedal up; the pedal's state at the end of the strike's
    control step); NaN when none was struck. ``targets``, ``ex``: :meth:`Rollouts.whole_kit` of rollout r."""
    assert ro.pedals is not None
    targets = targets > 0
    limbs = {"sticks": slice(0, len(DRUMS))} | {
        PEDAL_LIMBS[p]: slice(len(DRUMS) + i, len(DRUMS) + i + 1) for i, p in enumerate(PEDALS)
    }
    hihat = DRUM_INDEX["hihat"]
    struck = (targets[:, hihat] & ex[:, hihat]).astype(bool)
    right = ro.hihat_closed(r)[struck] != ro.pedals.feet.hihat_open[struck]
    return {
        "per_limb": {k: timestep_prf(targets[:, c], ex[:, c]).as_dict() for k, c in limbs.items()},
        "articulation_accuracy": float(right.mean()) if struck.any() else float("nan"),
        "hihat_struck": int(struck.sum()),
    }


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
    """Per-rollout scores and their mean ± std (the paper metric over the kit played: on the full kit,
    over the six stick drums and the two pedals, plus :func:`full_kit_scores`)."""
    chain = scored_chain(ro)
    names = chain.drum_names
    targets = chain.targets
    # Timing is measured against the MIDI onsets behind the targets, not the quantized steps.
    target_onsets = onsets_from_matrix(targets, chain.fps, times=chain.dense_onset_times, names=names)
    target_vel = target_velocities(chain)
    per_rollout: list[dict[str, Any]] = []  # JSON-like: numbers and nested dicts
    for r in range(ro.num_rollouts):
        ex = executed_matrix(ro, r)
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
                    for i, (d, p) in enumerate(per_drum_timestep_prf(targets, ex, names).items())
                },
                "timing": timing_stats(target_onsets, ex_on, window_s),
                **(full_kit_scores(ro, r, targets, ex) if ro.pedals is not None else {}),
            }
        )
    summary = {k: mean_std(x[k] for x in per_rollout) for k in KEYS + VELOCITY_KEYS}
    per_drum = {
        d: {k: mean_std(x["per_drum"][d][k] for x in per_rollout) for k in ("precision", "recall", "f1", "onset_f1")}
        | {"targets": per_rollout[0]["per_drum"][d]["targets"]}
        for d in names
    }
    if ro.pedals is not None:
        summary |= _full_kit_summary(per_rollout, ro)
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
        "two_stick_ceiling_f1": _ceiling(targets, len(DRUMS)).f1,
        # The timing error that perfect play in the metric's steps still has (onsets quantized up).
        "timing_floor_s": timing_floor(*_target_cells(chain), chain.fps),
    }


def _ceiling(targets: np.ndarray, sticks_cols: int) -> PRF:
    """The two-stick ceiling of the stick columns; the pedals (one per foot) can all be played."""
    c = two_stick_ceiling(targets[:, :sticks_cols])
    feet = int((targets[:, sticks_cols:] > 0).sum())
    return prf_from_counts(c.tp + feet, 0, c.fn)


def _full_kit_summary(per_rollout: list[dict], ro: Rollouts) -> dict:
    """Mean ± std over rollouts of the full kit's scores; the feet planner's late presses."""
    limbs = per_rollout[0]["per_limb"]
    return {
        "kit": "full",
        "per_limb": {
            k: {m: mean_std(x["per_limb"][k][m] for x in per_rollout) for m in ("precision", "recall", "f1")}
            for k in limbs
        },
        # Over the rollouts that struck a hi-hat target (NaN: none did, or the song has none).
        "articulation_accuracy": mean_std(
            x["articulation_accuracy"] for x in per_rollout if not np.isnan(x["articulation_accuracy"])
        ),
        "feet_plan": ro.pedals.plan if ro.pedals is not None else None,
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
