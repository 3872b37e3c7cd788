"""The planner drummer: stick assignment, IK strike poses, and its score against the baselines."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from robot_drummer.errors import UsageError
from robot_drummer.evaluate.report import score_rollouts
from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.music.song import load_song
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.assign import LEFT, RIGHT, assign_sticks
from robot_drummer.planner.params import PlannerParams
from robot_drummer.planner.poses import HOME, WAIST, build_poses, strike_point, via_points
from robot_drummer.scene_cfg import KitCfg
from robot_drummer.sim.robot import ACTUATED_JOINTS
from tests.floors import at_least
from tests.helpers import excerpt

HEADS = KitCfg().heads()
DRUM_POS = np.stack([HEADS[d][0] for d in HEADS])
REST = np.stack([HEADS["hihat"][0], HEADS["snare"][0]]) + [0, 0, 0.05]
PARAMS = PlannerParams()
PRESSES, PRESS, LIFTS = PARAMS.presses, PARAMS.press, PARAMS.lifts


def _chain(rows, steps, sticks=None):
    drums = np.zeros((len(rows), 6), dtype=bool)
    for i, r in enumerate(rows):
        drums[i, [DRUM_INDEX[d] for d in r]] = True
    return ContactChain(steps, drums, sticks=sticks)


def test_no_stick_in_two_places_and_polyphony_drops_reported():
    chain = _chain([["snare", "hihat"], ["snare", "hihat", "cymbal1", "tom1"], ["tom2"], ["hihat"]], [10, 30, 50, 51])
    a = assign_sticks(chain, DRUM_POS, REST)
    per_step = {}
    for s in a.strikes:
        per_step.setdefault(s.step, []).append(s.stick)
    assert all(len(v) == len(set(v)) for v in per_step.values())  # one drum per stick per step
    assert sum(len(v) for v in per_step.values()) == 2 + 2 + 1 + 1
    assert len(a.dropped) == 2 and all(step == 30 for step, _ in a.dropped)
    # Two strikes one step apart go to different sticks.
    assert {s.stick for s in a.strikes if s.step in (50, 51)} == {LEFT, RIGHT}


def test_explicit_sticks_are_honoured():
    sticks = np.array([[False, True], [True, False], [False, False]])  # right, left, either
    chain = _chain([["hihat"], ["snare"], ["snare"]], [10, 40, 70], sticks=sticks)
    a = assign_sticks(chain, DRUM_POS, REST)
    by_step = {s.step: s.stick for s in a.strikes}
    assert by_step[10] == RIGHT and by_step[40] == LEFT


def test_natural_sticking_for_a_rock_beat():
    a = assign_sticks(load_song("builtin:rock-beat").chain, DRUM_POS, REST)
    snare = [s.stick for s in a.strikes if s.drum == DRUM_INDEX["snare"]]
    assert snare and all(st == RIGHT for st in snare)  # snare is on the robot's right


def test_strike_poses_reach_every_head_and_lifts_hold_under_gravity():
    """IK reaches every head; a commanded lift pose, held by the PD under gravity, puts the tip where planned."""
    import math

    import mujoco

    from robot_drummer.sim.names import ROBOT, TIP_SITES, scoped
    from robot_drummer.sim.scene import actuated_joint_indices, compile_scene

    task = TaskOptions()
    poses = build_poses(task.planner_cfg())
    assert np.all(poses.reach_error < 3e-3), poses.reach_error
    assert all(0 < a < b for a, b in zip(PRESSES, PRESSES[1:], strict=False)) and 0 <= PRESS < len(PRESSES)
    # The shared waist stays straight wherever the arm alone reaches: here, for every head.
    w = ACTUATED_JOINTS.index(WAIST)
    assert np.all(poses.strike[:, :, :, w] == 0) and np.all(poses.lift[:, :, :, w] == 0)
    m = compile_scene(task.drummer, task.kit, task.physics_dt)
    d = mujoco.MjData(m)
    qadr, dadr, act = actuated_joint_indices(m)
    kp = m.actuator_gainprm[act, 0]
    tips = {s: scoped(ROBOT, TIP_SITES[s]) for s in (LEFT, RIGHT)}
    for s, drum in ((LEFT, "hihat"), (RIGHT, "snare"), (RIGHT, "tom2"), (LEFT, "cymbal1")):
        k = list(HEADS).index(drum)
        q_cmd = poses.lift[s, k, 2]
        q = q_cmd.copy()
        for _ in range(100):  # equilibrium of the PD holding q_cmd: kp (q_cmd - q) = gravity(q)
            d.qpos[qadr] = q
            mujoco.mj_forward(m, d)
            q = 0.5 * q + 0.5 * (q_cmd - d.qfrc_bias[dadr] / kp)
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        _, _, tilt = HEADS[drum]
        # Over the head's strike point: its centre, or a cymbal's edge towards the stick's home drum.
        point = strike_point(list(HEADS.values()), k, HOME[s], PARAMS)
        want = point + np.array([-math.sin(tilt), 0, math.cos(tilt)]) * LIFTS[2]
        assert np.linalg.norm(d.site(tips[s]).xpos - want) < 0.01, (drum, d.site(tips[s]).xpos, want)


def test_cymbals_over_hihat_and_snare_are_reached_round_their_rims():
    """Hi-hat → crash goes out past the crash's rim, then up; a drum beside another at its height goes straight."""
    heads = list(HEADS.values())
    hh, c1, sn, t2 = (DRUM_INDEX[d] for d in ("hihat", "cymbal1", "snare", "tom2"))
    up = via_points(heads, hh, c1, 0.012, PARAMS)
    centre, radius, _ = HEADS["cymbal1"]
    assert len(up) == 2
    assert all(np.linalg.norm(p[:2] - centre[:2]) > radius + 0.012 for p in up)  # outside the rim
    assert up[0][2] < centre[2] < up[1][2]  # rise there from below the crash to above it
    down = via_points(heads, c1, hh, 0.012, PARAMS)
    assert len(down) == 2 and down[0][2] > centre[2] > down[1][2]
    assert via_points(heads, sn, hh, 0.012, PARAMS) == []
    # The crash is struck inside its rim, not over the hi-hat's centre.
    p = strike_point(heads, c1, HOME[LEFT], PARAMS)
    assert np.linalg.norm(p[:2] - centre[:2]) < radius and not np.allclose(p, centre)
    assert np.allclose(strike_point(heads, t2, HOME[RIGHT], PARAMS), HEADS["tom2"][0])


