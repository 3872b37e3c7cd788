"""RunConfig: the guidance is one task setting, old run.json files upgrade to it, errors name settings."""

from __future__ import annotations

import dataclasses
import json

import pytest

from robot_drummer.atomic import write_json
from robot_drummer.errors import UsageError
from robot_drummer.music.song import load_song
from robot_drummer.options.ppo import WARM_START_STD, PPOOptions
from robot_drummer.options.task import GUIDE_EDGE_MARGIN, GUIDE_PLANNER_TIMING, TaskOptions
from robot_drummer.planner.params import AssignCosts, PlannerParams
from robot_drummer.runs import (
    CHAIN_FILE,
    FORMAT_VERSION,
    RUN_FILE,
    RunConfig,
    load_run,
    new_run_config,
    upgrade_run_json,
)


def test_a_warm_start_run_of_format_4_upgrades_to_the_guidance():
    old = {"format_version": 4, "song": "builtin:rock-beat", "songs": ["builtin:rock-beat"], "warm_start": True,
           "task": {"guidance": "none"}, "ppo": {"hidden_dims": [8]}}  # fmt: skip
    new = upgrade_run_json(old)
    assert new["task"]["guidance"] == "warm-start" and "warm_start" not in new
    assert new["format_version"] == FORMAT_VERSION and old["warm_start"] is True  # the input is not changed
    plain = upgrade_run_json({**old, "warm_start": False})
    assert plain["task"]["guidance"] == "none" and "warm_start" not in plain
    assert RunConfig.from_json(new).task.guidance == "warm-start"


def test_the_guidance_decides_the_ppo_settings_nobody_set():
    warm = new_run_config("builtin:rock-beat", changes={"task.guidance": "warm-start"})
    assert warm.ppo.init_std == WARM_START_STD and not warm.ppo.zero_init_mean
    chosen = new_run_config("builtin:rock-beat", changes={"task.guidance": "warm-start", "ppo.init_std": 0.5})
    assert chosen.ppo.init_std == 0.5
    residual = new_run_config("builtin:rock-beat", changes={"task.guidance": "residual"})
    assert residual.ppo.zero_init_mean and residual.ppo.init_std == PPOOptions().init_std


def test_preset_then_the_users_settings():
    fast = new_run_config("builtin:rock-beat", preset="fast")
    assert (fast.task.tolerance_steps, fast.task.rewards.restrike) == (1, -0.5)
    mine = new_run_config("builtin:rock-beat", preset="fast", changes={"task.tolerance_steps": 0})
    assert (mine.task.tolerance_steps, mine.task.rewards.restrike) == (0, -0.5)


@pytest.mark.parametrize(
    ("changes", "setting", "problem"),
    [
        ({"task.num_envs": 0}, "task.num_envs", "must be positive"),
        ({"task.lookahead_s": -0.1}, "task.lookahead_s", "must be >= 0"),
        ({"task.guidance": "planner"}, "task.guidance", "is not one of none, residual, warm-start"),
        ({"ppo.learning_rate": 0.0}, "ppo.learning_rate", "must be positive"),
        ({"eval_every": -1}, "eval_every", "must be >= 0"),
    ],
)
def test_an_impossible_setting_is_named_not_flagged(changes, setting, problem):
    with pytest.raises(UsageError) as err:
        new_run_config("builtin:rock-beat", changes=changes)
    assert err.value.setting == setting and problem in err.value.problem
    assert "--" not in str(err.value)  # the library names the field; the CLI spells the flag
    with pytest.raises(UsageError, match="preset"):
        new_run_config("builtin:rock-beat", preset="slow")


def test_run_json_holds_every_planner_setting():
    cfg = new_run_config("builtin:rock-beat", changes={"task.planner.timing": "closed-loop"})
    saved = json.loads(json.dumps(cfg.to_json()))["task"]["planner"]
    want = PlannerParams(timing="closed-loop", edge_margin=GUIDE_EDGE_MARGIN).to_dict()
    assert saved == json.loads(json.dumps(want)) and set(saved) == {f.name for f in dataclasses.fields(PlannerParams)}
    # Without the flags, the guide's own timing and edge margin (not PlannerParams' standalone defaults).
    guide = PlannerParams(timing=GUIDE_PLANNER_TIMING, edge_margin=GUIDE_EDGE_MARGIN)
    assert new_run_config("builtin:rock-beat").task.planner == guide
    assert GUIDE_PLANNER_TIMING != PlannerParams().timing and GUIDE_EDGE_MARGIN != PlannerParams().edge_margin
    edge = new_run_config("builtin:rock-beat", changes={"task.planner.edge_margin": 0})
    assert edge.task.planner == dataclasses.replace(guide, edge_margin=0)


def test_a_format_5_run_keeps_its_planner_timing():
    old = {"format_version": 5, "song": "builtin:rock-beat", "songs": ["builtin:rock-beat"],
           "task": {"guidance": "residual", "planner_timing": "best"}, "ppo": {"hidden_dims": [8]}}  # fmt: skip
    new = upgrade_run_json(old)
    assert new["format_version"] == FORMAT_VERSION == 13
    assert new["task"]["planner"] == {"timing": "best", "edge_margin": 0, "dynamics": False}
    assert "planner_timing" not in new["task"]
    assert old["task"]["planner_timing"] == "best"  # the input is not changed
    # The rest: the defaults then (no edge margin before format 8).
    assert RunConfig.from_json(new).task.planner == PlannerParams(timing="best", edge_margin=0, dynamics=False)
    older = upgrade_run_json({**old, "format_version": 2, "task": {"guidance": "residual"}})
    assert older["task"]["planner"] == {"timing": "open-loop", "edge_margin": 0, "dynamics": False}  # format 2


