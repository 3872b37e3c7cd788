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


@pytest.mark.slow
@pytest.mark.parametrize("spec", ["builtin:open-hihat", "builtin:five-four"])
def test_full_kit_planner_plays_feet_as_planned_in_the_native_env(spec):
    song = load_song(spec, kit="full")
    ro = rollout(song.chain, baseline_task(kit="full"), "planner", 1, feet=song.feet)
    sc = score_rollouts(ro)
    assert sc["kit"] == "full" and set(sc["per_limb"]) == {"sticks", "right foot", "left foot"}
    assert sc["per_limb"]["right foot"]["f1"]["mean"] == 1.0
    assert sc["per_limb"]["left foot"]["f1"]["mean"] == 1.0
    assert set(sc["per_drum"]) >= {"kick", "hihat_pedal"}
    targets, executed = ro.whole_kit(0)
    assert targets.shape[1] == executed.shape[1] == 8
    if spec == "builtin:open-hihat":
        assert song.feet.hihat_open.sum() == 8
        assert sc["articulation_accuracy"]["mean"] == 1.0
        log = ro.hit_log(0)
        assert {h["articulation"] for h in log if h["drum"] == "hihat" and h["result"] == "correct"} == {
            "open",
            "closed",
        }
        assert {h["stick"] for h in log if h["drum"] == "kick"} == {"right foot"}


@pytest.mark.slow
def test_paper_kit_rollouts_have_no_pedals():
    song = load_song("builtin:rock-beat")
    ro = rollout(song.chain, baseline_task(), "zero", 1)
    assert ro.pedals is None
    sc = score_rollouts(ro)
    assert "per_limb" not in sc and set(sc["per_drum"]) == {"snare", "tom1", "tom2", "hihat", "cymbal1", "cymbal2"}
    with pytest.raises(ValueError, match="feet part"):
        rollout(song.chain, baseline_task(kit="full"), "zero", 1)
