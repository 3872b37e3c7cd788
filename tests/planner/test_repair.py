"""The repair pass: the planner replays its closed-loop table and re-times the strikes that went wrong."""

import dataclasses

import numpy as np
import pytest

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.music.song import load_song
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner import repair
from robot_drummer.planner.assign import LEFT, RIGHT, AssignCosts
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.plan import Planner
from robot_drummer.planner.poses import arm_joints
from robot_drummer.planner.repair import repair_commands
from robot_drummer.planner.scene import Scene
from robot_drummer.planner.scene import replay_f1 as scene_replay_f1
from robot_drummer.sim.robot import ACTUATED_JOINTS
from tests.floors import at_least


def _with(cfg, **params):
    """``cfg`` with some planner parameters changed."""
    return dataclasses.replace(cfg, params=dataclasses.replace(cfg.params, **params))


def replay_f1(cfg, commands, targets, start_step) -> float:
    return scene_replay_f1(Scene(cfg), commands, targets, start_step)


def _repair(cfg, commands, targets, start_step):
    return repair_commands(Scene(cfg), cfg.params, commands, targets, start_step)


def _unrepaired(song: str, timing: str = "closed-loop"):
    chain = load_song(song).chain
    cfg = _with(
        TaskOptions(planner=PlannerParams(timing=timing)).planner_cfg(),
        repair=False,
        waist_damping=(0.0,),
        assignments=(AssignCosts(),),
    )
    plan = Planner(chain, cfg)
    assert plan.repair is None
    return chain, cfg, plan


@pytest.fixture(scope="module")
def five_four():
    """The closed-loop table of the hardest built-in (a 160-BPM ride pattern: strikes land early and late)."""
    chain, cfg, plan = _unrepaired("builtin:five-four")
    fixed, report = _repair(cfg, plan.commands, chain.targets, plan.start_step)
    return chain, cfg, plan, fixed, report


@pytest.mark.slow
def test_repair_fixes_wrong_strikes(five_four):
    chain, cfg, plan, fixed, report = five_four
    before = replay_f1(cfg, plan.commands, chain.targets, plan.start_step)
    after = replay_f1(cfg, fixed, chain.targets, plan.start_step)
    assert report.f1_before == pytest.approx(before)
    # What the pass scored while it edited (from saved and restored simulator states) is what a
    # fresh replay of its table plays: the restore is exact.
    assert report.f1_after == pytest.approx(after)
    assert report.kept > 0 and report.examined >= report.kept
    at_least("repair/five-four/gain", after - before)


@pytest.mark.slow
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
    fixed, report = _repair(cfg, plan.commands, chain.targets, plan.start_step)
    assert report.examined == 0 and np.array_equal(fixed, plan.commands)


@pytest.mark.slow
def test_edits_that_lose_the_song_are_dropped(five_four, monkeypatch):
    """If the edited table scored below the original over the whole song, the original is returned."""
    chain, cfg, plan, _, _ = five_four
    monkeypatch.setattr(repair, "replay_f1", lambda *a: 1.0)  # pretend the original was perfect
    fixed, report = _repair(cfg, plan.commands, chain.targets, plan.start_step)
    assert np.array_equal(fixed, plan.commands) and report.kept == 0


@pytest.mark.slow
def test_planner_repairs_its_closed_loop_table(five_four):
    chain, cfg, unrepaired, fixed, _ = five_four
    plan = Planner(chain, _with(cfg, repair=True))
    assert plan.repair is not None and plan.repair.kept > 0
    np.testing.assert_array_equal(plan.commands, fixed)
    assert replay_f1(cfg, plan.commands, chain.targets, plan.start_step) > replay_f1(
        cfg, unrepaired.commands, chain.targets, unrepaired.start_step
    )


