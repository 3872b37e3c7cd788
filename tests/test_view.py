"""`robot-drummer view`: the web viewer runs headless, steps the rollout live and flashes heads on hits."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from robot_drummer.cli import main
from robot_drummer.music.song import load_song
from robot_drummer.options.task import TaskOptions
from robot_drummer.viewer import Playback, WebViewer, make_viewer, run_viewer
from tests.trained_run import tiny_run


@pytest.fixture(scope="module")
def chain():
    return load_song("builtin:rock-beat").chain


@pytest.mark.slow
def test_web_viewer_headless_steps_live_and_flashes_heads(chain):
    playback = Playback(chain, TaskOptions(), "planner")
    urls: list[str] = []
    viewer = make_viewer(playback, "web", port=0, speed=4.0, on_ready=urls.append)
    assert isinstance(viewer, WebViewer)
    thread = threading.Thread(target=run_viewer, args=(viewer, 100), daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while not urls and thread.is_alive() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert urls, "the web viewer never served"
        with urllib.request.urlopen(urls[0], timeout=10) as page:  # the viser client is served headless
            assert page.status == 200 and b"<html" in page.read(2000).lower()
        thread.join(timeout=60)
    finally:
        viewer.stop()
        thread.join(timeout=10)
    assert not thread.is_alive()
    assert playback.total_steps >= 50
    assert viewer.flashed, "no head flashed"
    hit_drums = {h.drum for h in playback.hits}
    assert {d for _, d in viewer.flashed} <= hit_drums  # a head flashes only when it was hit
    assert viewer.server is None  # stopped


def test_viewer_controls_pause_step_restart_speed(chain):
    playback = Playback(chain, TaskOptions(), "zero")
    viewer = make_viewer(playback, "web", port=0)
    viewer.setup()
    try:
        start = playback.song_step
        viewer.request_toggle_pause()
        viewer.tick()
        assert viewer.get_status().paused
        for _ in range(3):
            viewer.request_single_step()
            viewer.tick()
        assert playback.total_steps == 3 and playback.song_step == start + 3
        time.sleep(0.05)
        viewer.tick()  # paused: no step however long it waited
        assert playback.total_steps == 3
        viewer.request_reset()
        viewer.tick()
        assert playback.song_step == start
        viewer.request_speed_up()
        viewer.tick()
        assert viewer.get_status().speed_multiplier == 2.0
        goals = playback.goals(0.5)  # the first contact step is within 0.5 s of the start (10-step lead-in)
        assert goals and max(goals.values()) < 1.0
    finally:
        viewer.close()
        playback.close()


@pytest.mark.slow
def test_view_command_web_headless(tmp_path_factory, capsys):
    argv = ["--viewer", "web", "--port", "0", "--speed", "8", "--max-steps", "50"]
    assert main(["view", "--policy", "planner", "--song", "builtin:rock-beat", *argv]) == 0
    out = capsys.readouterr().out
    assert re.search(r"viewer: http://localhost:\d+", out), out
    assert "after 50 env steps" in out
    run = tiny_run(tmp_path_factory)
    assert main(["view", str(run), "--song", "builtin:rock-beat", *argv[:-1], "20"]) == 0
    assert "after 20 env steps" in capsys.readouterr().out


def test_view_bad_input_one_line_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    cases = [
        ([], "give RUN_DIR or --policy"),
        (["--policy", "planner"], "needs --song"),
        (["--policy", "planner", "--song", "builtin:nope"], "unknown built-in song"),
        ([str(tmp_path)], "not a Robot Drummer run directory"),
        (["--policy", "zero", "--song", "builtin:rock-beat", "--viewer", "native"], "needs a display"),
        (["--policy", "zero", "--song", "builtin:rock-beat", "--max-steps", "0"], "--max-steps"),
        (["--policy", "zero", "--song", "builtin:rock-beat", "--port", "70000"], "--port"),
    ]
    for argv, fragment in cases:
        rc = main(["view", *argv])
        err = capsys.readouterr().err
        assert rc == 2, argv
        assert len(err.strip().splitlines()) == 1 and fragment in err, (argv, err)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian package xvfb) for a display")
def test_native_viewer_in_a_virtual_display():
    """The MuJoCo window front end under Xvfb: steps, draws, stops and exits cleanly (no deadlock, no crash)."""
    cli = str(Path(sys.executable).with_name("robot-drummer"))
    argv = ["view", "--policy", "planner", "--song", "builtin:rock-beat", "--max-steps", "60", "--speed", "2"]
    p = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", cli, *argv],
        capture_output=True,
        text=True,
        timeout=180,
        stdin=subprocess.DEVNULL,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert "MuJoCo window" in p.stdout and re.search(r"after \d+ env steps", p.stdout), p.stdout


@pytest.mark.slow
def test_playback_of_the_full_kit_plays_the_feet():
    song = load_song("builtin:rock-beat", kit="full")
    playback = Playback(song.chain, TaskOptions(drum_kit="full"), "planner", feet=song.feet)
    try:
        for _ in range(playback.play.end_step - playback.play.start_step):
            playback.step(playback.policy(playback.get_observations()))
        kicks = [h for h in playback.hits if h.drum == "kick"]
        assert len(kicks) == song.feet.chain.hits_per_drum["kick"] and all(h.correct for h in kicks)
        assert {h.stick for h in kicks} == {"right foot"}
        assert playback.score()["missed"] == 0
    finally:
        playback.close()
