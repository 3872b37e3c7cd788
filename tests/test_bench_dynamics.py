"""The dynamics benches run end to end (their own file: pytest-xdist spreads whole files over the workers)."""

import json

import pytest

from robot_drummer.evaluate.report import score_rollouts
from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.song import load_song
from tests.helpers import bench_main


@pytest.mark.slow
def test_gmd_benchmark_scores_the_velocity_blind_planner_and_the_dynamics(tmp_path, monkeypatch):
    from robot_drummer.options.evaluate import baseline_task

    out = tmp_path / "out"
    argv = ["--songs", "builtin:ghost-notes", "--policies", "planner", "planner-blind", "--out", str(out)]
    assert bench_main("gmd", argv, monkeypatch) == 0
    rows = {r["policy"]: r for r in json.loads((out / "gmd.json").read_text())["rows"]}
    chain = load_song("builtin:ghost-notes").chain
    for name, dynamics in (("planner", True), ("planner-blind", False)):
        ro = rollout(chain, baseline_task(dynamics=dynamics), "planner", 1, backend="native")
        s = score_rollouts(ro)
        for k in ("f1", "velocity_mae", "velocity_pearson", "velocity_onset_f1"):
            assert rows[name][k] == round(s[k]["mean"], 4), (name, k)
        assert ro.planner is not None and rows[name]["rushed"] == ro.planner["rushed"]
    # The ghost-note groove is what dynamics are for: the velocity-aware planner follows its accents.
    assert rows["planner"]["velocity_pearson"] > rows["planner-blind"]["velocity_pearson"] + 0.3
    assert bench_main("gmd", ["--songs", "builtin:rock-beat", "--planner-set", "nope=1"], monkeypatch) == 2


@pytest.mark.slow
def test_velocity_calibration_sweeps_strokes_and_measures_the_planners_range(tmp_path, monkeypatch, capsys):
    out = tmp_path / "cal"
    assert bench_main("velocity_calibration", ["--songs", "builtin:rock-beat", "--out", str(out)], monkeypatch) == 0
    data = json.loads((out / "velocity_calibration.json").read_text())
    assert len(data["rows"]) == 2 * 6 * 3 * 5  # sticks × drums × lifts × depths
    hit = [r for r in data["rows"] if r["force_n"] is not None]
    assert len(hit) > 100 and min(r["force_n"] for r in hit) > 5.0  # every hit is above the threshold
    ranges = {r["drum"]: r for r in data["meta"]["playing_range"]}
    for drum in ("snare", "hihat"):  # the rock beat's drums: softest strokes below the loudest
        assert ranges[drum]["soft_n"] < ranges[drum]["loud_n"]
    assert "CALIBRATED = VelocityCurve(soft_n=" in capsys.readouterr().out
    assert (out / "velocity_calibration.png").stat().st_size > 0
