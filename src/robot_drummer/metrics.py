"""Performance metrics: pure functions on target and hit arrays, inputs validated.

* :func:`timestep_prf` — the paper's metric. Every (control step, drum) pair is
  one decision: TP = hit and targeted, FP = hit and not targeted, FN =
  targeted and not hit, **pooled over all steps of the song**; precision =
  TP/(TP+FP), recall = TP/(TP+FN), F1 their harmonic mean. Per-step F1s are
  *not* averaged (that would inflate scores on sparse music, where most steps
  are empty).
* :func:`onset_prf` — onset F1 with a tolerance window (±50 ms by default),
  per drum: executed onsets are matched one-to-one to target onsets within
  the window with a maximum matching (as mir_eval's onset evaluation); the
  per-drum counts are pooled for the overall score. Musically closer to what
  a listener hears: a strike one control step early is wrong for the paper's
  metric but right here.
* :func:`timing_stats` — mean and spread of executed − target onset time of
  matched strikes.
* :func:`matched_velocities` / :func:`velocity_stats` — dynamics: the target
  and played MIDI velocities of the onsets :func:`onset_prf` matches, their
  mean absolute error (MIDI units) and Pearson and Spearman correlations.
* :func:`velocity_onset_prf` — velocity-aware onset F1: a matched onset counts
  only if its velocity is right, after the global linear rescaling of
  mir_eval's transcription-with-velocity metric (target velocities scaled to
  [0, 1] by their range, played ones fitted to them by least squares, a
  tolerance of 0.1 on that scale); computed by ``mir_eval`` itself.
* :func:`two_stick_ceiling` — the best paper-metric score any performance with
  two sticks could get: a control step asking for more than two drums can
  have at most two of them hit.
* :func:`timing_floor` — the mean timing error of a performance that scores
  every target in its step as early as the step allows: the paper's metric
  wants a MIDI onset quantized up to the next step struck in that step, so at
  least that much late (timing's counterpart of the ceiling).

Conventions for empty inputs: precision is 1 when nothing was played (no
false strike was made), recall is 1 when nothing was asked, and F1 is 1 when
both are empty; otherwise F1 = 0 if P+R = 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from robot_drummer.music.kit import DRUMS, PEDALS

KIT_DRUMS = DRUMS + PEDALS  # every drum a score can name (the full kit's pedals after the stick drums)


def _names(*dicts: dict) -> tuple[str, ...]:
    """The drums the onset dicts are over: the six stick drums, and the pedals if any dict has them."""
    unknown = set().union(*dicts) - set(KIT_DRUMS)
    if unknown:
        raise ValueError(f"unknown drums: {sorted(unknown)}")
    return DRUMS + tuple(p for p in PEDALS if any(p in d for d in dicts))


@dataclass(frozen=True)
class PRF:
    precision: float
    recall: float
    f1: float
    tp: int
    fp: int
    fn: int

    def as_dict(self) -> dict:
        return asdict(self)


def prf_from_counts(tp: int, fp: int, fn: int) -> PRF:
    """Precision/recall/F1 from counts, with the empty-input conventions above."""
    if min(tp, fp, fn) < 0:
        raise ValueError("counts must be non-negative")
    p = tp / (tp + fp) if tp + fp else 1.0
    r = tp / (tp + fn) if tp + fn else 1.0
    f = 2 * p * r / (p + r) if p + r else 0.0
    return PRF(float(p), float(r), float(f), int(tp), int(fp), int(fn))


def _binary(name: str, a, names: tuple[str, ...] | None = DRUMS) -> np.ndarray:
    """``a`` as a bool ``[T, len(names)]`` matrix (``names`` None: any number of columns)."""
    a = np.asarray(a)
    if a.ndim != 2 or (names is not None and a.shape[1] != len(names)):
        raise ValueError(f"{name} must have shape [T, {'D' if names is None else len(names)}], got {a.shape}")
    if a.dtype != bool and not np.isin(a, (0, 1)).all():
        raise ValueError(f"{name} must be 0/1")
    return a.astype(bool)


def timestep_prf(targets, hits) -> PRF:
    """The paper's per-timestep P/R/F1 of ``hits[T, D]`` against ``targets[T, D]`` (D drums: the paper's 6, the
    full kit's 8, one pedal's 1)."""
    t, h = _binary("targets", targets, None), _binary("hits", hits, None)
    if t.shape != h.shape:
        raise ValueError(f"targets {t.shape} and hits {h.shape} differ in shape")
    return prf_from_counts(int((t & h).sum()), int((~t & h).sum()), int((t & ~h).sum()))


def per_drum_timestep_prf(targets, hits, names: tuple[str, ...] = DRUMS) -> dict[str, PRF]:
    """:func:`timestep_prf` of each drum column (columns named ``names``)."""
    t, h = _binary("targets", targets, names), _binary("hits", hits, names)
    if t.shape != h.shape:
        raise ValueError("targets and hits differ in shape")
    return {
        d: prf_from_counts(
            int((t[:, i] & h[:, i]).sum()), int((~t[:, i] & h[:, i]).sum()), int((t[:, i] & ~h[:, i]).sum())
        )
        for i, d in enumerate(names)
    }


def _sorted_times(name: str, x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite")
    return np.sort(x)


def match_onsets(targets_s, executed_s, window_s: float = 0.05) -> list[tuple[int, int]]:
    """Maximum one-to-one matching of executed to target onsets within ±window (one drum).

    Returns index pairs (target index, executed index) into the *sorted* arrays.
    On a line with a symmetric window, scanning both sorted lists and matching
    each target to the earliest unmatched onset within its window is a maximum
    matching (an exchange argument: any other matching can be rewritten into
    this one without losing pairs).
    """
    if window_s < 0:
        raise ValueError("window must be >= 0")
    t, e = _sorted_times("targets", targets_s), _sorted_times("executed", executed_s)
    pairs, j = [], 0
    for i, ti in enumerate(t):
        while j < len(e) and e[j] < ti - window_s - 1e-12:
            j += 1
        if j < len(e) and e[j] <= ti + window_s + 1e-12:
            pairs.append((i, j))
            j += 1
    return pairs


def onset_prf(
    target_onsets: dict[str, np.ndarray], executed_onsets: dict[str, np.ndarray], window_s: float = 0.05
) -> tuple[PRF, dict[str, PRF]]:
    """Onset P/R/F1 per drum and pooled over drums.

    Args:
        target_onsets / executed_onsets: ``{drum: onset times in s}`` (missing drums = none; the full kit's
            pedals are drums too).
    """
    per, tp, fp, fn = {}, 0, 0, 0
    for d in _names(target_onsets, executed_onsets):
        t = np.asarray(target_onsets.get(d, []), dtype=float)
        e = np.asarray(executed_onsets.get(d, []), dtype=float)
        m = len(match_onsets(t, e, window_s))
        per[d] = prf_from_counts(m, len(e) - m, len(t) - m)
        tp, fp, fn = tp + m, fp + len(e) - m, fn + len(t) - m
    return prf_from_counts(tp, fp, fn), per


def timing_stats(
    target_onsets: dict[str, np.ndarray], executed_onsets: dict[str, np.ndarray], window_s: float = 0.05
) -> dict[str, float]:
    """Mean and std (s) of executed − target time over matched strikes (NaN if none)."""
    errs = []
    for d in _names(target_onsets, executed_onsets):
        t = _sorted_times("targets", target_onsets.get(d, []))
        e = _sorted_times("executed", executed_onsets.get(d, []))
        errs += [e[j] - t[i] for i, j in match_onsets(t, e, window_s)]
    if not errs:
        return {"mean_s": float("nan"), "std_s": float("nan"), "matched": 0}
    return {"mean_s": float(np.mean(errs)), "std_s": float(np.std(errs)), "matched": len(errs)}


def _sorted_pairs(name: str, times, velocities) -> tuple[np.ndarray, np.ndarray]:
    """Times and their velocities, both in time order (as :func:`match_onsets` indexes them)."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    v = np.asarray(velocities, dtype=np.float64).reshape(-1)
    if t.shape != v.shape:
        raise ValueError(f"{name}: {t.size} onsets but {v.size} velocities")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ValueError(f"{name} onsets and velocities must be finite")
    if v.size and (v.min() < 0 or v.max() > 127):
        raise ValueError(f"{name} velocities must be MIDI velocities (0-127)")
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def _check_notes(
    target_onsets: dict, target_velocities: dict, executed_onsets: dict, executed_velocities: dict
) -> tuple[str, ...]:
    """The drums of the four dicts (ValueError naming any unknown one)."""
    return _names(target_onsets, executed_onsets, target_velocities, executed_velocities)


