"""The generalist: demonstrations are the planner's rollout, DAgger relabels with the planner, a run
trains and resumes, and the shipped checkpoint plays a song it never saw."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from robot_drummer.errors import UsageError
from robot_drummer.generalist.demos import play_window, record
from robot_drummer.generalist.learn import PROGRESS_FILE, STATE_FILE, Trainer, generalist_task
from robot_drummer.metrics import timestep_prf
from robot_drummer.music.gmd import GmdError, read_info, select
from robot_drummer.music.song import load_song
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.generalist import GeneralistOptions
from robot_drummer.planner.plan import Planner
from tests.floors import at_least
from tests.helpers import excerpt, fake_gmd


@pytest.fixture
def song(planner_caches):
    planner_caches.fresh()
    return excerpt(load_song("builtin:rock-beat").chain, 3.0)


def _planner_by_hand(chain, task):
    """The planner's rollout stepped here: each observation, the action played, the hits."""
    env = NativePlayEnv(chain, task, 1)
    plan = Planner(chain, task.planner_cfg(), *play_window(chain, task))
    assert (plan.start_step, plan.end_step) == (env.start_step, env.end_step)
    obs, seen, actions, hits = env.reset(), [], [], np.zeros((chain.num_steps, 6), dtype=bool)
    for _ in range(env.end_step - env.start_step + 1):
        step = int(env.song_step[0])
        a = torch.tensor(plan.action_at(env.song_step), dtype=torch.float32)
        seen.append(obs["actor"][0].numpy())
        actions.append(a[0].numpy())
        obs = env.step(a)
        if 0 <= step < chain.num_steps:
            hits[step] |= env.step_hits()[0][0].any(axis=0)
    env.close()
    return np.stack(seen), np.stack(actions), timestep_prf(chain.targets, hits).f1


@pytest.mark.slow
def test_the_demonstration_is_the_planners_rollout_step_by_step(song):
    task = generalist_task()
    demo = record(song, task, None, rollouts=1, noise_std=0.3, seed=0, teacher="table")  # rollout 0: no noise
    obs, actions, f1 = _planner_by_hand(song, task)
    np.testing.assert_array_equal(demo.labels, actions)
    np.testing.assert_allclose(demo.obs, obs, atol=1e-6)
    assert demo.f1[0] == pytest.approx(f1)
    at_least("generalist/demo-rock-beat-3s/planner-f1", f1)


@pytest.mark.slow
def test_dagger_relabels_the_states_the_network_visits_with_the_planners_action_there(song):
    task = generalist_task()
    zero = lambda o: torch.zeros(o.batch_size[0], 15)  # noqa: E731
    still = record(song, task, zero, rollouts=2, noise_std=0.2, seed=1, teacher="table")
    planner = record(song, task, None, rollouts=1, noise_std=0.0, seed=1, teacher="table")
    n = len(planner.labels)
    assert len(still.labels) == 2 * n
    # The same song step, the same label, whatever state the network put the robot in ...
    np.testing.assert_array_equal(still.labels[:n], planner.labels)
    np.testing.assert_array_equal(still.labels[n:], planner.labels)
    # ... and the states are the network's: it held the default pose (last_action = 0), hitting nothing.
    assert not np.allclose(still.obs[:n], planner.obs)
    assert still.f1[0] == 0.0
    # The corrective teacher labels the same visits from their states: not the table's action there.
    corrected = record(song, task, zero, rollouts=1, noise_std=0.0, seed=1, teacher="corrective")
    np.testing.assert_allclose(corrected.obs, still.obs[:n], atol=1e-6)
    assert np.abs(corrected.labels - planner.labels).max() > 0.1


