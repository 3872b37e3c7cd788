"""The stick schedule: which stick plays each contact goal (``TaskOptions.observe_sticks``).

The planner's stick assignment (:func:`robot_drummer.planner.plan.assign`, its first variant: the default
costs) is a Viterbi pass over the chain with the kit's head positions and the strokes' times: no
simulation of the song, well under a second for a four-minute song. A policy shown it knows which
stick is to strike which drum when, as the planner (and the generalist's corrective teacher, which keeps
this assignment) does; without it, a network imitating the planner must guess the planner's choice.
"""

from __future__ import annotations

import numpy as np

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import NUM_DRUMS
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.assign import Assignment

SCHEDULE_VARIANT = 0  # PlannerParams.assignments[0]: the default costs


def stick_assignment(chain: ContactChain, opts: TaskOptions) -> Assignment:
    """The stick schedule's assignment of ``chain`` under ``opts`` (the kit's poses: cached per kit)."""
    from robot_drummer.planner.plan import assign
    from robot_drummer.planner.poses import build_poses

    cfg = opts.planner_cfg()
    return assign(chain, cfg, build_poses(cfg), SCHEDULE_VARIANT)


def stick_targets(chain: ContactChain, opts: TaskOptions) -> np.ndarray:
    """``[T, 2·6]`` float32: 1 where the schedule gives stick s (left, then right) drum d in song step t."""
    out = np.zeros((chain.num_steps, 2, NUM_DRUMS), dtype=np.float32)
    for s in stick_assignment(chain, opts).strikes:
        out[s.step, s.stick, s.drum] = 1.0
    return out.reshape(chain.num_steps, 2 * NUM_DRUMS)
