"""Test helpers: MIDI files built in code, the ../shared data folder, checks of evaluate/play outputs."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pretty_midi
import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared"
SHARED_MIDI = SHARED / "midi"


def make_midi(path: Path, tracks: list[list[tuple[int, float, int]]], tempo: float = 120.0, drum: bool = True) -> Path:
    """Write a MIDI file with one instrument per entry of ``tracks`` ((note, onset_s, velocity) lists)."""
    pm = pretty_midi.PrettyMIDI(initial_tempo=tempo)
    for notes in tracks:
        inst = pretty_midi.Instrument(program=0, is_drum=drum, name="Drums" if drum else "Piano")
        for note, t, v in notes:
            inst.notes.append(pretty_midi.Note(velocity=v, pitch=note, start=t, end=t + 0.05))
        pm.instruments.append(inst)
    pm.write(str(path))
    return path


def excerpt(chain, seconds: float):
    """The first ``seconds`` of a song's chain (its contacts before then; the song ends a second later):
    the tests play excerpts of real files, ``bench/real_songs.py`` the whole files."""
    from robot_drummer.music.chain import ContactChain

    keep = chain.steps < seconds * chain.fps
    c, end = chain, int((seconds + 1.0) * chain.fps)
    return ContactChain(c.steps[keep], c.drums[keep], c.velocities[keep], c.sticks[keep], c.fps,
                        num_steps=end, name=c.name, onset_times=c.onset_times[keep])  # fmt: skip


def check_eval_report(rep: dict, run_key: str, num_targets: int) -> dict:
    """Assert an ``evaluate --json`` report is consistent with its own counts; returns the run's scores.

    Every rollout's P/R/F1 are what :func:`prf_from_counts` gives for its tp/fp/fn,
    tp + fn is the number of target (step, drum) pairs, the run's means are the
    means over rollouts, and with one run the report's top level is that run.
    """
    from robot_drummer.metrics import prf_from_counts

    run = rep["runs"][run_key]
    per = run["per_rollout"]
    assert len(per) == run["rollouts"] >= 1
    for r in per:
        assert r["tp"] + r["fn"] == num_targets, r
        prf = prf_from_counts(r["tp"], r["fp"], r["fn"])
        assert (r["precision"], r["recall"], r["f1"]) == _approx((prf.precision, prf.recall, prf.f1)), r
    for k in ("precision", "recall", "f1", "onset_f1"):
        assert run[k]["mean"] == _approx(np.mean([r[k] for r in per])), k
        assert run[k]["std"] == _approx(np.std([r[k] for r in per])), k
        if rep["num_runs"] == 1:
            assert rep[k] == run[k], k
    assert sum(d["targets"] for d in run["per_drum"].values()) == num_targets
    return run


def _approx(x):
    return pytest.approx(x, abs=1e-9)


def hit_counts(hits: list[dict], num_steps: int) -> tuple[int, int, int]:
    """The paper metric's (tp, fp, fn) of a ``hits.json`` log: distinct (step, drum) cells inside the song."""
    inside = [h for h in hits if 0 <= h["step"] < num_steps]
    tp = len({(h["step"], h["drum"]) for h in inside if h["result"] == "correct"})
    fp = len({(h["step"], h["drum"]) for h in inside if h["result"] == "wrong"})
    fn = sum(h["result"] == "missed" for h in hits)
    return tp, fp, fn


def zero_policy_output(run_dir: Path) -> None:
    """Zero the last layer of every checkpoint's actor: its mean action becomes exactly 0."""
    import torch

    for ckpt in Path(run_dir).glob("model_*.pt"):
        state = torch.load(ckpt, map_location="cpu", weights_only=False)
        actor = state["actor_state_dict"]
        last = max(
            (k for k in actor if k.startswith("mlp.") and k.endswith(".weight")), key=lambda k: int(k.split(".")[1])
        )
        actor[last].zero_()
        actor[last.removesuffix("weight") + "bias"].zero_()
        torch.save(state, ckpt)


