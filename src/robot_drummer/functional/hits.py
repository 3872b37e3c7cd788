"""Hit detection as pure functions of arrays (torch), shared by every simulation backend.

A *hit* of drum d by stick s in control step t is the onset, during one of
the physics substeps of t, of a stick-tip/drum-head contact whose normal force
exceeds the threshold. The contact then stays *engaged* until the tip leaves
the head, so a stick resting on a drum — or a force wobbling around the
threshold — is one hit, not one per step.

The mjlab sensor (:mod:`robot_drummer.sim.hits`) and the native MuJoCo
rollouts both call :func:`hit_substep` once per physics substep with the
contact data of that substep; this module imports neither mjlab nor warp.
All state tensors are ``[B, 2, 6]`` (env × stick (left, right) × drum).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class HitState:
    """Hit-detector state of a batch of envs (all ``[B, 2, 6]``).

    Attributes:
        engaged: bool, the tip is on the head since an onset (no new hit until it leaves).
        hits: bool, onsets during the current control step.
        peak: peak normal force (N) of engaged contacts during the current control step.
        onset: int, substep (0..decimation-1) of the first onset in this control step, -1 if none.
        substep: substeps already seen of the current control step.
    """

    engaged: torch.Tensor
    hits: torch.Tensor
    peak: torch.Tensor
    onset: torch.Tensor
    substep: int = 0


def new_hit_state(num_envs: int, device: str | torch.device = "cpu", num_drums: int = 6) -> HitState:
    shape = (num_envs, 2, num_drums)
    return HitState(
        engaged=torch.zeros(shape, dtype=torch.bool, device=device),
        hits=torch.zeros(shape, dtype=torch.bool, device=device),
        peak=torch.zeros(shape, device=device),
        onset=torch.full(shape, -1, dtype=torch.long, device=device),
    )


def advance_hits(
    engaged: torch.Tensor, touching: torch.Tensor, force: torch.Tensor, threshold: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """One substep of the onset state machine (all tensors the same shape).

    Returns (onset, engaged'): onset where a contact starts pushing harder than
    ``threshold`` while not already engaged; engaged stays set while touching.
    """
    onset = ~engaged & touching & (force > threshold)
    return onset, (engaged | onset) & touching


def hit_substep(
    state: HitState, touching: torch.Tensor, force: torch.Tensor, threshold: float, decimation: int
) -> HitState:
    """Advance the detector by one physics substep.

    Args:
        touching: ``[B, 2, 6]`` bool, a tip/head contact exists in this substep.
        force: ``[B, 2, 6]`` normal force magnitude (N); ignored where not touching.

    The first substep of every control step (``decimation`` substeps each)
    clears the step's hits, peaks and onset substeps.
    """
    hits, peak, onset_sub, sub = state.hits, state.peak, state.onset, state.substep
    if sub >= decimation:  # a new control step begins
        hits = torch.zeros_like(hits)
        peak = torch.zeros_like(peak)
        onset_sub = torch.full_like(onset_sub, -1)
        sub = 0
    force = torch.where(touching, force, torch.zeros_like(force))
    onset, engaged = advance_hits(state.engaged, touching, force, threshold)
    onset_sub = torch.where(onset & ~hits, torch.full_like(onset_sub, sub), onset_sub)
    hits = hits | onset
    peak = torch.maximum(peak, torch.where(engaged, force, torch.zeros_like(force)))
    return HitState(engaged, hits, peak, onset_sub, sub + 1)


def reset_hit_state(state: HitState, env_ids: torch.Tensor | slice) -> None:
    """Forget everything of the envs ``env_ids`` (in place: an episode reset)."""
    state.engaged[env_ids] = False
    state.hits[env_ids] = False
    state.peak[env_ids] = 0.0
    state.onset[env_ids] = -1
