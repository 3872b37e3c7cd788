"""Perturbations of the simulated drummer: what ``evaluate --perturb SUITE`` plays a policy under.

A :class:`Perturbation` changes the world a policy was made for — the motors,
the joints' damping, the timing of its actions, where the kit stands, the
sticks, what it observes — so that a table replayed open-loop (the planner)
and a closed-loop controller can be told apart. Each field at its default
changes nothing; :data:`SUITES` names the lists ``--perturb`` plays, each
entry alone and all together. The model edits are :func:`robot_drummer.sim.perturb.perturb_model`,
the action latency and observation noise the native play env's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

from robot_drummer.errors import UsageError

if TYPE_CHECKING:  # the command line reads this module before any numerical library loads
    import numpy as np


@dataclass(frozen=True)
class Perturbation:
    """One perturbed world (the defaults: the nominal one)."""

    actuator_strength: float = 1.0  # every PD gain (kp and kd) scaled: a stronger or weaker motor
    joint_damping: float = 1.0  # the joints' damping (the PD's derivative gain: the model has no passive damping)
    action_latency: int = 0  # control steps between the policy's action and the motors
    kit_shift_m: float = 0.0  # every drum moved this far in the kit's plane, each in a seeded random direction
    stick_mass: float = 1.0  # the sticks' mass and inertia scaled
    observation_noise: float = 0.0  # std of Gaussian noise on the proprioceptive and position observation terms

    def is_nominal(self) -> bool:
        return self == Perturbation()

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# The robustness suite: each perturbation alone, then all of them together but the latency. A step of
# latency shifts every strike by a step whatever else happens; a policy that sees no history cannot tell
# it apart, and none trained here plays it (BENCHMARKS.md, "Robust residual RL"), so it stays its own entry.
ROBUSTNESS = (
    ("actuator +15 %", Perturbation(actuator_strength=1.15)),
    ("actuator -15 %", Perturbation(actuator_strength=0.85)),
    ("damping ×2", Perturbation(joint_damping=2.0)),
    ("latency 1 step", Perturbation(action_latency=1)),
    ("kit moved 1.5 cm", Perturbation(kit_shift_m=0.015)),
    ("sticks +30 %", Perturbation(stick_mass=1.3)),
    ("observation noise", Perturbation(observation_noise=0.01)),
)
ALL_TOGETHER = Perturbation(
    actuator_strength=0.85,
    joint_damping=2.0,
    kit_shift_m=0.015,
    stick_mass=1.3,
    observation_noise=0.01,
)
SUITES: dict[str, tuple[tuple[str, Perturbation], ...]] = {
    "robustness": (("nominal", Perturbation()), *ROBUSTNESS, ("all together", ALL_TOGETHER)),
}


# Domain randomization (``train --randomize S``): how far each quantity of a training world may be
# from the nominal one at S = 1, the magnitudes of the robustness suite (each alone). The action
# latency is not scaled: ``--randomize-latency K`` draws it in 0…K whole control steps.
RANDOMIZATION_SPAN = {
    "actuator_strength": 0.15,  # ± (motors stronger or weaker)
    "joint_damping": 1.0,  # + (up to ×2)
    "kit_shift_m": 0.015,  # + (each drum, a random direction)
    "stick_mass": 0.3,  # + (heavier sticks)
    "observation_noise": 0.01,  # + (the noise's std)
}


def randomized_world(scale: float, rng: np.random.Generator, max_latency: int = 0) -> Perturbation:
    """A training world drawn uniformly within ``scale`` × :data:`RANDOMIZATION_SPAN` of the nominal one,
    its action latency uniform in 0…``max_latency`` control steps; ``scale`` 0 and no latency: the nominal world.
    """
    span = {k: scale * v for k, v in RANDOMIZATION_SPAN.items()}
    a = span["actuator_strength"]
    return Perturbation(
        actuator_strength=float(rng.uniform(1.0 - a, 1.0 + a)),
        joint_damping=float(rng.uniform(1.0, 1.0 + span["joint_damping"])),
        action_latency=int(rng.integers(0, max_latency + 1)),
        kit_shift_m=float(rng.uniform(0.0, span["kit_shift_m"])),
        stick_mass=float(rng.uniform(1.0, 1.0 + span["stick_mass"])),
        observation_noise=float(rng.uniform(0.0, span["observation_noise"])),
    )


NUM_WORLDS = 32  # randomized worlds a training env's episodes are drawn from, besides the nominal one


def draw_worlds(scale: float, rng: np.random.Generator, max_latency: int = 0) -> list[Perturbation]:
    """A training env's worlds: the nominal one, then :data:`NUM_WORLDS` randomized ones (both backends)."""
    return [Perturbation(), *(randomized_world(scale, rng, max_latency) for _ in range(NUM_WORLDS))]


def suite(name: str) -> tuple[tuple[str, Perturbation], ...]:
    """The (name, perturbation) entries of a suite; UsageError (setting ``perturb``) for an unknown one."""
    if name not in SUITES:
        raise UsageError(f"{name!r} is not one of {', '.join(SUITES)}", "perturb")
    return SUITES[name]
