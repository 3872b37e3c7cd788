"""Where a user waits for the planner's set-up (a residual run's plan: minutes on a long song with a cold
cache), a progress bar shows: evaluate/play (either backend), export and the viewer pass ``progress`` on
to ``plan_for_env``; --no-progress turns it off and the full-song validation inside training keeps it off."""

from __future__ import annotations

import pytest
import torch

from robot_drummer.atomic import write_json
from robot_drummer.cli import main
from robot_drummer.music.song import load_song
from robot_drummer.options.task import TaskOptions
from robot_drummer.runs import new_run_config, save_chains

RESIDUAL = TaskOptions(guidance="residual")


class PlannedError(Exception):
    """Raised by the stand-in plan_for_env once it has recorded its call (nothing is simulated)."""


@pytest.fixture
def planned(monkeypatch):
    """The ``progress`` each plan_for_env call was given, in the modules that call it."""
    calls: list[bool] = []

    def plan_for_env(chain, opts, play=False, progress=False):
        calls.append(progress)
        raise PlannedError

    import robot_drummer.evaluate.rollout as rollout_module
    import robot_drummer.mdp.episode as episode
    import robot_drummer.native.env as native_env

    for module in (rollout_module, native_env, episode):  # episode: the home the others import it from
        monkeypatch.setattr(module, "plan_for_env", plan_for_env)
    return calls


@pytest.mark.parametrize("backend", ["native", "mjlab"])
def test_rollout_passes_progress_to_the_plan_once(planned, backend):
    from robot_drummer.evaluate.rollout import rollout

    chain = load_song("builtin:rock-beat").chain
    for progress in (True, False):
        with pytest.raises(PlannedError):
            rollout(chain, RESIDUAL, "zero", 1, backend=backend, progress=progress)
    assert planned == [True, False]


def test_the_viewer_shows_the_plans_progress(planned):
    from robot_drummer.viewer import Playback

    with pytest.raises(PlannedError):
        Playback(load_song("builtin:rock-beat").chain, RESIDUAL, "zero")
    assert planned == [True]


def test_export_shows_the_plans_progress_unless_no_progress(planned, tmp_path):
    run = tmp_path / "residual"
    run.mkdir()
    save_chains(run, [load_song("builtin:rock-beat").chain])
    write_json(run / "run.json", new_run_config("builtin:rock-beat", RESIDUAL).to_json())
    torch.save({"actor_state_dict": {}, "iter": 0}, run / "model_0.pt")
    for argv in (["export", str(run)], ["export", str(run), "--no-progress"]):
        with pytest.raises(PlannedError):
            main(argv)
    assert planned == [True, False]
    assert not (run / "policy.onnx").exists()
