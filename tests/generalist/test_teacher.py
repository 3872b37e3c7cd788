"""The corrective teacher: on the planner's own path it labels the closed loop's own action; from a
state off that path (a stick held back) its action brings the strike back into its step."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robot_drummer.generalist.demos import make_teacher, play_window
from robot_drummer.generalist.learn import generalist_task
from robot_drummer.generalist.teacher import Teacher
from robot_drummer.mdp.sticks import stick_assignment
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.planner.assign import LEFT, RIGHT
from robot_drummer.planner.plan import Planner
from robot_drummer.planner.poses import build_poses
from robot_drummer.planner.scene import Scene
from robot_drummer.planner.timing import ARMS, ClosedLoop
from tests.helpers import excerpt


@pytest.fixture
def setup(planner_caches):
    planner_caches.fresh()
    task = generalist_task()
    chain = excerpt(load_song("builtin:rock-beat").chain, 3.0)
    cfg = task.planner_cfg()
    window = play_window(chain, task)
    plan = Planner(chain, cfg, *window, workers=1)
    return task, chain, cfg, window, plan


def _play(chain, task, teacher, act):
    """Play the whole window in the native env: ``act(i, t, label row) -> command row``; the rows labelled
    and each song step's hits."""
    env = NativePlayEnv(chain, task, 1)
    env.reset()
    labels, hits = [], np.zeros((chain.num_steps, 2, 6), dtype=bool)
    rest, scale, played = teacher.rest, task.action_scale, None
    for i in range(env.end_step - env.start_step + 1):
        t = int(env.song_step[0])
        labels.append(teacher.label(t, env.sim.state[0], env.sim.hit_state.engaged[0], played))
        played = act(i, t, labels[-1])
        env.step(torch.as_tensor((played - rest)[None] / scale, dtype=torch.float32))
        if 0 <= t < chain.num_steps:
            hits[t] = env.step_hits()[0][0]
    env.close()
    return np.stack(labels), hits


def test_on_the_planners_own_path_the_label_is_the_closed_loops_own_action(setup):
    task, chain, cfg, window, plan = setup
    a, damping = plan.assignment, plan.waist_damping or 0.0
    loop = ClosedLoop(Scene(cfg), build_poses(cfg), cfg.params, (a.for_stick(LEFT), a.for_stick(RIGHT)), *window,
                      damping)  # fmt: skip
    table, _ = loop.run()
    teacher = Teacher(cfg, a, damping, window)
    labels, _ = _play(chain, task, teacher, lambda i, t, label: table[i])  # the closed loop's table replayed
    np.testing.assert_allclose(labels, table, atol=1e-6)


def test_a_stick_held_back_is_brought_back_into_its_step_where_the_table_strikes_late(setup):
    task, chain, cfg, window, plan = setup
    a = plan.assignment
    strike = a.for_stick(LEFT)[2]  # the left stick's third hi-hat stroke of the excerpt (step 30)
    assert (strike.step, strike.drum) == (30, 3)
    hold_from, hold = strike.step - 4, 3  # the arm stays where it was for 3 steps, 4 steps before the strike

    def player(follow: str):
        frozen = {}

        def act(i, t, label):
            row = label.copy() if follow == "teacher" or t < hold_from else plan.commands[i].copy()
            if t == hold_from - 1:
                frozen["arm"] = row[ARMS[LEFT]].copy()
            if hold_from <= t < hold_from + hold:
                row[ARMS[LEFT]] = frozen["arm"]
            return row

        _, hits = _play(chain, task, Teacher(cfg, a, plan.waist_damping or 0.0, window), act)
        return hits[strike.step, LEFT, strike.drum], hits[strike.step + 1, LEFT, strike.drum]

    assert player("teacher") == (True, False)  # the closed loop from the late state: struck in its step
    assert player("table") == (False, True)  # the table's actions at those steps: a step late


def test_the_travel_goes_on_from_what_the_player_commanded(setup):
    """A player that commanded other joint targets than the teacher's: the teacher's bounded-speed travel
    goes on from those (what the player sees as its last action), not from its own command."""
    task, chain, cfg, window, plan = setup
    a, damping = plan.assignment, plan.waist_damping or 0.0
    told, seen = Teacher(cfg, a, damping, window), Teacher(cfg, a, damping, window)
    env = NativePlayEnv(chain, task, 1)
    env.reset()
    state, engaged = env.sim.state[0], env.sim.hit_state.engaged[0]
    t = window[0]
    first = told.label(t, state, engaged)
    assert np.array_equal(seen.label(t, state, engaged), first)
    own = told.label(t + 1, state, engaged, played=first)  # it played the label: the teacher's own travel
    held = seen.label(t + 1, state, engaged, played=first + 1.0)  # it commanded every joint 1 rad further
    env.close()
    rate = cfg.params.travel_rate
    # The travelling joints come back from 1 rad further by at most the travel rate; the others (the waist, a
    # stroke's arm) are not rate-limited and are the teacher's own.
    assert np.abs(held - own).max() >= 1.0 - rate - 1e-6


def test_a_player_shown_the_stick_schedule_is_taught_with_its_assignment_and_no_set_up(setup, monkeypatch):
    import robot_drummer.generalist.demos as demos

    task, chain, _, _, plan = setup
    assert task.observe_sticks
    env = NativePlayEnv(chain, task, 1)
    try:
        hidden = make_teacher("corrective", chain, task.replace(observe_sticks=False), env).teachers[0].loop
        monkeypatch.setattr(demos, "Planner", None)  # the schedule's teacher reads no set-up
        shown = make_teacher("corrective", chain, task, env).teachers[0].loop
    finally:
        env.close()
    schedule = stick_assignment(chain, task)
    assert [list(shown.strikes[s]) for s in (LEFT, RIGHT)] == [schedule.for_stick(s) for s in (LEFT, RIGHT)]
    assert [list(hidden.strikes[s]) for s in (LEFT, RIGHT)] == [plan.assignment.for_stick(s) for s in (LEFT, RIGHT)]
    assert shown.waist_damping == task.planner.waist_damping[0] and hidden.waist_damping == (plan.waist_damping or 0.0)