@pytest.fixture(scope="module")
def scores():
    chain = load_song("builtin:rock-beat").chain
    out = {}
    for policy in ("planner", "zero", "random"):
        out[policy] = score_rollouts(rollout(chain, TaskOptions(), policy, num_rollouts=1))["f1"]["mean"]
    return out


@pytest.mark.slow
def test_planner_beats_the_baselines_by_a_margin(scores):
    assert scores["zero"] == 0.0
    at_least("planner/rock-beat/f1-over-random", scores["planner"] - scores["random"])


def test_planner_setup_is_cached_on_disk(tmp_path, monkeypatch, solved_poses_file):
    from robot_drummer.planner import poses as P
    from robot_drummer.planner.cache import poses_path

    cfg = TaskOptions().planner_cfg()
    solved = P.build_poses(cfg)  # the test process's (the solve itself: the test below)
    monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(tmp_path))
    monkeypatch.setattr(P, "solve_poses", lambda cfg: solved)
    first = P.build_poses(cfg)
    assert poses_path(cfg).is_file() and poses_path(cfg).parent.parent == tmp_path
    # Another process (nothing kept in memory) loads it instead of solving again.
    monkeypatch.setattr(P, "solve_poses", lambda cfg: pytest.fail("solved again despite the disk cache"))
    again = P.build_poses(cfg)
    np.testing.assert_array_equal(again.strike, first.strike)
    np.testing.assert_array_equal(again.lead, first.lead)
    # A file of another planner version (here: one strike depth) is solved again, not trusted.
    stale = {k: getattr(first, k) for k in P.POSE_FIELDS} | {"strike": first.strike[:, :, 0]}
    np.savez(poses_path(cfg), **stale)
    monkeypatch.setattr(P, "solve_poses", lambda cfg: first)
    assert P.build_poses(cfg) is first
    # Another robot/kit configuration, or other pose parameters, have another key; timing knobs do not.
    other = TaskOptions(kit=KitCfg(scale=0.5)).planner_cfg()
    assert poses_path(other) != poses_path(cfg)
    lifts = dataclasses.replace(cfg, params=dataclasses.replace(cfg.params, lifts=(0.02, 0.05, 0.07)))
    assert poses_path(lifts) != poses_path(cfg)
    timing = dataclasses.replace(cfg, params=dataclasses.replace(cfg.params, horizon=10, timing="closed-loop"))
    assert poses_path(timing) == poses_path(cfg)