def matched_velocities(
    target_onsets: dict[str, np.ndarray],
    target_velocities: dict[str, np.ndarray],
    executed_onsets: dict[str, np.ndarray],
    executed_velocities: dict[str, np.ndarray],
    window_s: float = 0.05,
) -> tuple[np.ndarray, np.ndarray]:
    """``(target [M], played [M])`` MIDI velocities of the onsets :func:`onset_prf` matches, drum by drum.

    Args:
        *_onsets / *_velocities: ``{drum: [K] onset times (s)}`` and ``{drum: [K] their velocities}``.
    """
    names = _check_notes(target_onsets, target_velocities, executed_onsets, executed_velocities)
    tv, ev = [], []
    for d in names:
        t, vt = _sorted_pairs("target", target_onsets.get(d, []), target_velocities.get(d, []))
        e, ve = _sorted_pairs("executed", executed_onsets.get(d, []), executed_velocities.get(d, []))
        for i, j in match_onsets(t, e, window_s):
            tv.append(vt[i])
            ev.append(ve[j])
    return np.asarray(tv, dtype=float), np.asarray(ev, dtype=float)


def velocity_stats(target, played) -> dict[str, float]:
    """``{"mae", "pearson", "spearman", "matched"}`` of matched target/played velocities ``[M]``.

    MAE in MIDI units; a correlation is NaN with fewer than two pairs or a constant side.
    """
    from scipy.stats import pearsonr, spearmanr

    t, p = np.asarray(target, dtype=float), np.asarray(played, dtype=float)
    if t.shape != p.shape or t.ndim != 1:
        raise ValueError(f"target and played must be equal-length 1-D arrays, got {t.shape}, {p.shape}")
    out = {"mae": float(np.mean(np.abs(p - t))) if t.size else float("nan"), "matched": int(t.size)}
    varied = t.size >= 2 and np.ptp(t) > 0 and np.ptp(p) > 0
    out["pearson"] = float(pearsonr(t, p).statistic) if varied else float("nan")
    out["spearman"] = float(spearmanr(t, p).statistic) if varied else float("nan")
    return out