def check_play_summary(printed: str, hits: list[dict], num_steps: int) -> tuple[int, int, int]:
    """Assert ``play``'s summary line agrees with its ``hits.json`` log; returns the log's (tp, fp, fn)."""
    import re

    from robot_drummer.metrics import prf_from_counts

    m = re.search(r": F1 (\d\.\d{3}), onset F1 (\d\.\d{3}), (\d+) correct, (\d+) wrong, (\d+) missed", printed)
    assert m, printed
    results = [h["result"] for h in hits]
    assert [int(x) for x in m.group(3, 4, 5)] == [results.count(r) for r in ("correct", "wrong", "missed")]
    counts = hit_counts(hits, num_steps)
    assert float(m.group(1)) == round(prf_from_counts(*counts).f1, 3), (printed, counts)
    return counts


def sigkill_when(proc, path: Path, log, log_path: Path, timeout: float, what: str, poll: float = 0.1) -> None:
    """SIGKILL ``proc`` as soon as ``path`` exists (it must get there alive, within ``timeout`` s); close ``log``."""
    try:
        deadline = time.monotonic() + timeout
        while not path.exists():
            assert proc.poll() is None, log_path.read_text()
            assert time.monotonic() < deadline, what
            time.sleep(poll)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=30)
        log.close()


def fake_gmd(root: Path) -> Path:
    """A two-beat Groove MIDI Dataset (one train, one validation rock beat) in info.csv's layout: the MIDI
    lasts 3 s (a quick planner set-up), info.csv says 6.5 (a duration the default selection keeps)."""
    import csv

    beat = [(42, 0.5 * i, 90) for i in range(6)] + [(38, 1.0 + 1.0 * i, 100) for i in range(2)]
    (root / "d1").mkdir(parents=True)
    rows = []
    for i, split in enumerate(("train", "validation")):
        name = f"d1/{i}_rock_120_beat_4-4.mid"
        make_midi(root / name, [beat])
        rows.append({"drummer": "d1", "session": "d1", "id": str(i), "style": "rock/indie", "bpm": "120",
                     "beat_type": "beat", "time_signature": "4-4", "midi_filename": name, "audio_filename": "",
                     "duration": "6.5", "split": split})  # fmt: skip
    with open(root / "info.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return root


def bench_main(name: str, argv: list[str], monkeypatch) -> int:
    """``python bench/NAME.py ARGV``, run in this process (the simulators are imported already)."""
    import importlib
    import sys

    root = Path(__file__).resolve().parents[1]
    monkeypatch.syspath_prepend(str(root / "bench"))
    monkeypatch.setattr(sys, "argv", [f"bench/{name}.py", *argv])
    return importlib.import_module(name).main()


def other_value(s):
    """A valid value of the generated setting ``s`` (``options.fields``) other than its default."""
    if s.kind is bool:
        return not s.default
    if s.choices is not None:
        return next(c for c in s.choices if c != s.default)
    if s.many:
        return tuple(v + 1 for v in s.default)
    if s.default is None:
        return 2
    if s.kind is int:
        return s.default + 1
    return s.default / 2 if s.default else 0.25


def job_record(exp: Path, job_id: str) -> dict:
    """The job.json of a grid's job."""
    import json

    return json.loads((exp / "jobs" / job_id / "job.json").read_text())


def csv_rows(path: Path) -> list[dict]:
    """A CSV file's rows as dicts."""
    import csv

    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def fake_run_dir(path: Path, grip: str = "rigid") -> Path:
    """A run directory's run.json, chain and an empty checkpoint: for what is refused before a checkpoint is read."""
    from robot_drummer.atomic import write_json
    from robot_drummer.music.song import load_song
    from robot_drummer.runs import RUN_FILE, new_run_config, save_chains

    path.mkdir()
    cfg = new_run_config("builtin:rock-beat", changes={"task.drummer.stick.grip": grip})
    write_json(path / RUN_FILE, cfg.to_json())
    save_chains(path, [load_song("builtin:rock-beat").chain])
    (path / "model_0.pt").write_bytes(b"")
    return path