@pytest.mark.slow
def test_the_corrective_teachers_demonstrations_keep_their_strikes_under_noise(song):
    task = generalist_task()
    table = record(song, task, None, rollouts=3, noise_std=0.05, seed=0, teacher="table")
    corrective = record(song, task, None, rollouts=3, noise_std=0.05, seed=0, teacher="corrective")
    assert corrective.f1[1:].mean() > table.f1[1:].mean() + 0.1  # DART's noisy rollouts, corrected as they go


def test_info_csv_is_read_and_filtered(tmp_path):
    files = read_info(fake_gmd(tmp_path / "gmd"))
    assert [(f.split, f.style, f.bpm, f.kind) for f in files] == [
        ("train", "rock", 120, "beat"),
        ("validation", "rock", 120, "beat"),
    ]
    assert [f.name for f in select(files, "train")] == ["0_rock_120_beat_4-4"]
    assert select(files, "train", max_seconds=5.0) == []
    with pytest.raises(GmdError, match="no Groove MIDI Dataset"):
        read_info(tmp_path / "missing")


@pytest.mark.slow
def test_a_generalist_run_trains_resumes_and_plays_like_any_run(tmp_path, planner_caches):
    from robot_drummer.runs import load_actor, load_run

    planner_caches.fresh()
    files = read_info(fake_gmd(tmp_path / "gmd"))
    opts = GeneralistOptions(rollouts=1, dagger_rounds=1, epochs=2, dagger_epochs=1, min_planner_f1=0.0)
    run = tmp_path / "run"
    log = Trainer(run, opts, select(files, "train"), select(files, "validation"), progress=False).run()
    assert [r["round"] for r in log] == [0, 1]
    assert log[1]["samples"] == 2 * log[0]["samples"]
    assert all(0.0 <= r["validation_f1"] <= 1.0 for r in log)
    assert (run / "model_0.pt").is_file() and (run / "model_1.pt").is_file()
    with open(run / PROGRESS_FILE) as fh:
        assert len(list(csv.DictReader(fh))) == 2
    cfg, _ = load_run(run)
    assert cfg.task.guidance == "none" and cfg.ppo.hidden_dims == (512, 256, 128)
    actor, ckpt = load_actor(run, log_obs_dim(run))
    assert ckpt.name == "model_1.pt"

    # Killed after round 0: the resumed run records round 1 again and ends as the first did.
    state = json.loads((run / STATE_FILE).read_text())
    state["rounds"] = state["rounds"][:1]
    (run / STATE_FILE).write_text(json.dumps(state))
    (run / "model_1.pt").unlink()
    again = Trainer(run, opts, select(files, "train"), select(files, "validation"), progress=False)
    again.resume()
    log2 = again.run()
    assert [r["round"] for r in log2] == [0, 1] and log2[1]["samples"] == log[1]["samples"]


def log_obs_dim(run: Path) -> int:
    with np.load(run / "demos" / "round_0" / "0000.npz") as z:
        return int(z["obs"].shape[1])


