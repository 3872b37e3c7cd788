"""The actor observation of a native env, term by term in the env config's order.

Both native envs compute the same terms with the pure functions the mjlab
observation terms call (:mod:`robot_drummer.functional.mdp`); what depends on
the env (its song state, last action, planner) comes in as callables, so a
term nobody observes is never computed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import torch
from tensordict import TensorDict

from robot_drummer.functional import mdp as F
from robot_drummer.native.sim import NativeSim
from robot_drummer.tasks.drumming.drumming_env_cfg import SENSED_TERMS

# The terms every native env computes from its simulation (what the robot senses); the others come from the env.
SIM_TERMS = SENSED_TERMS
# Observation terms the native backend computes (the names the env config gives them).
KNOWN_TERMS = (*SIM_TERMS, "last_action", "contact_goals", "velocity_goals", "phase", "planner_targets")


def check_terms(terms: Sequence[str]) -> None:
    unknown = set(terms) - set(KNOWN_TERMS)
    if unknown:
        raise ValueError(f"the native backend cannot compute observation terms {sorted(unknown)}")


def sim_term(name: str, sim: NativeSim) -> torch.Tensor:
    """One of :data:`SIM_TERMS` for every env of ``sim`` (positions in the fixed base's frame)."""
    n = sim.num_envs
    if name == "joint_pos":
        return F.joint_pos_rel(torch.from_numpy(sim.joint_pos), torch.from_numpy(sim.q_rest))
    if name == "joint_vel":
        return torch.from_numpy(sim.joint_vel.copy())
    root = torch.from_numpy(sim.root).expand(n, 3)
    if name == "drum_positions":
        return F.points_in_robot_frame(torch.from_numpy(sim.env_drums()), root)
    return F.points_in_robot_frame(torch.from_numpy(sim.tips()), root)  # stick_tips


def term_values(
    terms: Sequence[str], sim: NativeSim, env_terms: Mapping[str, Callable[[], torch.Tensor]]
) -> dict[str, torch.Tensor]:
    """Each term's ``[N, d]`` value (float32), in order."""
    return {t: (sim_term(t, sim) if t in SIM_TERMS else env_terms[t]()).float() for t in terms}


def add_sensor_noise(values: dict[str, torch.Tensor], sigma: float | torch.Tensor, generator: torch.Generator) -> None:
    """Gaussian noise of std ``sigma`` (a float or ``[N, 1]``) on what the robot senses (:data:`SIM_TERMS`),
    in place: never on the score, the song or the plan."""
    for t in SIM_TERMS:
        if t in values:
            values[t] = values[t] + sigma * torch.randn(values[t].shape, generator=generator)


def observation(values: Mapping[str, torch.Tensor]) -> TensorDict:
    """``{"actor", "critic"}`` observations ``[N, D]`` (float32): the term values concatenated in order."""
    obs = torch.cat(list(values.values()), dim=-1)
    return TensorDict({"actor": obs, "critic": obs}, batch_size=[obs.shape[0]])


def observe(terms: Sequence[str], sim: NativeSim, env_terms: Mapping[str, Callable[[], torch.Tensor]]) -> TensorDict:
    """:func:`observation` of the terms' current values."""
    return observation(term_values(terms, sim, env_terms))
