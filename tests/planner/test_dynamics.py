"""The planner plays dynamics: loud strikes louder than soft ones, the velocity-blind planner does not."""

import numpy as np
import pytest
from scipy.stats import spearmanr

from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX, NUM_DRUMS
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.params import PlannerParams
from tests.floors import at_least

SN, HH = DRUM_INDEX["snare"], DRUM_INDEX["hihat"]


def _accents() -> ContactChain:
    """Snare and hi-hat alternating accents (120) and ghost notes (20-40), 12 control steps apart."""
    n = 16
    steps = 30 + 12 * np.arange(n)
    drums = np.zeros((n, NUM_DRUMS), bool)
    drums[np.arange(n), np.where(np.arange(n) % 4 < 2, SN, HH)] = True
    velocities = np.where(drums, np.where(np.arange(n) % 2 == 0, 120, 20 + 2 * np.arange(n))[:, None], 0)
    return ContactChain(steps, drums, velocities, name="accents")


def _played(dynamics: bool) -> tuple[np.ndarray, np.ndarray, dict, np.ndarray]:
    chain = _accents()
    task = TaskOptions(planner=PlannerParams(timing="closed-loop", dynamics=dynamics))
    ro = rollout(chain, task, "planner", num_rollouts=1, backend="native")
    log = [h for h in ro.hit_log(0) if h["result"] == "correct"]
    assert len(log) == len(chain)  # every strike on time either way
    target = np.array([h["target_velocity"] for h in log])
    return target, np.array([h["velocity"] for h in log]), ro.planner or {}, ro.velocities(0)


@pytest.fixture(scope="module")
def both():
    return _played(True), _played(False)


@pytest.mark.slow
def test_accents_are_louder_than_ghost_notes(both):
    (target, played, planner, _), _ = both
    loud, soft = played[target >= 100], played[target < 100]
    assert loud.min() > soft.max(), (loud, soft)
    at_least("planner/accents/velocity-spearman", spearmanr(target, played).statistic)
    assert planner["rushed"] == 0  # 12 steps between a stick's strikes: time for the top lift


@pytest.mark.slow
def test_the_velocity_blind_planner_plays_one_intensity(both):
    _, (target, played, _, _) = both
    loud, soft = played[target >= 100], played[target < 100]
    # Not ordered by the targets: some ghost note is at least as loud as some accent.
    assert soft.max() >= loud.min(), (loud, soft)


@pytest.mark.slow
def test_hit_log_carries_target_and_played_velocity(both):
    (target, played, _, dense), _ = both
    chain = _accents()
    assert target.tolist() == chain.velocities[chain.drums].tolist()  # the chain's V_i, in time order
    assert played.min() >= 1 and played.max() <= 127
    # The log's velocities are the rollout's per-step ones (what the plot and the metrics read).
    assert played.tolist() == dense[chain.steps][chain.drums].tolist()
