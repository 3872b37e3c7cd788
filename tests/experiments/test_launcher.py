"""The job launcher's training step (prepare_run_dir, train_run), which bench scripts call too."""

from __future__ import annotations

from robot_drummer.experiments.jobs import prepare_run_dir
from robot_drummer.runs import RUN_FILE


def test_prepare_run_dir_keeps_a_checkpointed_run_and_empties_one_without(tmp_path):
    fresh = tmp_path / "new" / "run"
    assert prepare_run_dir(fresh) == 0 and fresh.is_dir()
    killed = tmp_path / "killed"
    killed.mkdir()
    (killed / RUN_FILE).write_text("{}")
    (killed / "progress.csv").write_text("iteration\n")
    assert prepare_run_dir(killed) == 0 and killed.is_dir() and not any(killed.iterdir())
    trained = tmp_path / "trained"
    trained.mkdir()
    (trained / RUN_FILE).write_text("{}")
    (trained / "model_4.pt").write_bytes(b"")
    assert prepare_run_dir(trained) == 5 and (trained / "model_4.pt").is_file()