@pytest.mark.slow
def test_poses_are_solved_alike_in_one_process_or_two(solved_poses_file):
    """The sticks' poses are solved side by side in forked workers (the test process's, with the cores
    this machine has) or one after the other here: the same arrays."""
    from robot_drummer.planner.poses import POSE_FIELDS, Poses, solve_poses

    with np.load(solved_poses_file) as f:
        cached = Poses(**{k: f[k] for k in POSE_FIELDS})
    serial = solve_poses(TaskOptions().planner_cfg(), workers=1)
    for k in POSE_FIELDS:
        np.testing.assert_array_equal(getattr(serial, k), getattr(cached, k), err_msg=k)


@pytest.mark.slow
def test_closed_loop_prediction_is_what_the_env_plays():
    """The planner's own plain-MuJoCo performance is the native env's: the F1 it predicts is the F1 evaluate
    measures, to the bit (the first 4 s of tom-fills; of the default planner's variants the one it keeps there,
    trying which is tests/planner/test_repair.py's). That mjlab's env plays as the native one is the lockstep
    test's (tests/native/test_equivalence.py, step by step) and, over a whole song,
    test_trained_run_scores_alike_on_native_and_mjlab's (tests/native/test_run_backends.py)."""
    from robot_drummer.planner.assign import AssignCosts
    from robot_drummer.planner.plan import Planner

    chain = excerpt(load_song("builtin:tom-fills").chain, 4.0)
    task = TaskOptions(planner=PlannerParams(timing="best", assignments=(AssignCosts(),), waist_damping=(0.0,)))
    plan = Planner(chain, task.planner_cfg())  # the rollout's window: the play env reads this table from the cache
    assert plan.timing is not None and plan.timing.predictions > len(chain)
    assert set(plan.simulated_f1) == {"open-loop", "closed-loop"}
    predicted = plan.simulated_f1[plan.mode]
    assert plan.mode == "closed-loop" and predicted == max(plan.simulated_f1.values())  # "best" keeps the better
    at_least("planner/tom-fills-4s/closed-loop-f1", plan.simulated_f1["closed-loop"])
    native = score_rollouts(rollout(chain, task, "planner", num_rollouts=1, backend="native"))["f1"]["mean"]
    assert native == pytest.approx(predicted, abs=1e-9)


@pytest.mark.slow
def test_planner_table_is_cached_by_chain_config_and_code(planner_caches, monkeypatch):
    from robot_drummer.planner import plan as PL
    from robot_drummer.planner.cache import table_path

    cache = planner_caches.fresh()
    chain = excerpt(load_song("builtin:rock-beat").chain, 2.0)
    cfg = TaskOptions(planner=PlannerParams(timing="best")).planner_cfg()
    first = PL.Planner(chain, cfg, workers=1)  # the patched closed loop below runs in this process
    assert len(list(cache.glob("planner/table-*.npz"))) == 1
    # Another window, timing or planner parameter: another table.
    other_window = PL.Planner(chain, cfg, start_step=first.start_step - 1, workers=1)
    other_timing = PL.Planner(chain, TaskOptions(planner=PlannerParams(timing="closed-loop")).planner_cfg(), workers=1)
    guard = dataclasses.replace(cfg, params=dataclasses.replace(cfg.params, guard_steps=3))
    paths = {table_path(p.chain, p.task, (p.start_step, p.end_step)) for p in (first, other_window, other_timing)}
    assert len(paths) == 3 and len(list(cache.glob("planner/table-*.npz"))) == 3
    assert table_path(chain, guard, (first.start_step, first.end_step)) not in paths
    monkeypatch.setattr(PL, "ClosedLoop", lambda *a, **k: pytest.fail("closed loop run again despite the cache"))
    again = PL.Planner(chain, cfg, workers=1)
    assert again.result == first.result
    assert again.timing is not None and again.timing.predictions > len(chain)
    # Another chain (the same grid, other MIDI onsets) or other code: computed again.
    moved = ContactChain(chain.steps, chain.drums, chain.velocities, num_steps=chain.num_steps,
                         onset_times=chain.onset_times + 0.004)  # fmt: skip
    with pytest.raises(BaseException, match="closed loop run again"):
        PL.Planner(moved, cfg, workers=1)
    monkeypatch.setattr(PL, "source_digest", lambda: "other code")
    with pytest.raises(BaseException, match="closed loop run again"):
        PL.Planner(chain, cfg, workers=1)