def velocity_onset_prf(
    target_onsets: dict[str, np.ndarray],
    target_velocities: dict[str, np.ndarray],
    executed_onsets: dict[str, np.ndarray],
    executed_velocities: dict[str, np.ndarray],
    window_s: float = 0.05,
    tolerance: float = 0.1,
) -> PRF:
    """Velocity-aware onset P/R/F1 over all drums: ``mir_eval.transcription_velocity``'s note
    matching with onsets only (no offsets), each drum its own pitch, ``tolerance`` on the [0, 1]
    velocity scale after the global linear rescaling (module docstring)."""
    import mir_eval.transcription_velocity as tv

    names = _check_notes(target_onsets, target_velocities, executed_onsets, executed_velocities)
    if window_s <= 0 or tolerance <= 0:
        raise ValueError("window_s and tolerance must be > 0")

    def notes(name, onsets, velocities):
        parts = [
            (*_sorted_pairs(name, onsets.get(d, []), velocities.get(d, [])), 440.0 * 2 ** ((36 + 2 * i - 69) / 12))
            for i, d in enumerate(names)
        ]
        t = np.concatenate([p[0] for p in parts])
        v = np.concatenate([p[1] for p in parts])
        hz = np.concatenate([np.full(len(p[0]), p[2]) for p in parts])
        return np.stack([t, t + 0.05], axis=1) if t.size else np.zeros((0, 2)), hz, v

    ti, tp_, tv_ = notes("target", target_onsets, target_velocities)
    ei, ep, ev = notes("executed", executed_onsets, executed_velocities)
    if not len(ti) or not len(ei):
        return prf_from_counts(0, len(ei), len(ti))
    m = len(
        tv.match_notes(
            ti, tp_, tv_, ei, ep, ev, onset_tolerance=window_s, offset_ratio=None, velocity_tolerance=tolerance
        )
    )
    return prf_from_counts(m, len(ei) - m, len(ti) - m)