@pytest.mark.slow
def test_the_shipped_generalist_plays_a_song_it_never_saw_without_a_planner(tmp_path, planner_caches, capsys):
    from robot_drummer.cli import main
    from robot_drummer.generalist import shipped_run
    from robot_drummer.runs import load_run

    cache = planner_caches.fresh()
    cfg, _ = load_run(shipped_run())
    assert cfg.command.startswith("robot-drummer generalist --gmd")  # what trained it
    out = tmp_path / "eval.json"
    argv = ["evaluate", "--policy", "generalist", "--song", "builtin:rock-beat", "--rollouts", "1", "--json", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    assert "not a song" not in capsys.readouterr().err  # no warning: it plays any song
    rep = json.loads(out.read_text())
    assert list(rep["runs"]) == ["policy:generalist"]
    at_least("generalist/shipped/rock-beat/f1", rep["f1"]["mean"])
    assert sorted(p.name for p in (cache / "planner").iterdir()) == [planner_caches.poses_file.name]  # no set-up
    play = tmp_path / "play"
    argv = ["play", "--policy", "generalist", "--song", "builtin:rock-beat", "--midi", "--out", str(play)]
    assert main([*argv, "--no-progress"]) == 0
    hits = json.loads((play / "hits.json").read_text())
    assert hits["song"] == "builtin:rock-beat" and (play / "performance.mid").is_file()
    assert sum(h["result"] == "correct" for h in hits["hits"]) > 0


def test_the_shipped_generalist_exports_to_onnx_like_any_run(tmp_path, capsys):
    import onnxruntime as ort

    from robot_drummer.cli import main
    from robot_drummer.export import INPUT_NAME, OUTPUT_NAME
    from robot_drummer.generalist import shipped_run
    from robot_drummer.runs import load_actor

    out = tmp_path / "g.onnx"
    assert main(["export", "--policy", "generalist", "--onnx", str(out)]) == 0, capsys.readouterr().err
    meta = json.loads(out.with_suffix(".json").read_text())
    obs = torch.randn(4, meta["observation"]["size"])
    actor, _ = load_actor(shipped_run(), obs.shape[1])
    from tensordict import TensorDict

    with torch.no_grad():
        expected = actor(TensorDict({"actor": obs}, batch_size=[4])).numpy()
    got = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"]).run(
        [OUTPUT_NAME], {INPUT_NAME: obs.numpy()}
    )
    assert np.abs(got[0] - expected).max() <= 1e-5


@pytest.mark.slow
def test_the_corrective_teacher_labels_in_the_world_the_player_is_in(song):
    from robot_drummer.options.perturb import Perturbation

    weak = Perturbation(actuator_strength=0.85)  # motors 15 % weaker: the table's strikes come late
    task = generalist_task()
    table = record(song, task, None, rollouts=1, noise_std=0.0, seed=0, teacher="table", world=weak)
    corrective = record(song, task, None, rollouts=1, noise_std=0.0, seed=0, teacher="corrective", world=weak)
    assert table.f1[0] < 0.6 < 0.9 < corrective.f1[0]


def test_dagger_rounds_play_in_seeded_randomized_worlds_round_0_in_the_nominal_one(tmp_path):
    files = read_info(fake_gmd(tmp_path / "gmd"))
    trainer = Trainer(tmp_path / "run", GeneralistOptions(randomize=1.0), select(files, "train"), [], progress=False)
    assert trainer.world(0, 0) is None
    w = trainer.world(1, 0)
    assert w is not None and not w.is_nominal() and w.action_latency == 0
    assert trainer.world(1, 0) == w != trainer.world(2, 0)  # drawn again alike on resume, anew each round
    nominal = Trainer(tmp_path / "run2", GeneralistOptions(), select(files, "train"), [], progress=False)
    assert nominal.world(1, 0) is None
    with pytest.raises(UsageError, match="corrective"):
        GeneralistOptions(randomize=1.0, teacher="table").validate()


def test_tempo_stretched_copies_are_songs_of_their_own(tmp_path):
    files = read_info(fake_gmd(tmp_path / "gmd"))
    trainer = Trainer(
        tmp_path / "run", GeneralistOptions(tempo_stretch=0.1), select(files, "train"), [], progress=False
    )
    path = str(select(files, "train")[0].path)
    assert [s.source for s in trainer.train] == [path, f"{path}@0.9x", f"{path}@1.1x"]
    as_written, slow, fast = (s.chain for s in trainer.train)
    # The same strikes, at 1/0.9 and 1/1.1 of the time: the same drums, the steps stretched.
    np.testing.assert_array_equal(slow.drums, as_written.drums)
    np.testing.assert_array_equal(fast.drums, as_written.drums)
    np.testing.assert_allclose(slow.onset_times * 0.9, as_written.onset_times, atol=1e-9)
    np.testing.assert_allclose(fast.onset_times * 1.1, as_written.onset_times, atol=1e-9)
    assert trainer.state()["files"] == [path]
