"""The repair pass: the planner replays its closed-loop table and re-times the strikes that went wrong."""

import dataclasses

import numpy as np
import pytest

from robot_drummer.music.song import load_song
from robot_drummer.planner import repair
from robot_drummer.planner.assign import LEFT, RIGHT
from robot_drummer.planner.plan import Planner
from robot_drummer.planner.poses import arm_joints
from robot_drummer.planner.repair import repair_commands
from robot_drummer.planner.timing import replay_f1
from robot_drummer.sim.robot import ACTUATED_JOINTS
from robot_drummer.tasks.drumming.drumming_env_cfg import TaskOptions


def _unrepaired(song: str, timing: str = "closed-loop"):
    chain = load_song(song).chain
    cfg = dataclasses.replace(TaskOptions(planner_timing=timing).planner_cfg(), repair=False, waist_damping=(0.0,))
    plan = Planner(chain, cfg)
    assert plan.repair is None
    return chain, cfg, plan


@pytest.fixture(scope="module")
def five_four():
    """The closed-loop table of the hardest built-in (a 160-BPM ride pattern: strikes land early and late)."""
    chain, cfg, plan = _unrepaired("builtin:five-four")
    fixed, report = repair_commands(cfg, plan.commands, chain.targets, plan.start_step)
    return chain, cfg, plan, fixed, report


def test_repair_fixes_wrong_strikes(five_four):
    chain, cfg, plan, fixed, report = five_four
    before = replay_f1(cfg, plan.commands, chain.targets, plan.start_step)
    after = replay_f1(cfg, fixed, chain.targets, plan.start_step)
    assert report.f1_before == pytest.approx(before)
    # What the pass scored while it edited (from saved and restored simulator states) is what a
    # fresh replay of its table plays: the restore is exact.
    assert report.f1_after == pytest.approx(after)
    assert report.kept > 0 and report.examined >= report.kept
    assert after > before + 0.05  # measured: 0.459 → 0.603


def test_repair_only_retimes_rows_the_table_has(five_four):
    """Every edited arm command is one of that arm's commands in the closed-loop table (shifted in time)."""
    _, _, plan, fixed, _ = five_four
    assert not np.array_equal(fixed, plan.commands)
    for s in (LEFT, RIGHT):
        cols = [ACTUATED_JOINTS.index(j) for j in arm_joints(s)]
        known = {r.tobytes() for r in plan.commands[:, cols]}
        assert all(r.tobytes() in known for r in fixed[:, cols])


def test_a_table_that_plays_every_strike_is_left_alone():
    chain, cfg, plan = _unrepaired("builtin:rock-beat", timing="open-loop")
    assert replay_f1(cfg, plan.commands, chain.targets, plan.start_step) == 1.0
    fixed, report = repair_commands(cfg, plan.commands, chain.targets, plan.start_step)
    assert report.examined == 0 and np.array_equal(fixed, plan.commands)


def test_edits_that_lose_the_song_are_dropped(five_four, monkeypatch):
    """If the edited table scored below the original over the whole song, the original is returned."""
    chain, cfg, plan, _, _ = five_four
    monkeypatch.setattr(repair, "replay_f1", lambda *a: 1.0)  # pretend the original was perfect
    fixed, report = repair_commands(cfg, plan.commands, chain.targets, plan.start_step)
    assert np.array_equal(fixed, plan.commands) and report.kept == 0


def test_planner_repairs_its_closed_loop_table(five_four):
    chain, cfg, unrepaired, fixed, _ = five_four
    plan = Planner(chain, dataclasses.replace(cfg, repair=True))
    assert plan.repair is not None and plan.repair.kept > 0
    np.testing.assert_array_equal(plan.commands, fixed)
    assert replay_f1(cfg, plan.commands, chain.targets, plan.start_step) > replay_f1(
        cfg, unrepaired.commands, chain.targets, unrepaired.start_step
    )


def test_planner_keeps_the_waist_feedback_that_plays_best(tmp_path, monkeypatch):
    """tom-fills: the arms' tom strikes swing the shared waist; with the feedback variant tried too the
    planner keeps it (measured 0.917 vs 0.817 without), and the cached table says which it kept."""
    monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(tmp_path))
    chain = load_song("builtin:tom-fills").chain
    cfg = TaskOptions(planner_timing="closed-loop").planner_cfg()
    assert cfg.waist_damping == (0.0, 0.05)
    only = Planner(chain, dataclasses.replace(cfg, waist_damping=(0.0,)))
    both = Planner(chain, cfg)
    f_only, f_both = (replay_f1(cfg, p.commands, chain.targets, p.start_step) for p in (only, both))
    assert only.waist_damping == 0.0 and both.waist_damping == 0.05
    assert f_both > f_only + 0.05, (f_only, f_both)
    assert both.repair is not None and both.repair.f1_after == pytest.approx(f_both)
    again = Planner(chain, cfg)  # from the cache
    assert again.waist_damping == 0.05
    np.testing.assert_array_equal(again.commands, both.commands)