def onsets_from_matrix(
    matrix, fps: float, times: np.ndarray | None = None, names: tuple[str, ...] = DRUMS
) -> dict[str, np.ndarray]:
    """``[T, D]`` 0/1 matrix → ``{drum: onset times}`` (step/fps, or given per-cell times ``[T, D]``); the
    columns are ``names``."""
    m = _binary("matrix", matrix, names)
    out = {}
    for i, d in enumerate(names):
        steps = np.flatnonzero(m[:, i])
        out[d] = (times[steps, i] if times is not None else steps / fps).astype(float)
    return out


def mean_std(values) -> dict[str, float]:
    """``{"mean", "std"}`` of a list of numbers (population std; 0 for one value)."""
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return {"mean": float("nan"), "std": float("nan")}
    return {"mean": float(v.mean()), "std": float(v.std())}


def two_stick_ceiling(targets, sticks: int = 2) -> PRF:
    """Best P/R/F1 (paper metric) of any performance with ``sticks`` sticks against ``targets [T, 6]``.

    Each control step can be hit on at most ``sticks`` drums: the targets beyond that
    are misses whatever is played, nothing else need be (TP = Σ min(|D_t|, k), FP = 0,
    FN = Σ max(|D_t| − k, 0)).
    """
    if sticks < 1:
        raise ValueError("sticks must be >= 1")
    per_step = _binary("targets", targets).sum(axis=1)
    tp = int(np.minimum(per_step, sticks).sum())
    return prf_from_counts(tp, 0, int(per_step.sum()) - tp)


def timing_floor(target_steps, onset_times, fps: float) -> float:
    """Mean signed timing error (s) of strikes each in its target's control step, as near its MIDI
    onset as that step allows (the step spans ``[step, step + 1) / fps``): what :func:`timing_stats`
    measures of a performance that is perfect for the paper's metric and as early or late as it may be.

    Args:
        target_steps: ``[N]`` control step of each target (a (step, drum) cell of the chain).
        onset_times: ``[N]`` its MIDI onset (s); NaN (no MIDI time known) counts as on the step's start.
    Returns NaN for no targets.
    """
    steps = np.asarray(target_steps, dtype=float)
    onsets = np.asarray(onset_times, dtype=float)
    if steps.shape != onsets.shape or steps.ndim != 1:
        raise ValueError(
            f"target_steps and onset_times must be equal-length 1-D arrays, got {steps.shape}, {onsets.shape}"
        )
    if fps <= 0:
        raise ValueError("fps must be > 0")
    if steps.size == 0:
        return float("nan")
    start = steps / fps
    onsets = np.where(np.isfinite(onsets), onsets, start)
    # The latest instant inside the step: a hair before the next step's start.
    best = np.clip(onsets, start, (steps + 1) / fps - 1e-9)
    return float(np.mean(best - onsets))
