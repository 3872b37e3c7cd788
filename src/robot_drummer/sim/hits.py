"""Contact-based hit detection: which stick struck which drum, per control step.

A *hit* of drum d by stick s in control step t is the onset, during one of
the physics substeps of t, of a stick-tip/drum-head contact whose normal force
exceeds ``force_threshold`` (the paper: a drum "registers an impact when struck
with a sufficient force"). The contact then stays *engaged* until the tip
leaves the head (no contact at all), so a stick resting on a drum — or a
contact whose force wobbles around the threshold — is one hit, not one per
step.

Detection runs every physics substep (mjlab calls ``Sensor.update`` inside the
decimation loop), so a tap that touches and leaves within one substep is seen;
``ContactSensor.compute_first_contact`` would only see contacts still present
at the end of the env step.

Implementation: one MuJoCo contact sensor per drum (primary: both stick-tip
geoms; secondary: that drum's head geom; ``maxforce`` reduction), wrapped in
mjlab ``ContactSensor`` instances, plus the onset state machine here.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import torch

from mjlab.sensor import ContactMatch, ContactSensorCfg
from mjlab.sensor.sensor import Sensor, SensorCfg
from robot_drummer.music.kit import DRUMS, NUM_DRUMS
from robot_drummer.sim.kit import head_geom_name
from robot_drummer.sim.robot import TIP_GEOMS


@dataclass
class DrumHitData:
    """Hits of the current control step.

    Attributes:
        hits: ``[B, 2, 6]`` bool, stick (left, right) × drum struck in this step.
        peak_force: ``[B, 2, 6]`` peak normal force (N) of each contact during this step.
        onset_substep: ``[B, 2, 6]`` int, substep (0..decimation-1) of the onset, -1 if none.
    """

    hits: torch.Tensor
    peak_force: torch.Tensor
    onset_substep: torch.Tensor

    @property
    def drum_hits(self) -> torch.Tensor:
        """``[B, 6]`` bool: drum struck by either stick in this step."""
        return self.hits.any(dim=1)


@dataclass(kw_only=True)
class DrumHitSensorCfg(SensorCfg):
    """Config of :class:`DrumHitSensor`."""

    name: str = "drum_hits"
    robot_name: str = "robot"
    kit_name: str = "kit"
    force_threshold: float = 5.0  # N
    decimation: int = 4  # physics substeps per control step (set by the env config)

    def build(self) -> "DrumHitSensor":
        return DrumHitSensor(self)


def advance_hits(
    engaged: torch.Tensor, touching: torch.Tensor, force: torch.Tensor, threshold: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """One substep of the hit state machine (pure; all tensors the same shape).

    Returns (onset, engaged'): onset where a contact starts pushing harder than
    ``threshold`` while not already engaged; engaged stays set while touching.
    """
    onset = ~engaged & touching & (force > threshold)
    return onset, (engaged | onset) & touching


class DrumHitSensor(Sensor[DrumHitData]):
    """Per-substep stick/drum hit detection (see module docstring)."""

    def __init__(self, cfg: DrumHitSensorCfg) -> None:
        super().__init__()
        self.cfg = cfg
        self._contacts = [
            ContactSensorCfg(
                name=f"{cfg.name}_{drum}",
                primary=ContactMatch(mode="geom", pattern=TIP_GEOMS, entity=cfg.robot_name),
                secondary=ContactMatch(mode="geom", pattern=head_geom_name(drum), entity=cfg.kit_name),
                fields=("found", "force"),
                reduce="maxforce",
            ).build()
            for drum in DRUMS
        ]
        self._substep = 0

    def edit_spec(self, scene_spec: mujoco.MjSpec, entities) -> None:
        for c in self._contacts:
            c.edit_spec(scene_spec, entities)

    def initialize(self, mj_model, model, data, device: str) -> None:
        for c in self._contacts:
            c.initialize(mj_model, model, data, device)
        n = data.time.shape[0]
        shape = (n, 2, NUM_DRUMS)
        self.engaged = torch.zeros(shape, dtype=torch.bool, device=device)
        self._hits = torch.zeros(shape, dtype=torch.bool, device=device)
        self._peak = torch.zeros(shape, device=device)
        self._onset = torch.full(shape, -1, dtype=torch.long, device=device)
        self._substep = 0

    def _read_contacts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(touching [B, 2, 6] bool, normal force [B, 2, 6]) of the current substep."""
        found, force = [], []
        for c in self._contacts:
            d = c.data
            found.append(d.found > 0)  # [B, 2]
            force.append(d.force[..., 0].abs())  # normal component, contact frame
        return torch.stack(found, dim=-1), torch.stack(force, dim=-1)

    def update(self, dt: float) -> None:
        super().update(dt)
        for c in self._contacts:
            c.update(dt)
        if self._substep >= self.cfg.decimation:  # a new control step begins
            self._hits.zero_()
            self._peak.zero_()
            self._onset.fill_(-1)
            self._substep = 0
        touching, force = self._read_contacts()
        force = torch.where(touching, force, torch.zeros_like(force))
        onset, self.engaged = advance_hits(self.engaged, touching, force, self.cfg.force_threshold)
        self._onset = torch.where(onset & ~self._hits, torch.full_like(self._onset, self._substep), self._onset)
        self._hits |= onset
        self._peak = torch.maximum(self._peak, torch.where(self.engaged, force, torch.zeros_like(force)))
        self._substep += 1

    def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
        super().reset(env_ids)
        for c in self._contacts:
            c.reset(env_ids)
        if env_ids is None:
            env_ids = slice(None)
        self.engaged[env_ids] = False
        self._hits[env_ids] = False
        self._peak[env_ids] = 0.0
        self._onset[env_ids] = -1

    def _compute_data(self) -> DrumHitData:
        return DrumHitData(self._hits.clone(), self._peak.clone(), self._onset.clone())
