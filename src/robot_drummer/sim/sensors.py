"""The hit sensors of the mjlab scene: which stick struck which drum (and which foot which pedal), per
control step.

The contact sensors (:mod:`robot_drummer.sim.hits` names and reads them) are wrapped in mjlab
``ContactSensor`` instances. Every physics substep (mjlab calls ``Sensor.update`` inside the
decimation loop) their data go through the onset state machine of :mod:`robot_drummer.functional.hits`,
so a tap that touches and leaves within one substep is seen; ``ContactSensor.compute_first_contact``
would only see contacts still present at the end of the env step.

Import this module after mjlab (``tasks/`` does; :mod:`robot_drummer.sim.scene` imports mjlab first):
mjlab's own ``__init__`` loads this project's task entry point, which builds a scene with these sensors.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import torch
from mjlab.sensor import ContactMatch, ContactSensorCfg
from mjlab.sensor.sensor import Sensor, SensorCfg

from robot_drummer.functional.hits import HitState, hit_substep, new_hit_state, reset_hit_state
from robot_drummer.music.kit import DRUMS, NUM_DRUMS, PEDALS
from robot_drummer.sim.hits import contact_sensor_name
from robot_drummer.sim.names import HIT_SENSOR, KIT, PEDAL_SENSOR, ROBOT, TIP_GEOMS, head_geom_name
from robot_drummer.sim.pedals import striker_geom_name, target_geom_name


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

    name: str = HIT_SENSOR
    robot_name: str = ROBOT
    kit_name: str = KIT
    force_threshold: float = 5.0  # N
    decimation: int = 4  # physics substeps per control step (set by the env config)

    def build(self) -> DrumHitSensor:
        return DrumHitSensor(self)


@dataclass(kw_only=True)
class PedalHitSensorCfg(DrumHitSensorCfg):
    """Config of :class:`PedalHitSensor`: the full kit's kicks and hi-hat chicks."""

    name: str = PEDAL_SENSOR

    def build(self) -> PedalHitSensor:
        return PedalHitSensor(self)


def contact_sensor(cfg: DrumHitSensorCfg, target: str, primary: ContactMatch, target_geom: str):
    """The contact sensor of one drum (or pedal): ``primary`` strikers on the kit's ``target_geom``, the
    two fields the hit detector reads, the strongest contact of each striker."""
    return ContactSensorCfg(
        name=contact_sensor_name(cfg.name, target),
        primary=primary,
        secondary=ContactMatch(mode="geom", pattern=target_geom, entity=cfg.kit_name),
        fields=("found", "force"),
        reduce="maxforce",
    ).build()


class DrumHitSensor(Sensor[DrumHitData]):
    """Per-substep stick/drum hit detection (see module docstring)."""

    def __init__(self, cfg: DrumHitSensorCfg) -> None:
        super().__init__()
        self.cfg = cfg
        self._contacts = self._contact_cfgs()
        self.state: HitState = new_hit_state(0)

    def _contact_cfgs(self) -> list:
        cfg = self.cfg
        primary = ContactMatch(mode="geom", pattern=TIP_GEOMS, entity=cfg.robot_name)
        return [contact_sensor(cfg, drum, primary, head_geom_name(drum)) for drum in DRUMS]

    @property
    def shape(self) -> tuple[int, int]:
        """(strikers, targets) of the state: 2 sticks × 6 drums."""
        return 2, NUM_DRUMS

    def edit_spec(self, scene_spec: mujoco.MjSpec, entities) -> None:
        for c in self._contacts:
            c.edit_spec(scene_spec, entities)

    def initialize(self, mj_model, model, data, device: str) -> None:
        for c in self._contacts:
            c.initialize(mj_model, model, data, device)
        self.state = new_hit_state(data.time.shape[0], device, *reversed(self.shape))

    @property
    def engaged(self) -> torch.Tensor:
        """``[B, 2, 6]`` bool: the tip is resting on the head since its last hit."""
        return self.state.engaged

    def _read_contacts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(touching [B, 2, 6] bool, normal force [B, 2, 6]) of the current substep."""
        found, force = [], []
        for c in self._contacts:
            d = c.data
            if d.found is None or d.force is None:  # both are in the sensor's `fields`
                raise RuntimeError(f"contact sensor {c.cfg.name} reports no found/force")
            found.append(d.found > 0)  # [B, 2]
            force.append(d.force[..., 0].abs())  # normal component, contact frame
        return torch.stack(found, dim=-1), torch.stack(force, dim=-1)

    def update(self, dt: float) -> None:
        super().update(dt)
        for c in self._contacts:
            c.update(dt)
        touching, force = self._read_contacts()
        self.state = hit_substep(self.state, touching, force, self.cfg.force_threshold, self.cfg.decimation)

    def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
        super().reset(env_ids)
        for c in self._contacts:
            c.reset(env_ids)
        reset_hit_state(self.state, slice(None) if env_ids is None else env_ids)

    def _compute_data(self) -> DrumHitData:
        s = self.state
        return DrumHitData(s.hits.clone(), s.peak.clone(), s.onset.clone())


class PedalHitSensor(DrumHitSensor):
    """The full kit's pedal strikes, with the stick hits' rule: state ``[B, 1, 2]`` (one striker per pedal:
    the kick's beater on the bass drum head, the hi-hat pedal on its stop)."""

    def _contact_cfgs(self) -> list:
        cfg = self.cfg
        return [
            contact_sensor(
                cfg,
                pedal,
                ContactMatch(mode="geom", pattern=striker_geom_name(pedal), entity=cfg.kit_name),
                target_geom_name(pedal),
            )
            for pedal in PEDALS
        ]

    @property
    def shape(self) -> tuple[int, int]:
        return 1, len(PEDALS)
