"""Training survives faults: SIGKILL then --resume gives consistent logs; a NaN/Inf stops it cleanly."""

from __future__ import annotations

import csv
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from robot_drummer.cli import main
from robot_drummer.runs import latest_checkpoint
from tests.helpers import sigkill_when

CLI = str(Path(sys.executable).with_name("robot-drummer"))
TINY = ["--song", "builtin:rock-beat", "--num-envs", "4", "--save-interval", "1", "--no-progress"]


def _rows(run: Path) -> list[dict]:
    with open(run / "progress.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _tensorboard_steps(run: Path, tag: str) -> list[int]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run))
    acc.Reload()
    return [e.step for e in acc.Scalars(tag)]


@pytest.mark.slow
def test_sigkill_mid_run_then_resume_gives_one_row_per_iteration(tmp_path):
    run = tmp_path / "run"
    log = open(tmp_path / "train.log", "w")
    # Half-second segments: episodes end within the first iterations, so mean rewards are logged before the kill.
    argv = [CLI, "train", *TINY, "--segment-seconds", "0.5", "--iterations", "200", "--run-dir", str(run)]
    proc = subprocess.Popen(argv, stdout=log, stderr=log)
    sigkill_when(proc, run / "model_2.pt", log, tmp_path / "train.log", 240, "training did not reach iteration 2", 0.2)
    assert proc.returncode == -signal.SIGKILL
    # Make the checkpoint older than the log (as when a run dies between two saves): rows after it must go.
    newest = latest_checkpoint(run)
    newest.unlink()
    ckpt = latest_checkpoint(run)
    k = int(ckpt.stem.split("_")[1])
    before = _rows(run)
    assert int(before[-1]["iteration"]) > k, before

    assert main(["train", "--resume", str(run), "--iterations", "2", "--no-progress"]) == 0
    rows = _rows(run)
    assert [int(r["iteration"]) for r in rows] == list(range(k + 3))  # one row per iteration, no gap, no duplicate
    assert rows[: k + 1] == before[: k + 1]  # the checkpoint's row and those before it are kept as they were
    wall = [float(r["wall_s"]) for r in rows]
    assert wall == sorted(wall) and wall[k + 1] > wall[k]  # the clock goes on from the checkpoint's row
    assert [int(r["env_steps"]) for r in rows] == [(i + 1) * 24 * 4 for i in range(k + 3)]
    assert [r["mean_reward"] for r in rows[k + 1 :]] == ["", ""]  # the episode buffer has not refilled yet
    assert latest_checkpoint(run).name == f"model_{k + 2}.pt"
    assert not list(run.glob(".*.tmp"))
    assert _tensorboard_steps(run, "Drumming/train_f1") == list(range(k + 3))
    assert len(list(run.glob("*tfevents*"))) == 2  # the merged history and the resumed writer's file
    # The killed run logged mean rewards up to the checkpoint: TensorBoard keeps exactly those, drops what the
    # killed run logged after the checkpoint, and the resumed run adds none while its episode buffer refills.
    rewarded = [int(r["iteration"]) for r in before[: k + 1] if r["mean_reward"] != ""]
    assert rewarded and all(r["mean_reward"] != "" for r in before[k + 1 :]), before  # something kept, something purged
    assert _tensorboard_steps(run, "Train/mean_reward") == rewarded


def _check_stopped(run: Path, capsys, rc: int, fragments: list[str], good: str) -> None:
    err = capsys.readouterr().err.strip()
    assert rc == 1, err
    assert len(err.splitlines()) == 1, err
    for f in fragments + [f"last good checkpoint: {run / good}"]:
        assert f in err, (f, err)
    assert latest_checkpoint(run).name == good  # the last good checkpoint is kept, nothing saved after it
    state = torch.load(run / good, map_location="cpu", weights_only=False)
    assert all(torch.isfinite(v).all() for v in state["actor_state_dict"].values() if v.is_floating_point())
    assert not list(run.glob("*.tmp"))


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["native", "mjlab"])
def test_non_finite_observation_stops_training_naming_iteration_and_term(tmp_path, capsys, monkeypatch, backend):
    # The env takes 24 steps per iteration: NaN tip positions from the first step of iteration 2 on.
    # The observation reads the tips through the backend's view of the env (the term table's StepView).
    if backend == "mjlab":
        from robot_drummer.tasks.drumming.mdp.view import MjlabView as View

        def poisoned(view) -> bool:
            return view.env.common_step_counter > 2 * 24  # counted before observing
    else:
        from robot_drummer.native.view import NativeView as View

        def poisoned(view) -> bool:
            training = view.sim.reward_sensors  # the training env's, not the validation's play env
            return training and not view.stale and view.sim.steps_taken > 2 * 24

    real = View.tips.fget

    def tips(view):
        return real(view) * float("nan") if poisoned(view) else real(view)

    monkeypatch.setattr(View, "tips", property(tips))
    run = tmp_path / "nan-obs"
    rc = main(["train", *TINY, "--iterations", "4", "--run-dir", str(run), "--backend", backend])
    _check_stopped(run, capsys, rc, ["iteration 2", "non-finite observation actor/stick_tips", "NaN"], "model_1.pt")
    assert [int(r["iteration"]) for r in _rows(run)] == [0, 1]


@pytest.mark.slow
def test_non_finite_parameters_are_never_saved(tmp_path, capsys, monkeypatch):
    from rsl_rl.algorithms import PPO

    update, calls = PPO.update, []

    def poisoned_update(self):
        losses = update(self)
        calls.append(1)
        if len(calls) == 2:  # the update of iteration 1 leaves an Inf weight
            with torch.no_grad():
                next(self.actor.parameters()).view(-1)[0] = float("inf")
        return losses

    monkeypatch.setattr(PPO, "update", poisoned_update)
    run = tmp_path / "inf-params"
    rc = main(["train", *TINY, "--iterations", "4", "--run-dir", str(run)])
    _check_stopped(run, capsys, rc, ["iteration 1", "non-finite parameters", "Inf"], "model_0.pt")


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_the_guard_sees_nan_and_inf(bad):
    from robot_drummer.tasks.drumming.rl.runner import non_finite

    x = torch.zeros(3, 4)
    assert non_finite(x) is None
    x[1, 2] = bad
    assert non_finite(x) == f"{'NaN' if bad != bad else 'Inf'} in 1 of 12 values"


def test_truncate_events_keeps_the_steps_up_to_the_checkpoint_whatever_the_file_names(tmp_path):
    """A resumed writer's file may sort before the killed run's (same second, lower pid): the merge still cuts."""
    from torch.utils.tensorboard import SummaryWriter

    from robot_drummer.train import truncate_events

    killed = SummaryWriter(log_dir=str(tmp_path), filename_suffix="")
    for step in range(4):
        killed.add_scalar("x", float(step), step)
    killed.close()
    (old,) = tmp_path.glob("*tfevents*")
    old.rename(tmp_path / "events.out.tfevents.9999999999.host.1.0")  # sorts after any writer opened now
    truncate_events(tmp_path, 1)
    resumed = SummaryWriter(log_dir=str(tmp_path))
    for step in (2, 3):
        resumed.add_scalar("x", 10.0 + step, step)
    resumed.close()
    truncate_events(tmp_path, 2)  # a second resume merges the history and the first resumed writer's file
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tmp_path))
    acc.Reload()
    assert [(e.step, e.value) for e in acc.Scalars("x")] == [(0, 0.0), (1, 1.0), (2, 12.0)]
    assert len(list(tmp_path.glob("*tfevents*"))) == 1
