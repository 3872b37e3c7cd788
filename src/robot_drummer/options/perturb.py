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

from robot_drummer.errors import UsageError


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


# The robustness suite: each perturbation alone, then all of them together.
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
    action_latency=1,
    kit_shift_m=0.015,
    stick_mass=1.3,
    observation_noise=0.01,
)
SUITES: dict[str, tuple[tuple[str, Perturbation], ...]] = {
    "robustness": (("nominal", Perturbation()), *ROBUSTNESS, ("all together", ALL_TOGETHER)),
}


def suite(name: str) -> tuple[tuple[str, Perturbation], ...]:
    """The (name, perturbation) entries of a suite; UsageError (setting ``perturb``) for an unknown one."""
    if name not in SUITES:
        raise UsageError(f"{name!r} is not one of {', '.join(SUITES)}", "perturb")
    return SUITES[name]