def test_every_planner_parameter_keys_the_table_cache():
    """Each PlannerParams field (a new one too: this walks the dataclass) changes the table's cache key."""
    from robot_drummer.planner.cache import table_path
    from robot_drummer.planner.params import AssignCosts

    chain = load_song("builtin:rock-beat").chain
    cfg = TaskOptions(planner=PlannerParams()).planner_cfg()
    window = (0, chain.num_steps)
    base = table_path(chain, cfg, window, "code")
    for f in dataclasses.fields(PlannerParams):
        value = getattr(cfg.params, f.name)
        if f.name == "assignments":
            other = (*value, AssignCosts(side=0.5))
        elif f.name == "timing":
            other = "closed-loop" if value != "closed-loop" else "best"
        elif isinstance(value, bool):
            other = not value
        elif isinstance(value, tuple):
            other = tuple(v * 0.5 for v in value)
        else:
            other = value + 1
        changed = dataclasses.replace(cfg, params=dataclasses.replace(cfg.params, **{f.name: other}))
        assert table_path(chain, changed, window, "code") != base, f.name


def test_source_digest_covers_every_module_the_planner_imports():
    """A cached table is keyed by the source it came from: every robot_drummer module that planner/ and
    sim/ import (transitively) is in the digest, so moving planner code to another module keeps it keyed."""
    import ast
    import importlib

    from robot_drummer.planner.cache import digest_files

    files = set(digest_files())
    outside = []
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("robot_drummer."):
                source = Path(importlib.import_module(node.module).__file__).resolve()
                outside += [] if source in files else [f"{f.name} imports {node.module}"]
    assert not outside


@pytest.mark.slow
def test_plan_song_is_pure(planner_caches):
    """The same inputs give an equal PlanResult, with or without the cache, in one process or two."""
    from robot_drummer.planner.plan import PlanResult, plan_song

    chain = _chain([["snare"], ["hihat"], ["tom1", "hihat"], ["snare"]], [10, 22, 30, 36])
    cfg = TaskOptions(planner=PlannerParams(timing="best")).planner_cfg()
    planner_caches.fresh("a")
    one = plan_song(chain, cfg, workers=1)
    planner_caches.fresh("b")
    two = plan_song(chain, cfg, workers=2, progress=True)
    cached = plan_song(chain, cfg, workers=2)
    assert isinstance(one, PlanResult) and one == two == cached
    assert one.timing is not None and one.simulated_f1 and one.mode in ("open-loop", "closed-loop")
    # Equality looks at the values: another table is another result.
    other = dataclasses.replace(one, commands=one.commands + 1e-9)
    assert other != one
    with pytest.raises(dataclasses.FrozenInstanceError):
        one.mode = "closed-loop"  # ty: ignore[invalid-assignment]


def test_planner_params_round_trip_and_defaults():
    from robot_drummer.planner.params import AssignCosts

    p = PlannerParams()
    assert PlannerParams.from_dict(json.loads(json.dumps(p.to_dict()))) == p
    q = dataclasses.replace(p, assignments=(AssignCosts(skip=float("inf")),), waist_damping=(0.0,))
    assert PlannerParams.from_dict(json.loads(json.dumps(q.to_dict()))) == q
    assert p.digest() != q.digest()
    with pytest.raises(ValueError, match="unknown PlannerParams settings: bogus"):
        PlannerParams.from_dict({"bogus": 1})
    # A bad value is the user's mistake, naming its field (the CLI maps it to the flag).
    with pytest.raises(UsageError, match="must be one of best, open-loop, closed-loop") as bad:
        PlannerParams(timing="sometimes")  # ty: ignore[invalid-argument-type]
    assert bad.value.setting == "timing"
    with pytest.raises(UsageError) as bad:
        PlannerParams(press=99)
    assert bad.value.setting == "press"
    assert [p.lift_for_gap(g) for g in (1, 7, 8, 30)] == [1, 1, 2, 2]
    assert p.waist_turns[:3] == (0.0, -0.1, 0.1) and max(p.waist_turns) == pytest.approx(1.2)


