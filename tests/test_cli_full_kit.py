"""`--kit full` through the CLI: play and evaluate with the planner's feet, the outputs, and every refusal."""

import json

import pretty_midi
import pytest

from robot_drummer.cli import main


@pytest.mark.slow
def test_play_full_kit_writes_kick_chick_and_open_hihat(tmp_path, capsys):
    out = tmp_path / "play"
    rc = main(["play", "--policy", "planner", "--kit", "full", "--song", "builtin:open-hihat", "--out", str(out),
               "--midi", "--plot", "--no-progress"])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0
    assert "full kit: F1 per limb: sticks 1.000, right foot 1.000, left foot 1.000; articulation accuracy 1.000" in text
    notes = pretty_midi.PrettyMIDI(str(out / "performance.mid")).instruments[0].notes
    pitches = {n.pitch for n in notes}
    assert {36, 42, 46, 38} <= pitches  # kick, closed and open hi-hat, snare
    hits = json.loads((out / "hits.json").read_text())["hits"]
    assert sum(h["drum"] == "kick" for h in hits) == 12
    assert {h["stick"] for h in hits if h["drum"] == "kick"} == {"right foot"}
    correct_hihat = [h["articulation"] for h in hits if h["drum"] == "hihat" and h["result"] == "correct"]
    assert set(correct_hihat) == {"open", "closed"}
    assert (out / "drumroll.png").stat().st_size > 0


@pytest.mark.slow
def test_evaluate_full_kit_prints_the_limbs_table_and_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = main(["evaluate", "--policy", "planner", "--kit", "full", "--song", "builtin:five-four", "--rollouts", "1",
               "--json", str(out), "--no-progress"])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0 and "Full kit" in text and "right foot F1" in text
    rep = json.loads(out.read_text())
    scores = next(iter(rep["runs"].values()))
    assert scores["kit"] == "full" and set(scores["per_limb"]) == {"sticks", "right foot", "left foot"}
    assert scores["per_limb"]["right foot"]["f1"]["mean"] == scores["per_limb"]["left foot"]["f1"]["mean"] == 1.0
    assert scores["per_drum"]["hihat_pedal"]["targets"] == 8 and "kick" in scores["per_drum"]


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--song", "builtin:rock-beat", "--kit", "full"],
        ["play", "--policy", "generalist", "--song", "builtin:rock-beat", "--kit", "full"],
        ["play", "--policy", "planner", "--song", "builtin:rock-beat", "--kit", "drums"],
    ],
)
def test_refusals_are_one_line_exit_2(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--kit" in err[0]
    assert not any(tmp_path.iterdir())


def test_analyze_reports_both_kits(capsys):
    assert main(["analyze", "builtin:open-hihat", "--json"]) == 0
    (rep,) = json.loads(capsys.readouterr().out)
    assert rep["kit"] == "paper" and rep["dropped_notes"]["kick"] == 12
    full = rep["full_kit"]
    assert full["hits_per_drum"]["kick"] == 12 and full["open_hihat"] == 8
    assert full["mapping"] == {"36": "kick", "38": "snare", "42": "hihat", "46": "hihat"}
    assert main(["analyze", "builtin:open-hihat"]) == 0
    assert "full kit (--kit full): mapping" in capsys.readouterr().out


def test_the_pedals_are_heard():
    """The kick (36) and the chick (44) of a full-kit hit log sound in the WAV (FluidSynth's GM drum kit)."""
    import numpy as np

    from robot_drummer.render.audio import SAMPLE_RATE, performance_audio
    from robot_drummer.render.midi_out import hits_to_midi

    for drum in ("kick", "hihat_pedal"):
        log = [{"time_s": 0.5, "drum": drum, "velocity": 100, "force_n": 50.0, "result": "correct"}]
        pm = hits_to_midi(log)
        assert [n.pitch for n in pm.instruments[0].notes] == [{"kick": 36, "hihat_pedal": 44}[drum]]
        wave = performance_audio(pm)
        before = wave[: int(0.45 * SAMPLE_RATE)]
        after = wave[int(0.5 * SAMPLE_RATE) : int(0.6 * SAMPLE_RATE)]
        assert np.sqrt(np.mean(after**2)) > 10 * (np.sqrt(np.mean(before**2)) + 1e-6), drum