def test_a_format_11_latency_switch_becomes_the_largest_latency_it_drew():
    base = {
        "format_version": 11,
        "song": "builtin:rock-beat",
        "songs": ["builtin:rock-beat"],
        "ppo": {"hidden_dims": [8]},
    }
    for task, want in (
        ({"randomize": 1.0, "randomize_latency": True}, 1),
        ({"randomize": 2.0, "randomize_latency": True}, 2),
        ({"randomize": 0.3, "randomize_latency": True}, 0),  # round(0.3): it never drew a latency
        ({"randomize": 1.0, "randomize_latency": False}, 0),
        ({}, 0),
    ):
        new = upgrade_run_json({**base, "task": task})
        assert new["task"]["randomize_latency"] == want, task
        assert RunConfig.from_json(new).task.history_steps == 0
        assert RunConfig.from_json(new).task.plan_lead == 0  # format 13


def test_a_format_12_residual_run_with_a_history_is_refused():
    base = {
        "format_version": 12,
        "song": "builtin:rock-beat",
        "songs": ["builtin:rock-beat"],
        "ppo": {"hidden_dims": [8]},
    }
    assert upgrade_run_json({**base, "task": {"guidance": "residual"}})["format_version"] == 13
    assert upgrade_run_json({**base, "task": {"history_steps": 2}})["format_version"] == 13
    with pytest.raises(ValueError, match="train it again"):
        upgrade_run_json({**base, "task": {"guidance": "residual", "history_steps": 2}})


def test_a_run_before_format_8_keeps_a_planner_without_edge_margin():
    old = {"format_version": 7, "song": "builtin:rock-beat", "songs": ["builtin:rock-beat"], "backend": "native",
           "task": {"planner": {"timing": "best", "edge_margin": 1}}, "ppo": {"hidden_dims": [8]}}  # fmt: skip
    assert RunConfig.from_json(upgrade_run_json(old)).task.planner.edge_margin == 1  # set: kept
    del old["task"]["planner"]["edge_margin"]
    assert RunConfig.from_json(upgrade_run_json(old)).task.planner.edge_margin == 0
    assert new_run_config("builtin:rock-beat").task.planner.edge_margin == GUIDE_EDGE_MARGIN  # a new run: the guide's


def test_a_run_before_format_7_trained_on_mjlab_and_a_new_one_records_its_backend():
    old = {"format_version": 6, "song": "builtin:rock-beat", "songs": ["builtin:rock-beat"],
           "task": {}, "ppo": {"hidden_dims": [8]}}  # fmt: skip
    assert RunConfig.from_json(upgrade_run_json(old)).backend == "mjlab"
    assert new_run_config("builtin:rock-beat").backend == "native"  # the CPU default
    assert new_run_config("builtin:rock-beat", device="cuda").backend == "mjlab"  # the GPU engine
    assert new_run_config("builtin:rock-beat", changes={"backend": "mjlab"}).backend == "mjlab"
    assert new_run_config("builtin:rock-beat", changes={"backend": "mjlab"}).to_json()["backend"] == "mjlab"
    with pytest.raises(UsageError, match="native backend runs on the CPU, not cuda"):
        new_run_config("builtin:rock-beat", device="cuda", changes={"backend": "native"})


def test_a_planner_setting_survives_save_and_load(tmp_path):
    planner = PlannerParams(
        timing="closed-loop", repair=False, waist_damping=(0.0,), assignments=(AssignCosts(skip=float("inf")),)
    )
    cfg = new_run_config("builtin:rock-beat", task=TaskOptions(planner=planner))
    write_json(tmp_path / RUN_FILE, cfg.to_json())
    load_song("builtin:rock-beat").chain.save(tmp_path / CHAIN_FILE)
    loaded, _ = load_run(tmp_path)
    assert loaded.task.planner == planner and loaded.task.planner_cfg().params == planner
    assert loaded == cfg


def test_a_run_before_format_9_has_no_command():
    old = {"format_version": 8, "song": "builtin:rock-beat", "songs": ["builtin:rock-beat"], "backend": "native",
           "task": {}, "ppo": {"hidden_dims": [8]}}  # fmt: skip
    assert RunConfig.from_json(upgrade_run_json(old)).command == ""
    cfg = new_run_config("builtin:rock-beat", command="robot-drummer train --song builtin:rock-beat")
    assert RunConfig.from_json(cfg.to_json()).command == cfg.command


def test_a_run_before_format_10_keeps_a_velocity_blind_planner():
    old = {"format_version": 9, "song": "builtin:rock-beat", "songs": ["builtin:rock-beat"], "backend": "native",
           "command": "", "task": {"planner": {"timing": "best"}}, "ppo": {"hidden_dims": [8]}}  # fmt: skip
    assert RunConfig.from_json(upgrade_run_json(old)).task.planner.dynamics is False
    old["task"]["planner"]["dynamics"] = True
    assert RunConfig.from_json(upgrade_run_json(old)).task.planner.dynamics is True  # set: kept
    assert new_run_config("builtin:rock-beat").task.planner.dynamics is True  # a new run: the dynamics planner
