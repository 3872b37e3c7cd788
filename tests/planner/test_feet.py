"""The planner's feet: every kick and chick in its step, the hi-hat in the asked state; the plan holds when played."""

import numpy as np
import pytest

from robot_drummer.evaluate.report import score_rollouts
from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.song import load_song
from robot_drummer.options.evaluate import baseline_task
from robot_drummer.planner.feet import HIHAT, FeetParams, FootPlanner


def test_feet_plan_lands_every_kick_and_keeps_the_hihat_closed_for_closed_notes():
    song = load_song("builtin:rock-beat", kit="full")
    task = baseline_task(kit="full")
    start, end = int(song.chain.steps[0]) - 10, song.chain.num_steps + 5
    plan = FootPlanner(task.planner_cfg()).plan(song.feet, song.chain.targets[:, HIHAT], start, end)
    kicks = np.flatnonzero(song.feet.chain.targets[:, 0])
    played = np.flatnonzero(plan.onsets[:, 0]) + start
    assert played.tolist() == kicks.tolist()
    assert not plan.onsets[:, 1].any()  # no chick asked, none played (closed = held gently)
    assert plan.late == {"kick": 0, "hihat_pedal": 0}
    assert plan.leg_targets.shape == (end - start + 1, 6)
    assert plan.targets_at(np.array([start - 5, end + 5])).shape == (2, 6)
    p = FeetParams()
    assert p.kick_press[0] < p.kick_press[1] and p.chick_press[0] < p.chick_press[1]


# The planner's feet played in the native env, per limb and articulation: tests/test_cli_full_kit.py (play
# builtin:open-hihat, evaluate builtin:five-four through the CLI: the same rollouts) and, against mjlab,
# tests/native/test_full_kit_equivalence.py.


@pytest.mark.slow
def test_paper_kit_rollouts_have_no_pedals():
    song = load_song("builtin:rock-beat")
    ro = rollout(song.chain, baseline_task(), "zero", 1)
    assert ro.pedals is None
    sc = score_rollouts(ro)
    assert "per_limb" not in sc and set(sc["per_drum"]) == {"snare", "tom1", "tom2", "hihat", "cymbal1", "cymbal2"}
    with pytest.raises(ValueError, match="feet part"):
        rollout(song.chain, baseline_task(kit="full"), "zero", 1)
