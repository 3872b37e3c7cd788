"""The drumming MDP as pure functions of arrays (torch), shared by every backend.

The mjlab terms in :mod:`robot_drummer.tasks.drumming.mdp` and the native
MuJoCo rollouts call these same functions; this module imports neither mjlab
nor warp. Shapes: B = batch of envs, drum order is the kit order (snare,
tom1, tom2, hihat, cymbal1, cymbal2), stick order (left, right).

Rewards follow the paper's table (weights live in the env config):

* correct — Σ_{e∈E_t} 1{drum(e) ∈ D_t}
* wrong — Σ_{e∈E_t} 1{drum(e) ∉ D_t}
* missed — Σ_{d∈D_t} 1{d not hit}
* proximity — 1{|D_t|>0} Σ_s min_{d∈D_t} ‖p_s − p_d‖

E_t is the set of drums hit in step t (a drum struck by both sticks counts
once). With a tolerance τ > 0 a strike within ±τ steps of a target counts as
correct, and a target is missed only when no strike came within ±τ (that
verdict is given τ steps late). τ = 0 is the paper's exact-step reward.
"""

from __future__ import annotations

import torch

from robot_drummer.functional.velocity import force_to_velocity


# ------------------------------------------------------------------ score
def pad_targets(targets: torch.Tensor, pad_before: int, pad_after: int) -> torch.Tensor:
    """``[T, 6]`` target matrix with zero rows before and after, so any window lookup is in range."""
    z = targets.new_zeros
    return torch.cat([z((pad_before, targets.shape[1])), targets, z((pad_after, targets.shape[1]))])


# ---------------------------------------------------------------- actions
def joint_targets(action: torch.Tensor, scale: float, offset: torch.Tensor) -> torch.Tensor:
    """PD targets q_d = β·a + q0. ``action [B, J]``, ``offset [J]`` → ``[B, J]``."""
    return action * scale + offset


def residual_action(planner_action: torch.Tensor, policy_action: torch.Tensor, residual_scale: float) -> torch.Tensor:
    """Planner-guided action a = a_planner + s·clip(a_policy, −1, 1). All ``[B, J]``."""
    return planner_action + residual_scale * policy_action.clamp(-1.0, 1.0)


def plan_action(plan: torch.Tensor, plan_start: int, step: torch.Tensor) -> torch.Tensor:
    """The planner's action of song steps ``step [B]`` from its table ``plan [S, J]`` of steps
    ``plan_start …`` (held at its first and last rows outside it) → ``[B, J]``."""
    return plan[(step - plan_start).clamp(0, plan.shape[0] - 1)]


def plan_action_ahead(plan: torch.Tensor, plan_start: int, step: torch.Tensor, lead: torch.Tensor) -> torch.Tensor:
    """The planner's action ``lead [B]`` (fractional) control steps after song step ``step [B]``: linear
    between its two nearest rows (each held at the table's ends, as :func:`plan_action`). → ``[B, J]``."""
    base = torch.floor(lead)
    w = (lead - base)[:, None]
    first = step + base.long()
    return (1.0 - w) * plan_action(plan, plan_start, first) + w * plan_action(plan, plan_start, first + 1)


def residual_targets(
    plan: torch.Tensor,
    plan_start: int,
    step: torch.Tensor,
    policy_action: torch.Tensor,
    residual_scale: float,
    max_lead: int = 0,
) -> torch.Tensor:
    """A residual policy's action ``[B, J]`` (or ``[B, J + 1]`` with a plan lead) → the action applied.

    Without a lead: a_planner(t) + s·clip(a_policy, −1, 1). With ``max_lead`` K > 0 the last column chooses
    the lead λ = K·clip(a, 0, 1) control steps, and the correction is added to the planner's action of
    t + λ: a policy that starts at 0 plays the plan on time; a late world can be met by playing it early.
    """
    joints = plan.shape[1]
    if max_lead:
        lead = max_lead * policy_action[:, joints].clamp(0.0, 1.0)
        planner = plan_action_ahead(plan, plan_start, step, lead)
    else:
        planner = plan_action(plan, plan_start, step)
    return residual_action(planner, policy_action[:, :joints], residual_scale)


# ----------------------------------------------------------- observations
def joint_pos_rel(joint_pos: torch.Tensor, default_joint_pos: torch.Tensor) -> torch.Tensor:
    """Joint positions relative to the episode's initial (rest) pose. ``[B, J]``."""
    return joint_pos - default_joint_pos


def points_in_robot_frame(points_w: torch.Tensor, robot_origin_w: torch.Tensor) -> torch.Tensor:
    """``[B, K, 3]`` world points relative to the fixed base (identity orientation) → ``[B, 3K]``."""
    return (points_w - robot_origin_w[:, None, :]).flatten(1)


def goal_window(
    targets_padded: torch.Tensor, pad: int, step: torch.Tensor, lookahead: int, last_step: torch.Tensor
) -> torch.Tensor:
    """Contact goals: target rows of steps t … t+L, zero after ``last_step``.

    Args:
        targets_padded: ``[pad + T + pad_after, 6]`` the chain's target matrix padded with zeros.
        step: ``[B]`` song step t of each env; last_step: ``[B]`` last step of its segment.
    Returns: ``[B, L+1, 6]``.
    """
    offs = torch.arange(lookahead + 1, device=step.device)
    idx = step[:, None] + offs[None, :]
    rows = targets_padded[(idx + pad).clamp(0, targets_padded.shape[0] - 1)]
    inside = (idx <= last_step[:, None]) & (idx >= 0)
    return rows * inside[..., None]


