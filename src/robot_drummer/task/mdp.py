"""MDP terms of the drumming task, mjlab style: small functions ``(env, ...) -> Tensor``.

Shapes: B = number of envs. Drum order is the kit order (snare, tom1, tom2,
hihat, cymbal1, cymbal2); stick order is (left, right).

Rewards follow the paper's table (weights live in the env config):

* ``correct_strikes`` — Σ_{e∈E_t} 1{drum(e) ∈ D_t}
* ``wrong_strikes`` — Σ_{e∈E_t} 1{drum(e) ∉ D_t}
* ``missed_strikes`` — Σ_{d∈D_t} 1{d not hit}
* ``proximity`` — 1{|D_t|>0} Σ_s min_{d∈D_t} ‖p_s − p_d‖

E_t is the set of drums hit in step t (a drum struck by both sticks counts
once). With ``tolerance`` τ > 0 a strike within ±τ steps of a target counts
as correct (and a target is missed only when no strike came within ±τ; that
verdict is given τ steps late). τ = 0 is the paper's exact-step reward.
"""

from __future__ import annotations

import torch


SONG = "song"
HITS = "drum_hits"


def _song(env):
    return env.command_manager.get_term(SONG)


def _hits(env) -> torch.Tensor:
    """[B, 6] bool drums hit in this step."""
    return env.scene[HITS].data.drum_hits


# ------------------------------------------------------------ observations
def contact_goals(env) -> torch.Tensor:
    """Target rows for steps t … t+L. Shape: [B, (L+1)·6]."""
    return _song(env).command


def segment_phase(env) -> torch.Tensor:
    """Progress through the episode's segment in [0, 1]. Shape: [B, 1]."""
    return _song(env).phase[:, None]


def _robot_frame(env, points_w: torch.Tensor, robot_name: str = "robot") -> torch.Tensor:
    robot = env.scene[robot_name]
    origin = robot.data.root_link_pos_w  # [B, 3]; fixed base, identity orientation
    return points_w - origin[:, None, :]


def drum_positions(env, kit_name: str = "kit") -> torch.Tensor:
    """Drum head centres in the robot frame. Shape: [B, 18]."""
    kit = env.scene[kit_name]
    ids = env.drum_body_ids if hasattr(env, "drum_body_ids") else _drum_body_ids(env, kit_name)
    return _robot_frame(env, kit.data.body_link_pos_w[:, ids]).flatten(1)


def _drum_body_ids(env, kit_name: str = "kit") -> list[int]:
    from robot_drummer.music.kit import DRUMS

    kit = env.scene[kit_name]
    ids, _ = kit.find_bodies(list(DRUMS), preserve_order=True)
    env.drum_body_ids = ids
    return ids


def stick_tips_w(env, robot_name: str = "robot") -> torch.Tensor:
    """Stick-tip positions in the world frame. Shape: [B, 2, 3]."""
    from robot_drummer.sim.robot import TIP_SITES

    robot = env.scene[robot_name]
    if not hasattr(env, "tip_site_ids"):
        env.tip_site_ids, _ = robot.find_sites(list(TIP_SITES), preserve_order=True)
    return robot.data.site_pos_w[:, env.tip_site_ids]


def stick_tip_positions(env) -> torch.Tensor:
    """Both stick tips in the robot frame. Shape: [B, 6]."""
    return _robot_frame(env, stick_tips_w(env)).flatten(1)


# ----------------------------------------------------------------- rewards
def _targets(env) -> torch.Tensor:
    return _song(env).current_targets() > 0


def correct_strikes(env, tolerance: int = 0) -> torch.Tensor:
    """Hit drums that are targets (within ±tolerance steps). Shape: [B]."""
    hits = _hits(env)
    if tolerance == 0:
        return (hits & _targets(env)).sum(-1).float()
    window = _song(env).goals(tolerance).any(dim=1)  # targets in [t, t+τ]
    past = _past_targets(env, tolerance)  # targets in [t-τ, t)
    return (hits & (window | past)).sum(-1).float()


def wrong_strikes(env, tolerance: int = 0) -> torch.Tensor:
    """Hit drums that are not targets (within ±tolerance steps). Shape: [B]."""
    hits = _hits(env)
    if tolerance == 0:
        return (hits & ~_targets(env)).sum(-1).float()
    window = _song(env).goals(tolerance).any(dim=1) | _past_targets(env, tolerance)
    return (hits & ~window).sum(-1).float()


def _past_targets(env, tolerance: int) -> torch.Tensor:
    song = _song(env)
    step = song.step
    idx = step[:, None] - torch.arange(1, tolerance + 1, device=step.device)[None, :]
    rows = song.targets_padded[(idx + song.pad).clamp(0, song.targets_padded.shape[0] - 1)]
    inside = idx >= song.start_step[:, None]
    return (rows * inside[..., None]).any(dim=1) > 0


def missed_strikes(env, tolerance: int = 0) -> torch.Tensor:
    """Targets not hit (for τ > 0: targets of step t-τ with no hit in [t-2τ, t]). Shape: [B]."""
    hits = _hits(env)
    if tolerance == 0:
        return (~hits & _targets(env)).sum(-1).float()
    song = _song(env)
    idx = song.step - tolerance
    rows = song.targets_padded[(idx + song.pad).clamp(0, song.targets_padded.shape[0] - 1)] > 0
    rows &= (idx >= song.start_step)[:, None]
    recent = hits | song.hit_history[:, : 2 * tolerance].any(dim=1)
    return (rows & ~recent).sum(-1).float()


def proximity(env, kit_name: str = "kit") -> torch.Tensor:
    """Σ over sticks of the distance to the nearest target drum (0 if none). Shape: [B]."""
    targets = _targets(env)  # [B, 6]
    kit = env.scene[kit_name]
    ids = env.drum_body_ids if hasattr(env, "drum_body_ids") else _drum_body_ids(env, kit_name)
    drums = kit.data.body_link_pos_w[:, ids]  # [B, 6, 3]
    tips = stick_tips_w(env)  # [B, 2, 3]
    dist = torch.linalg.norm(tips[:, :, None, :] - drums[:, None, :, :], dim=-1)  # [B, 2, 6]
    dist = torch.where(targets[:, None, :], dist, torch.full_like(dist, float("inf")))
    nearest = dist.min(dim=-1).values  # [B, 2]
    has = targets.any(-1)
    return torch.where(has, nearest.sum(-1), torch.zeros_like(nearest[:, 0]))


def restrikes(env, window: int = 3) -> torch.Tensor:
    """Drums hit again within ``window`` steps of their previous hit. Shape: [B]."""
    song = _song(env)
    recent = song.hit_history[:, :window].any(dim=1)
    return (_hits(env) & recent).sum(-1).float()


# ------------------------------------------------------ events/terminations
def record_hits(env, env_ids=None) -> None:
    """Step event: push this step's hits into the song's history and score."""
    del env_ids
    _song(env).record_hits(_hits(env))


def segment_done(env) -> torch.Tensor:
    """The episode has played its segment and tail. Shape: [B] bool."""
    song = _song(env)
    return song.step >= song.end_step

