"""Hit detection as pure functions of arrays, shared by every simulation backend.

A *hit* of drum d by stick s in control step t is the onset, during one of
the physics substeps of t, of a stick-tip/drum-head contact whose normal force
exceeds the threshold. The contact then stays *engaged* until the tip leaves
the head, so a stick resting on a drum — or a force wobbling around the
threshold — is one hit, not one per step.

The mjlab sensor (:mod:`robot_drummer.sim.hits`, torch tensors) and the
native MuJoCo rollouts (:mod:`robot_drummer.native`, NumPy arrays) both call
:func:`hit_substep` once per physics substep with the contact data of that
substep. The functions take torch tensors or NumPy arrays alike (only
operators and functions the two share are used); this module imports
neither mjlab nor warp. All state arrays are ``[B, 2, 6]`` (env × stick
(left, right) × drum).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numpy as np
import torch

Array = TypeVar("Array", torch.Tensor, np.ndarray)


def _xp(a: Any) -> Any:
    """The array namespace of ``a`` (torch or numpy): both have zeros_like, full_like, where, maximum."""
    return torch if isinstance(a, torch.Tensor) else np


@dataclass
class HitState:
    """Hit-detector state of a batch of envs (all ``[B, 2, 6]``, torch or NumPy).

    Attributes:
        engaged: bool, the tip is on the head since an onset (no new hit until it leaves).
        hits: bool, onsets during the current control step.
        peak: peak normal force (N) of engaged contacts during the current control step.
        onset: int, substep (0..decimation-1) of the first onset in this control step, -1 if none.
        substep: substeps already seen of the current control step.
    """

    engaged: Any
    hits: Any
    peak: Any
    onset: Any
    substep: int = 0


def new_hit_state(
    num_envs: int, device: str | torch.device | None = "cpu", num_drums: int = 6, num_strikers: int = 2
) -> HitState:
    """A detector with nothing engaged: torch tensors on ``device``, or NumPy arrays if ``device`` is None.
    ``[B, num_strikers, num_drums]``: the sticks × the drums, or the pedals' strikers × the pedals."""
    shape = (num_envs, num_strikers, num_drums)
    if device is None:
        return HitState(np.zeros(shape, bool), np.zeros(shape, bool), np.zeros(shape), np.full(shape, -1, np.int64))
    return HitState(
        engaged=torch.zeros(shape, dtype=torch.bool, device=device),
        hits=torch.zeros(shape, dtype=torch.bool, device=device),
        peak=torch.zeros(shape, device=device),
        onset=torch.full(shape, -1, dtype=torch.long, device=device),
    )


def advance_hits(engaged: Array, touching: Array, force: Array, threshold: float) -> tuple[Array, Array]:
    """One substep of the onset state machine (all arrays the same shape).

    Returns (onset, engaged'): onset where a contact starts pushing harder than
    ``threshold`` while not already engaged; engaged stays set while touching.
    """
    onset = ~engaged & touching & (force > threshold)
    return cast(Array, onset), cast(Array, (engaged | onset) & touching)


def hit_substep(state: HitState, touching: Any, force: Any, threshold: float, decimation: int) -> HitState:
    """Advance the detector by one physics substep.

    Args:
        touching: ``[B, 2, 6]`` bool, a tip/head contact exists in this substep.
        force: ``[B, 2, 6]`` normal force magnitude (N); ignored where not touching.

    The first substep of every control step (``decimation`` substeps each)
    clears the step's hits, peaks and onset substeps.
    """
    xp = _xp(force)
    hits, peak, onset_sub, sub = state.hits, state.peak, state.onset, state.substep
    if sub >= decimation:  # a new control step begins
        hits = xp.zeros_like(hits)
        peak = xp.zeros_like(peak)
        onset_sub = xp.full_like(onset_sub, -1)
        sub = 0
    force = xp.where(touching, force, xp.zeros_like(force))
    onset, engaged = advance_hits(state.engaged, touching, force, threshold)
    onset_sub = xp.where(onset & ~hits, xp.full_like(onset_sub, sub), onset_sub)
    hits = hits | onset
    peak = xp.maximum(peak, xp.where(engaged, force, xp.zeros_like(force)))
    return HitState(engaged, hits, peak, onset_sub, sub + 1)


def reset_hit_state(state: HitState, env_ids: Any) -> None:
    """Forget everything of the envs ``env_ids`` (in place: an episode reset)."""
    state.engaged[env_ids] = False
    state.hits[env_ids] = False
    state.peak[env_ids] = 0.0
    state.onset[env_ids] = -1


def hit_control_step(state: HitState, touching: Any, force: Any, threshold: float, decimation: int) -> HitState:
    """All ``decimation`` substeps of one control step at once: ``touching``/``force`` are ``[K, B, 2, 6]``.

    The same as calling :func:`hit_substep` for k = 0 … K−1 (it does, unless no
    tip touched any head in the whole step: then the result is the cleared
    state, computed without the loop — the common case between strikes).
    """
    if not bool(touching.any()):
        xp = _xp(force)
        cleared = new_hit_state(
            state.engaged.shape[0], None if xp is np else state.engaged.device, *state.engaged.shape[:0:-1]
        )
        cleared.substep = decimation
        return cleared
    for k in range(touching.shape[0]):
        state = hit_substep(state, touching[k], force[k], threshold, decimation)
    return state