def test_a_bad_worker_count_is_a_usage_error(monkeypatch):
    """One user-error base class: a bad worker count exits 2 through the CLI's one handler."""
    from robot_drummer.planner.variants import WORKERS_ENV, planner_workers

    with pytest.raises(UsageError) as bad:
        planner_workers(0)
    assert bad.value.setting == "workers" and bad.value.problem == "must be a positive integer, got 0"
    monkeypatch.setenv(WORKERS_ENV, "two")
    with pytest.raises(UsageError, match=f"{WORKERS_ENV} must be a positive integer, got 'two'"):
        planner_workers()
    monkeypatch.setenv(WORKERS_ENV, "3")
    assert planner_workers(2) == 2


def test_planner_params_import_no_simulator():
    """The CLI reads PlannerParams to build its flags: importing it loads neither numpy's simulators nor torch."""
    import subprocess
    import sys

    code = (
        "import sys, robot_drummer.planner.params\nprint([m for m in ('mujoco', 'mjlab', 'torch') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_no_planner_function_is_longer_than_80_lines():
    import ast
    from pathlib import Path

    import robot_drummer.planner

    too_long = []
    for f in sorted(Path(robot_drummer.planner.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > 80:
                    too_long.append(f"{f.name}:{node.name} ({n} lines)")
    assert not too_long, too_long


@pytest.mark.slow
def test_strikes_keep_a_substep_from_the_edges_of_their_step():
    """``edge_margin``: a depth landing inside its step is preferred to one at the step's edge substeps.

    On a grid chain every MIDI onset is at a step's start, so the nearest-onset choice alone lands
    strikes in the step's first substep, where a millisecond of perturbation moves them a step early.
    """
    from robot_drummer.planner.timing import near_edge

    assert [near_edge(10 + k / 4, 4, 1) for k in range(4)] == [True, False, False, True]
    assert not any(near_edge(10 + k / 4, 4, 0) for k in range(4))
    rows = [["hihat", "snare"] if i % 2 else ["hihat"] for i in range(12)]
    chain = _chain(rows, [20 + 12 * i for i in range(12)])
    edges = {}
    for margin in (0, 1):
        task = TaskOptions(planner=PlannerParams(timing="closed-loop", edge_margin=margin, waist_damping=(0.0,)))
        ro = rollout(chain, task, "planner", num_rollouts=1, backend="native")
        played = ro.substep[0][ro.hits[0]]
        edges[margin] = float(np.isin(played, (0, 3)).mean())
        at_least(f"planner/edge-margin-{margin}/f1", score_rollouts(ro)["f1"]["mean"])
    at_least("planner/edge-margin/edge-share-drop", edges[0] - edges[1])


def test_with_the_rushed_cost_a_loud_note_goes_to_the_stick_that_has_time_to_lift():
    """Two loud snare notes 6 steps apart: a re-strike in time (no hurry) but short of the top lift's 8 steps.
    Velocity-blind, the stick already on the snare plays both (no travel); with the rushed cost, the other."""
    from robot_drummer.planner.params import AssignCosts

    chain = ContactChain([10, 16], np.array([[True] + [False] * 5] * 2), velocities=[[110] + [0] * 5] * 2)
    loud = (float(PARAMS.loud_velocity), PARAMS.lift_gap_steps)
    assert PARAMS.lift_gap_steps > 6 >= AssignCosts().min_restrike_steps

    def sticks(costs: AssignCosts, velocity: int = 110) -> list[int]:
        c = ContactChain(chain.steps, chain.drums, velocities=np.where(chain.drums, velocity, 0))
        return [s.stick for s in assign_sticks(c, DRUM_POS, REST, costs, loud=loud).strikes]

    blind = sticks(AssignCosts())
    assert blind[0] == blind[1]
    aware = sticks(AssignCosts(rushed=1.0))
    assert aware[0] != aware[1]
    assert sticks(AssignCosts(rushed=1.0), velocity=40) == blind  # a soft note needs no lift: as before
