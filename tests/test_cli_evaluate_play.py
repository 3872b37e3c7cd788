"""`evaluate` and `play` on a run written by a short CPU training, and with baseline policies."""

import json

import pretty_midi
import pytest

from robot_drummer.cli import main
from robot_drummer.music.chain import ContactChain
from robot_drummer.planner.params import PlannerParams
from robot_drummer.render.video import probe
from tests.helpers import check_eval_report, check_play_summary, fake_run_dir, make_midi

# A 1.6 s song: snare/hi-hat alternating every 0.2 s.
NOTES = [(38 if i % 2 else 42, 0.2 + 0.2 * i, 100) for i in range(7)]
NUM_TARGETS = 7


@pytest.fixture(scope="module")
def song(tmp_path_factory):
    return make_midi(tmp_path_factory.mktemp("song") / "short.mid", [NOTES])


@pytest.fixture(scope="module")
def run_dir(song, tmp_path_factory):
    run = tmp_path_factory.mktemp("runs") / "short"
    rc = main(
        ["train", "--song", str(song), "--num-envs", "4", "--iterations", "1", "--run-dir", str(run), "--no-progress"]
    )
    assert rc == 0
    return run


@pytest.mark.slow
def test_evaluate_run_prints_table_and_writes_report(run_dir, tmp_path, capsys):
    out = tmp_path / "report.json"
    rc = main(["evaluate", str(run_dir), "--rollouts", "2", "--json", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "F1" in text and "Onset F1" in text and "short" in text and "velocity MAE" in text
    rep = json.loads(out.read_text())
    for k in ("precision", "recall", "f1", "onset_f1"):
        assert set(rep[k]) == {"mean", "std"}
    assert rep["version"] and rep["num_runs"] == 1
    run = check_eval_report(rep, str(run_dir), NUM_TARGETS)
    assert run["rollouts"] == 2 and len(run["per_rollout"]) == 2
    assert {d: run["per_drum"][d]["targets"] for d in ("snare", "hihat")} == {"snare": 3, "hihat": 4}
    assert f"{rep['f1']['mean']:.3f} ± {rep['f1']['std']:.3f}" in text  # the table prints the JSON's numbers


@pytest.mark.slow
def test_evaluate_two_runs_gives_std_over_runs(run_dir, capsys):
    rc = main(["evaluate", str(run_dir), str(run_dir), "--rollouts", "1"])
    assert rc == 0 and "mean ± std over runs" in capsys.readouterr().out


def test_evaluate_zero_policy(song, tmp_path, capsys):
    out = tmp_path / "zero.json"
    rc = main(["evaluate", "--policy", "zero", "--song", str(song), "--rollouts", "2", "--json", str(out)])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert rep["recall"]["mean"] == 0.0  # holding still plays nothing
    assert rep["runs"]["policy:zero"]["per_rollout"][0]["fn"] == 7
    check_eval_report(rep, "policy:zero", NUM_TARGETS)


@pytest.mark.slow
def test_evaluate_planner_reports_what_it_left_out(tmp_path, capsys):
    """A hi-hat every 40 ms for one stick's reach: the planner says how many strikes it left out."""
    roll = make_midi(tmp_path / "roll.mid", [[(42, 0.5 + 0.04 * i, 90) for i in range(20)]])
    out = tmp_path / "planner.json"
    argv = ["evaluate", "--policy", "planner", "--song", str(roll), "--rollouts", "1", "--json", str(out)]
    assert main([*argv, "--planner-timing", "closed-loop", "--no-progress"]) == 0
    text = capsys.readouterr().out
    info = json.loads(out.read_text())["runs"]["policy:planner"]["planner"]
    assert info["skipped"] > 0 and info["strikes"] + info["skipped"] + info["dropped"] == 20, info
    assert len(info["left_out"]) == info["skipped"] and {c["drum"] for c in info["left_out"]} == {"hihat"}
    assert f"{info['skipped']} left out (no stick has time for them)" in text and "closed-loop timing" in text
    # The reach bound: what two sticks can play with the planner's stroke times — below 1 on this roll,
    # never below what the planner's own assignment plays.
    assert 2 * info["strikes"] / (info["strikes"] + 20) <= info["reach_f1"] < 1.0, info
    assert f"reach bound: F1 {info['reach_f1']:.3f}" in text
    # The timing floor of the song, in the report and printed.
    floor_s = json.loads(out.read_text())["runs"]["policy:planner"]["timing_floor_s"]
    assert 0.0 <= floor_s < 0.010 and f"timing floor: {1000 * floor_s:+.1f} ms" in text
    assert info["assignment"] in (0, 1) and f"(assignment {info['assignment']})" in text
    assert PlannerParams.from_dict(info["params"]) == PlannerParams(timing="closed-loop")  # the planner played


def test_a_bad_planner_workers_setting_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROBOT_DRUMMER_CACHE", str(tmp_path))  # no cached table: the variants are computed
    monkeypatch.setenv("ROBOT_DRUMMER_PLANNER_WORKERS", "two")
    argv = ["evaluate", "--policy", "planner", "--song", "builtin:rock-beat", "--planner-timing", "closed-loop"]
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["robot-drummer: error: ROBOT_DRUMMER_PLANNER_WORKERS must be a positive integer, got 'two'"], err
    # Checked up front: a song whose tables are cached (or one that needs none) does not hide it.
    monkeypatch.setenv("ROBOT_DRUMMER_PLANNER_WORKERS", "0")
    assert (
        main(["evaluate", "--policy", "planner", "--song", "builtin:rock-beat", "--planner-timing", "open-loop"]) == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["robot-drummer: error: ROBOT_DRUMMER_PLANNER_WORKERS must be a positive integer, got '0'"], err


@pytest.mark.slow
def test_play_run_writes_everything(run_dir, song, tmp_path, capsys):
    out = tmp_path / "play"
    rc = main(["play", str(run_dir), "--out", str(out), "--video", "--audio", "--midi", "--plot", "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0, text
    for name in ("performance.mid", "performance.wav", "performance.mp4", "drumroll.png", "hits.json"):
        assert (out / name).is_file(), name
    assert not list(out.glob(".*"))  # no temporary files left
    log = json.loads((out / "hits.json").read_text())["hits"]
    tp, _, fn = check_play_summary(text, log, ContactChain.load(run_dir / "chain.npz").num_steps)
    assert tp + fn == NUM_TARGETS
    played = sorted((round(h["time_s"], 3), h["drum"]) for h in log if h["result"] != "missed")
    pm = pretty_midi.PrettyMIDI(str(out / "performance.mid"))
    notes = sorted(pm.instruments[0].notes, key=lambda n: (n.start, n.pitch)) if pm.instruments else []
    assert len(notes) == len([p for p in played if p[0] >= 0])
    info = probe(out / "performance.mp4")
    assert info["has_video"] and info["has_audio"] and info["fps"] == 30
    # Rollout: lead-in 10 steps before the first hit (0.2 s → step 10) to last hit + tail 10 steps.
    steps = (70 + 10) - (10 - 10) + 1
    assert abs(info["duration_s"] - int(steps / 50 * 30) / 30) <= 1 / 30 + 0.03


def test_play_zero_policy_default_outputs(song, tmp_path, capsys):
    out = tmp_path / "zero"
    rc = main(["play", "--policy", "zero", "--song", str(song), "--out", str(out), "--no-progress"])
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["drumroll.png", "hits.json", "performance.mid", "performance.wav"]


def test_a_baselines_default_folder_names_a_kit_and_grip_that_are_not_the_default(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["play", "--policy", "zero", "--song", "builtin:rock-beat", "--midi", "--no-progress"]
    assert main([*argv, "--kit", "full", "--grip", "compliant"]) == 0
    assert main(argv) == 0
    assert sorted(p.name for p in (tmp_path / "outputs").iterdir()) == [
        "rock-beat-zero",
        "rock-beat-zero-full-kit-compliant-grip",
    ]


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["evaluate"], "RUN_DIR"),
        (["evaluate", "--policy", "zero"], "--song"),
        (["evaluate", "/nonexistent/run"], "not a Robot Drummer run directory"),
        (["play", "--policy", "random"], "--song"),
        (["play", "--policy", "zero", "--song", "builtin:nope"], "unknown built-in song"),
        (["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "0"], "--rollouts"),
    ],
)
def test_usage_errors(argv, fragment, capsys):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and fragment in err, err


def test_a_trained_run_refuses_the_standalone_planners_flags(tmp_path, capsys):
    run = fake_run_dir(tmp_path / "run")
    for argv in (["evaluate", str(run)], ["play", str(run), "--out", str(tmp_path / "out")]):
        for flag in (["--planner-timing", "best"], ["--no-planner-dynamics"]):
            assert main([*argv, *flag]) == 2, (argv, flag)
            err = capsys.readouterr().err.strip().splitlines()
            assert err == [
                f"robot-drummer: error: {flag[0]}: sets the standalone planner (--policy planner);"
                " a trained run plays without it"
            ], err
    assert not (tmp_path / "out").exists()