@pytest.mark.slow
def test_planner_keeps_the_waist_feedback_that_plays_best(planner_caches):
    """fill-groove: the arms' strikes round the kit swing the shared waist; with the feedback variant tried
    too the planner keeps it (the F1 it gains: tests/floors.json), and the cached table says which it kept."""
    planner_caches.fresh()
    chain = load_song("builtin:fill-groove").chain
    cfg = TaskOptions(planner=PlannerParams(timing="closed-loop", dynamics=False)).planner_cfg()
    assert cfg.params.waist_damping == (0.0, 0.05)
    only = Planner(chain, _with(cfg, waist_damping=(0.0,)))
    both = Planner(chain, cfg)
    f_only, f_both = (replay_f1(cfg, p.commands, chain.targets, p.start_step) for p in (only, both))
    assert only.waist_damping == 0.0 and both.waist_damping == 0.05
    at_least("planner/fill-groove/waist-feedback-gain", f_both - f_only)
    assert both.repair is not None and both.repair.f1_after == pytest.approx(f_both)
    again = Planner(chain, cfg)  # from the cache
    assert again.waist_damping == 0.05
    np.testing.assert_array_equal(again.commands, both.commands)


def _ride_groove(bars: int = 4, bpm: float = 124.0) -> ContactChain:
    """The full-song's chorus: ride eighths, snare on 2 and 4 (with the ride on the same step)."""
    beat = 60.0 / bpm
    times, drums = [], []
    for bar in range(bars):
        times += [0.5 + (4 * bar + 0.5 * k) * beat for k in range(8)] + [0.5 + (4 * bar + b) * beat for b in (1, 3)]
        drums += [DRUM_INDEX["cymbal2"]] * 8 + [DRUM_INDEX["snare"]] * 2
    return ContactChain.from_hits(np.array(times), np.array(drums), fps=50.0, duration_s=times[-1] + 1.0)


@pytest.mark.slow
def test_planner_keeps_the_stick_assignment_that_plays_best(planner_caches):
    """Ride eighths with snare backbeats: the body-side costs give the backbeat's ride to the left stick
    and the snare to the right, which then has no time back round the ride's rim; the assignment that lets
    the sticks cross keeps the right stick on the ride (the F1 it gains: tests/floors.json), and the planner,
    trying both, keeps it — and says so from the cache too."""
    planner_caches.fresh()
    chain = _ride_groove()
    cfg = _with(TaskOptions(planner=PlannerParams(timing="closed-loop")).planner_cfg(), waist_damping=(0.0,))
    assert len(cfg.params.assignments) == 2 and cfg.params.assignments[0] == AssignCosts()
    only = Planner(chain, _with(cfg, assignments=cfg.params.assignments[:1]))
    both = Planner(chain, cfg)
    f_only, f_both = (replay_f1(cfg, p.commands, chain.targets, p.start_step) for p in (only, both))
    assert only.assignment_variant == 0 and both.assignment_variant == 1
    at_least("planner/ride-groove/assignment-gain", f_both - f_only)
    assert both.repair is not None and both.repair.f1_after == pytest.approx(f_both)
    ride, snare = DRUM_INDEX["cymbal2"], DRUM_INDEX["snare"]
    assert {s.stick for s in both.assignment.strikes if s.drum == snare} == {LEFT}
    assert {s.stick for s in both.assignment.strikes if s.drum == ride} == {RIGHT}
    assert {s.stick for s in only.assignment.strikes if s.drum == ride} == {LEFT, RIGHT}
    again = Planner(chain, cfg)  # from the cache
    assert again.assignment_variant == 1 and again.assignment.strikes == both.assignment.strikes
    np.testing.assert_array_equal(again.commands, both.commands)
    # The variants' tables are computed side by side where there are cores for them; on one core,
    # one after the other, the planner keeps exactly the same table.
    planner_caches.fresh("one-core")
    serial = Planner(chain, cfg, workers=1)
    assert serial.assignment_variant == 1
    np.testing.assert_array_equal(serial.commands, both.commands)