def past_targets(
    targets_padded: torch.Tensor, pad: int, step: torch.Tensor, start_step: torch.Tensor, window: int
) -> torch.Tensor:
    """``[B, 6]`` bool: a drum is a target in one of the steps [t−window, t) of the episode."""
    idx = step[:, None] - torch.arange(1, window + 1, device=step.device)[None, :]
    rows = targets_padded[(idx + pad).clamp(0, targets_padded.shape[0] - 1)]
    inside = idx >= start_step[:, None]
    return (rows * inside[..., None]).any(dim=1) > 0


def targets_within(
    targets_padded: torch.Tensor,
    pad: int,
    step: torch.Tensor,
    start_step: torch.Tensor,
    last_step: torch.Tensor,
    tolerance: int,
) -> torch.Tensor:
    """``[B, 6]`` bool: targets of the steps [t−τ, t+τ] (inside the episode's segment)."""
    ahead = goal_window(targets_padded, pad, step, tolerance, last_step).any(dim=1)
    if tolerance == 0:
        return ahead
    return ahead | past_targets(targets_padded, pad, step, start_step, tolerance)


def missed_late(
    targets_padded: torch.Tensor,
    pad: int,
    step: torch.Tensor,
    start_step: torch.Tensor,
    hits: torch.Tensor,
    hit_history: torch.Tensor,
    tolerance: int,
) -> torch.Tensor:
    """Missed targets under a tolerance τ > 0, judged τ steps late. Shape: [B].

    A target of step t−τ is missed when no strike on its drum came in [t−2τ, t].
    ``hits [B, 6]`` of step t, ``hit_history [B, H, 6]`` (index 0 = step t−1).
    """
    idx = step - tolerance
    rows = targets_padded[(idx + pad).clamp(0, targets_padded.shape[0] - 1)] > 0
    rows &= (idx >= start_step)[:, None]
    recent = hits | hit_history[:, : 2 * tolerance].any(dim=1)
    return missed_strikes(recent, rows)


def restrikes(hits: torch.Tensor, hit_history: torch.Tensor, window: int) -> torch.Tensor:
    """Drums hit again within ``window`` steps of their previous hit. ``[B, 6]``, ``[B, H, 6]`` → ``[B]``."""
    return (hits & hit_history[:, :window].any(dim=1)).sum(-1).float()


def segment_phase(step: torch.Tensor, start_step: torch.Tensor, end_step: torch.Tensor) -> torch.Tensor:
    """``[B]`` progress through the episode in [0, 1]."""
    span = (end_step - start_step).clamp(min=1)
    return ((step - start_step).float() / span.float()).clamp(0.0, 1.0)


# ---------------------------------------------------------------- rewards
def correct_strikes(hits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Hit drums that are targets. ``hits, targets [B, 6]`` bool → ``[B]``."""
    return (hits & targets).sum(-1).float()


def wrong_strikes(hits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Hit drums that are not targets. ``[B, 6]`` bool → ``[B]``."""
    return (hits & ~targets).sum(-1).float()


def missed_strikes(hits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Targets not hit. ``[B, 6]`` bool → ``[B]``."""
    return (~hits & targets).sum(-1).float()


def proximity(tips_w: torch.Tensor, drums_w: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Σ over sticks of the distance to the nearest target drum, 0 without targets.

    ``tips_w [B, 2, 3]``, ``drums_w [B, 6, 3]``, ``targets [B, 6]`` bool → ``[B]``.
    """
    dist = torch.linalg.norm(tips_w[:, :, None, :] - drums_w[:, None, :, :], dim=-1)  # [B, 2, 6]
    dist = torch.where(targets[:, None, :], dist, torch.full_like(dist, float("inf")))
    nearest = dist.min(dim=-1).values  # [B, 2]
    return torch.where(targets.any(-1), nearest.sum(-1), torch.zeros_like(nearest[:, 0]))


def velocity_error(
    hits: torch.Tensor, peak_force: torch.Tensor, targets: torch.Tensor, target_velocity: torch.Tensor
) -> torch.Tensor:
    """Σ over correct strikes of |played − target velocity| / 127. ``hits, peak_force [B, 2, 6]`` (stick ×
    drum; a drum struck by both sticks plays its harder strike), ``targets [B, 6]`` bool,
    ``target_velocity [B, 6]`` (MIDI velocity / 127) → ``[B]``."""
    force = torch.where(hits, peak_force, torch.zeros_like(peak_force)).amax(dim=1)  # [B, 6]
    drums = torch.arange(force.shape[-1], device=force.device).expand_as(force)
    played = force_to_velocity(force, drums) / 127.0
    correct = hits.any(dim=1) & targets
    return torch.where(correct, (played - target_velocity).abs(), torch.zeros_like(played)).sum(-1).float()


def action_rate(action: torch.Tensor, prev_action: torch.Tensor) -> torch.Tensor:
    """Σ (a_t − a_{t−1})² of the raw actions. ``[B, J]`` → ``[B]``."""
    return torch.sum(torch.square(action - prev_action), dim=1)


def squared_sum(x: torch.Tensor) -> torch.Tensor:
    """Σ x² over the last axis (the joint-acceleration regularizer). ``[B, J]`` → ``[B]``."""
    return torch.sum(torch.square(x), dim=-1)


def strike_counts(hits: torch.Tensor, targets: torch.Tensor, inside: torch.Tensor) -> torch.Tensor:
    """Per-env (TP, FP, FN) of the paper's metric for one step. ``inside [B]``: step is in the song → ``[B, 3]``."""
    h = hits & inside[:, None]
    t = targets & inside[:, None]
    return torch.stack([(h & t).sum(-1), (h & ~t).sum(-1), (~h & t).sum(-1)], dim=-1).float()
