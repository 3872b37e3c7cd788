"""One hit-record builder (HitRows.row): the live viewer's hits are the rows ``play`` writes to hits.json."""

from __future__ import annotations

import json
from dataclasses import asdict

import numpy as np
import pytest

from robot_drummer.evaluate.rollout import HitRows, rollout
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.song import load_song
from robot_drummer.options.task import TaskOptions


def test_rows_of_a_hit_a_wrong_hit_and_a_miss():
    chain = ContactChain(
        np.array([2]), np.eye(6, dtype=bool)[[0]], np.array([[90, 0, 0, 0, 0, 0]]), fps=50.0, num_steps=4
    )
    rows = HitRows.of(chain)
    hit = rows.row(2, 0, "right", 30.0, 0.5)
    assert hit["result"] == "correct" and hit["target_velocity"] == 90 and hit["time_s"] == 0.05
    assert hit["stick"] == "right" and 1 <= hit["velocity"] <= 127 and "articulation" not in hit
    assert rows.row(-1, 0, "left", 30.0)["result"] == "wrong"  # before the song: no target there
    assert rows.row(1, 0, "left")["target_velocity"] is None
    (miss,) = rows.missed(set())
    assert miss == {
        "time_s": 0.04,
        "step": 2,
        "drum": chain.drum_names[0],
        "stick": None,
        "force_n": 0.0,
        "velocity": None,
        "target_velocity": 90,
        "result": "missed",
    }
    assert rows.missed({(2, 0)}) == []


@pytest.mark.slow
def test_the_viewer_records_the_hits_the_rollout_logs():
    from robot_drummer.viewer import Playback

    song = load_song("builtin:rock-beat", kit="full")
    task = TaskOptions(drum_kit="full")
    logged = rollout(song.chain, task, "planner", 1, backend="native", feet=song.feet).hit_log(0)
    playback = Playback(song.chain, task, "planner", feet=song.feet)
    try:
        while playback.restarts == 0:
            playback.step(playback.policy(playback.get_observations()))
    finally:
        playback.close()
    seen = [{k: v for k, v in asdict(h).items() if v is not None or k != "articulation"} for h in playback.hits]

    def key(row: dict) -> str:
        return json.dumps(row, sort_keys=True)

    assert any("articulation" in row for row in seen) and any(row["stick"] == "right foot" for row in seen)
    assert sorted(map(key, seen)) == sorted(key(row) for row in logged if row["result"] != "missed")
