"""Reading the scene's hit sensors in plain MuJoCo: which stick struck which drum.

One MuJoCo contact sensor per drum (primary: both stick-tip geoms; secondary: that drum's
head geom; ``maxforce`` reduction), and per pedal on the full kit, added to the scene by
mjlab's sensors (:mod:`robot_drummer.sim.sensors`). The planner and the native backend read
their ``sensordata`` here every physics substep, through the onset rule of
:mod:`robot_drummer.functional.hits`. This module imports no mjlab.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robot_drummer.functional.hits import hit_control_step, hit_substep, new_hit_state
from robot_drummer.functional.velocity import force_to_velocity
from robot_drummer.music.kit import DRUMS, NUM_DRUMS, PEDALS
from robot_drummer.sim.names import HIT_SENSOR, PEDAL_SENSOR, TIP_GEOMS
from robot_drummer.sim.pedals import striker_geom_name


def contact_sensor_name(sensor: str, drum: str) -> str:
    """Name of the MuJoCo contact sensor of one drum."""
    return f"{sensor}_{drum}"


def sensor_addresses(
    model: mujoco.MjModel, sensor: str, strikers: list[tuple[str, ...]], targets: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """``sensordata`` addresses (found, force), each ``[S, D]``, of a hit sensor's contact data: target d's
    contact sensor, striker geom s (``strikers[d][s]``). mjlab names its MuJoCo sensors
    ``<sensor>_<target>_<primary geom>_<field>``."""
    shape = (len(strikers[0]), len(targets))
    found, force = np.zeros(shape, int), np.zeros(shape, int)
    for d, target in enumerate(targets):
        for s, geom in enumerate(strikers[d]):
            base = f"{contact_sensor_name(sensor, target)}_{geom}"
            found[s, d] = model.sensor_adr[model.sensor(f"{base}_found").id]
            force[s, d] = model.sensor_adr[model.sensor(f"{base}_force").id]
    return found, force


def hit_sensor_addresses(model: mujoco.MjModel, sensor: str = HIT_SENSOR) -> tuple[np.ndarray, np.ndarray]:
    """``sensordata`` addresses of the hit sensor's contact data in a compiled scene, each ``[2, 6]`` (stick × drum).

    (found, force): the number of tip/head contacts, and the first (normal) force
    component in the contact frame — the two fields :class:`DrumHitSensor` reads.
    """
    return sensor_addresses(model, sensor, [TIP_GEOMS] * NUM_DRUMS, DRUMS)


def read_contacts(
    sensordata: np.ndarray, found_adr: np.ndarray, force_adr: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(touching bool, normal force magnitude) ``[..., 2, 6]`` from plain-MuJoCo ``sensordata [..., nsensordata]``."""
    return sensordata[..., found_adr] > 0, np.abs(sensordata[..., force_adr])


# Re-exported for the plain-MuJoCo users of the scene (planner, native rollouts): the hit rule and
# a hit's loudness.
__all__ = ["force_to_velocity", "hit_control_step", "hit_substep", "new_hit_state"]


def pedal_sensor_addresses(model: mujoco.MjModel, sensor: str = PEDAL_SENSOR) -> tuple[np.ndarray, np.ndarray]:
    """``sensordata`` addresses (found, force) of the pedal sensor's contacts, each ``[1, 2]`` (striker × pedal)."""
    return sensor_addresses(model, sensor, [(striker_geom_name(p),) for p in PEDALS], PEDALS)
