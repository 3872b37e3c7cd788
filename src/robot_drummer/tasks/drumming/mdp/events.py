"""Domain randomization on mjlab: each reset env in one of the training worlds (``TaskOptions.randomize``).

The worlds are the native backend's (:func:`~robot_drummer.options.perturb.draw_worlds`, world w's kit
directions seeded by ``seed + w``): their model fields are computed once on mjlab's own compiled MjModel by
the same :func:`~robot_drummer.sim.perturb.perturb_model` (:func:`~robot_drummer.sim.perturb.world_fields`),
and at each reset an env's rows of MuJoCo Warp's per-env model are overwritten with its world's; mjlab then
recomputes the derived constants (``set_const``). The observation noise of an env's world is applied by
:class:`~robot_drummer.tasks.drumming.mdp.view.table_observation` (its ``noisy`` param), its action latency
by the action term (:class:`~robot_drummer.tasks.drumming.mdp.actions.DrummerJointPositionAction`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from mjlab.managers.event_manager import RecomputeLevel, requires_model_fields

from robot_drummer.options.perturb import Perturbation
from robot_drummer.sim.perturb import WORLD_FIELDS, world_fields

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.managers.event_manager import EventTermCfg

RANDOMIZE_EVENT = "randomize_world"  # the event term's name in the env config


class randomize_world:  # noqa: N801 -- mjlab names event terms as functions
    """Reset event: each reset env draws one of ``worlds`` and simulates it until its next reset.

    Params: ``worlds`` (the nominal world first), ``seed`` (the worlds' kit directions and the draws).
    State: :attr:`world` ``[N]`` (each env's world), :attr:`noise_std` ``[N]`` (its observation noise) and
    :attr:`latency` ``[N]`` (its action latency, control steps).
    """

    def __init__(self, cfg: EventTermCfg, env: ManagerBasedRlEnv):
        worlds: Sequence[Perturbation] = cfg.params["worlds"]
        seed: int = cfg.params["seed"]
        fields = world_fields(env.sim.mj_model, worlds, seed)
        self.tables = {f: torch.as_tensor(v, dtype=torch.float32, device=env.device) for f, v in fields.items()}
        self.world_noise = torch.tensor([w.observation_noise for w in worlds], device=env.device)
        self.world_latency = torch.tensor([w.action_latency for w in worlds], device=env.device)
        self.world = torch.zeros(env.num_envs, dtype=torch.long, device=env.device)
        self.noise_std = torch.zeros(env.num_envs, device=env.device)
        self.latency = torch.zeros(env.num_envs, dtype=torch.long, device=env.device)
        self.generator = torch.Generator().manual_seed(seed)

    def __call__(self, env: ManagerBasedRlEnv, env_ids: torch.Tensor | None, worlds, seed) -> None:
        ids = torch.arange(env.num_envs, device=env.device) if env_ids is None else env_ids.to(env.device)
        w = torch.randint(0, len(worlds), (len(ids),), generator=self.generator).to(env.device)
        self.world[ids] = w
        self.noise_std[ids] = self.world_noise[w]
        self.latency[ids] = self.world_latency[w]
        for field, table in self.tables.items():
            getattr(env.sim.model, field)[ids] = table[w]


# mjlab's marker of the per-env model fields an event writes (and the constants to recompute after it); typed
# for functions, it marks a class term alike (it only sets two attributes).
requires_model_fields(*WORLD_FIELDS, recompute=RecomputeLevel.set_const)(randomize_world)  # ty: ignore[invalid-argument-type]


def world_term(env: ManagerBasedRlEnv) -> randomize_world:
    term = env.event_manager.get_term_cfg(RANDOMIZE_EVENT).func
    assert isinstance(term, randomize_world)
    return term
