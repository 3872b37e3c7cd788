"""The bench/ scripts run end to end, and their tables are what the evaluator and the planner give."""

import ast
import csv
import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robot_drummer.evaluate.report import score_rollouts
from robot_drummer.evaluate.rollout import rollout
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUM_INDEX
from robot_drummer.music.song import load_song
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.params import PlannerParams
from robot_drummer.runs import read_best
from tests.helpers import bench_main

ROOT = Path(__file__).resolve().parents[1]


def _head() -> str:
    """The checked-out commit as bench/common.py records it."""
    git = ["git", "-C", str(ROOT)]
    commit = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run([*git, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True)
    return commit + ("+dirty" if dirty.stdout.strip() else "")


def test_bench_scripts_import_only_names_that_exist():
    """Every ``from robot_drummer… import name`` in bench/ (most sit inside main(), after the arguments are
    checked, so importing the script proves nothing) names something its module has: a name that moved
    would otherwise crash the script only when someone runs it."""
    missing = []
    for script in sorted((ROOT / "bench").glob("*.py")):
        for node in ast.walk(ast.parse(script.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("robot_drummer"):
                module = importlib.import_module(node.module)
                missing += [f"{script.name}: {node.module}.{a.name}" for a in node.names if not hasattr(module, a.name)]
    assert not missing


@pytest.mark.slow
def test_real_songs_benchmark_scores_the_planner_and_a_budgeted_guided_run(tmp_path, monkeypatch):
    """One song: the planner's row is the evaluator's score; --train MIN adds a row per guided mode, trained for
    that wall-clock budget and scored the same way."""
    out = tmp_path / "rs"
    argv = ["builtin:crash-accents", "--out", str(out), "--train", "0.01", "--guidance", "residual", "--num-envs", "8"]
    assert bench_main("real_songs", argv, monkeypatch) == 0
    data = json.loads((out / "real_songs.json").read_text())
    planner, residual = data["rows"]
    assert planner["policy"] == "planner" and residual["policy"] == "residual"
    assert planner["song"] == "crash-accents" and planner["timing"] in ("open-loop", "closed-loop")
    # Eight steps ask for crash + snare + hi-hat at once: 8 of 56 targets are beyond two sticks (F1 96/104).
    assert planner["ceiling_f1"] == 0.923
    # Its strikes otherwise have time: the reach bound is the ceiling.
    assert planner["reach_f1"] == planner["ceiling_f1"] and planner["assignment"] in (0, 1)
    # The planner's row is the evaluator's score of the planner (its table read back from the planner cache).
    chain = load_song("builtin:crash-accents").chain
    s = score_rollouts(rollout(chain, TaskOptions(planner=PlannerParams(timing="best")), "planner", 1))
    for key in ("precision", "recall", "f1", "onset_f1"):
        assert planner[key] == round(s[key]["mean"], 3), (key, planner[key], s[key]["mean"])
    assert data["meta"]["command"].startswith("python bench/real_songs.py")
    assert data["meta"]["commit"] == _head()
    assert (out / "real_songs.csv").read_text().startswith("song,drums,bpm")
    assert (out / "real_songs.png").stat().st_size > 1000

    assert residual["iterations"] == 1 and residual["wall_s"] > 0  # the budget ran out in the first iteration
    run = out / "runs" / "crash-accents-residual"
    assert (run / "model_0.pt").is_file()
    # The guided row scores the run's best full-song actor (validated before PPO and after its iteration) ...
    best = read_best(run)
    assert residual["best_after"] == best["iterations_trained"] in (0, 1)
    assert residual["f1"] == round(best["f1"], 3)
    # ... and, as f1_latest, its last iteration's actor, which the validation after that iteration scored.
    last = float(list(csv.DictReader(open(run / "progress.csv")))[-1]["eval_f1"])
    assert residual["f1_latest"] == round(last, 3) <= residual["f1"]


@pytest.mark.slow
def test_restrike_benchmark_counts_strikes_landed_in_their_step(tmp_path, monkeypatch):
    """The right stick re-strikes the snare every 10 steps: every strike lands in its step, nothing else is hit."""
    out = tmp_path / "rr"
    argv = ["--drums", "snare", "--gaps", "10", "--strikes", "5", "--out", str(out)]
    assert bench_main("restrike", argv, monkeypatch) == 0
    left, right = json.loads((out / "restrike.json").read_text())["rows"]
    assert (left["stick"], right["stick"]) == ("left", "right") and right["drum"] == "snare"
    assert right["gap10"] == 5 and right["other10"] == 0
    # The left stick's row counts what the planner plays with the left stick prescribed on the snare.
    steps = 50 + 10 * np.arange(5)
    drums, sticks = np.zeros((5, 6), bool), np.zeros((5, 2), bool)
    drums[:, DRUM_INDEX["snare"]], sticks[:, 0] = True, True
    ro = rollout(
        ContactChain(steps, drums, sticks=sticks),
        TaskOptions(planner=PlannerParams(timing="closed-loop")),
        "planner",
        1,
    )
    hits = ro.hits[0]
    landed = int(hits[np.searchsorted(ro.steps, steps), 0, DRUM_INDEX["snare"]].sum())
    assert (left["gap10"], left["other10"]) == (landed, int(hits.sum()) - landed)


@pytest.mark.slow
def test_guide_in_env_benchmark_scores_both_tables_with_and_without_state_init(tmp_path, monkeypatch, capsys):
    """Four rows per song (open-/closed-loop table × planner state init): the table's F1 in the training env."""
    out = tmp_path / "g"
    argv = ["builtin:rock-beat", "--num-envs", "4"]
    assert bench_main("guide_in_env", [*argv, "--steps", "40", "--out", str(out)], monkeypatch) == 0
    rows = json.loads((out / "guide_in_env.json").read_text())["rows"]
    assert [(r["table"], r["state_init"]) for r in rows] == [
        ("open-loop", False),
        ("open-loop", True),
        ("closed-loop", False),
        ("closed-loop", True),
    ]
    assert all(r["song"] == "rock-beat" and (r["num_envs"], r["steps"]) == (4, 40) for r in rows)
    # The rock beat's open-loop table plays every strike in the planner's own replay; from its own
    # states in the training env it still hits most of them (0 would mean the table is not played).
    assert rows[1]["f1"] > 0.5
    capsys.readouterr()
    assert bench_main("guide_in_env", [*argv, "--steps", "0"], monkeypatch) == 2
    assert capsys.readouterr().err.strip().startswith("error:")


def test_results_csv_has_every_rows_columns(tmp_path):
    """A trained row's extra columns (best_after, f1_latest) are not lost behind the planner row's header."""
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from common import write_results
    finally:
        sys.path.remove(str(ROOT / "bench"))
    rows = [{"song": "a", "f1": 0.9}, {"song": "a", "f1": 0.95, "best_after": 0, "f1_latest": 0.93}]
    write_results(tmp_path, "r", {"command": "x"}, rows)
    read = list(csv.DictReader(open(tmp_path / "r.csv")))
    assert read[0]["best_after"] == "" and read[1]["best_after"] == "0" and read[1]["f1_latest"] == "0.93"


def test_planner_errors_classifies_misses_and_wrong_hits():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from planner_errors import classify
    finally:
        sys.path.remove(str(ROOT / "bench"))
    sn, hh, c1, c2 = (DRUM_INDEX[d] for d in ("snare", "hihat", "cymbal1", "cymbal2"))
    targets, executed = np.zeros((60, 6), bool), np.zeros((60, 6), bool)
    for s, d in ((10, sn), (20, sn), (30, hh), (40, c2)):
        targets[s, d] = True
    for s, d in ((10, sn), (21, sn), (50, c1)):  # one correct, one late, one stray cymbal contact
        executed[s, d] = True
    c = classify(targets, executed, left_out={(40, c2)})
    assert c["missed"] == {"left_out": 1, "early_late": 1, "not_struck": 1}
    assert c["wrong"] == {"timing": 1, "extra": 1}
    assert c["per_drum"]["snare"] == {"missed": 1, "wrong": 1} and "tom1" not in c["per_drum"]


@pytest.mark.slow
def test_reward_alignment_scores_the_planner_as_evaluate_does_and_its_perturbations_lower(tmp_path, monkeypatch):
    """The unperturbed variant, played in the training env over the whole song, is the evaluator's planner
    performance (same F1; the correct-strike return counts its true positives); dropping strokes lowers F1."""
    from robot_drummer.options.evaluate import baseline_task

    out = tmp_path / "ra"
    assert bench_main("reward_alignment", ["builtin:rock-beat", "--out", str(out)], monkeypatch) == 0
    rows = json.loads((out / "reward_alignment.json").read_text())["rows"]
    by = {r["variant"]: r for r in rows}
    chain = load_song("builtin:rock-beat").chain
    score = score_rollouts(rollout(chain, baseline_task(), "planner", num_rollouts=1))
    assert by["planner"]["f1"] == round(score["f1"]["mean"], 4)
    (played,) = score["per_rollout"]
    assert by["planner"]["return[correct_strikes]"] == played["tp"]  # weight 1 per correct strike (paper)
    assert by["drop 50%"]["f1"] < by["drop 10%"]["f1"] < by["planner"]["f1"]
    assert by["drop 50%"]["return[missed_strikes]"] < by["planner"]["return[missed_strikes]"]
    assert -1.0 <= by["spearman vs F1"]["return"] <= 1.0 and (out / "reward_alignment.png").is_file()


@pytest.mark.slow
def test_robustness_benchmark_plays_every_world_and_averages_over_the_seeds(tmp_path, monkeypatch, capsys):
    """One row per world, player and seed; the planner replays its table: perfect nominally, 0 one step late."""
    from robot_drummer.options.perturb import SUITES

    out = tmp_path / "rb"
    assert bench_main("robustness", ["builtin:rock-beat", "--seeds", "1", "--out", str(out)], monkeypatch) == 0
    rows = json.loads((out / "robustness.json").read_text())["rows"]
    assert [r["perturbation"] for r in rows] == [name for name, _ in SUITES["robustness"]]
    f1 = {r["perturbation"]: r["f1"] for r in rows}
    assert f1["nominal"] == 1.0 and f1["latency 1 step"] == 0.0
    assert "| latency 1 step | 0.000 ± 0.000 |" in capsys.readouterr().out
    import robustness  # the table: mean ± std over seeds, a run's share of its nominal F1

    two = [
        {"perturbation": w, "player": p, "f1": f}
        for w, p, f in [("nominal", "a", 1.0), ("nominal", "b", 0.8), ("x", "a", 0.5), ("x", "b", 0.4), ("x", "b", 0.8)]
    ]
    text = robustness.table(two, ["a", "b"])
    assert "| x | 0.500 ± 0.000 | 0.600 ± 0.200 | 0.75 |" in text


@pytest.mark.slow
def test_robustness_benchmark_plays_several_checkpoints_and_the_guide_of_a_run(tmp_path_factory, monkeypatch):
    """--checkpoint latest guide: each a player of its own; the guide is a residual run's zero correction."""
    import shutil

    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from tests.trained_run import tiny_run

    pure, out = tiny_run(tmp_path_factory), tmp_path_factory.mktemp("rb2")
    argv = ["builtin:rock-beat", str(pure), "--seeds", "1", "--out", str(out), "--worlds", "nominal", "damping ×2"]
    assert bench_main("robustness", [*argv, "--checkpoint", "latest", "0"], monkeypatch) == 0
    rows = json.loads((out / "robustness.json").read_text())["rows"]
    assert list(dict.fromkeys(r["player"] for r in rows)) == ["planner", f"{pure} (latest)", f"{pure} (0)"]
    assert {r["perturbation"] for r in rows} == {"nominal", "damping ×2"}  # --worlds: those only
    assert bench_main("robustness", [*argv[:-2], "nowhere"], monkeypatch) == 2  # not a world of the suite
    assert bench_main("robustness", [*argv, "--checkpoint", "guide"], monkeypatch) == 2  # pure PPO: no guide
    run = out / "residual"  # the tiny run's settings as a residual run's (only its guide is played: no checkpoint)
    shutil.copytree(pure, run)
    meta = json.loads((run / "run.json").read_text())
    meta["task"]["guidance"] = "residual"
    (run / "run.json").write_text(json.dumps(meta))
    argv[1] = str(run)
    assert bench_main("robustness", [*argv, "--checkpoint", "guide"], monkeypatch) == 0
    rows = json.loads((out / "robustness.json").read_text())["rows"]
    players = list(dict.fromkeys(r["player"] for r in rows))
    assert players == ["planner", f"{run} (guide)"]
    guide = {r["perturbation"]: r["f1"] for r in rows if r["player"] == f"{run} (guide)"}
    task = TaskOptions.from_dict(meta["task"])
    replay = score_rollouts(rollout(load_song("builtin:rock-beat").chain, task, "zero", 1, backend="native"))
    assert guide["nominal"] == replay["f1"]["mean"] > 0.5  # the planner's table, replayed in the run's task
    assert {r["checkpoint"] for r in rows if r["player"] != "planner"} == {"guide"}


def test_learning_curves_reads_when_each_threshold_was_first_reached(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    run.mkdir()
    rows = ["iteration,wall_s,eval_f1,eval_score", "0,1.0,,", "24,30.0,0.40,0.3", "49,60.0,0.85,0.5"]
    rows += ["74,90.0,0.80,0.6", "99,120.0,0.93,0.7"]
    (run / "progress.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "lc"
    argv = [str(run), "--thresholds", "0.5", "0.9", "0.99", "--out", str(out)]
    assert bench_main("learning_curves", argv, monkeypatch) == 0
    (row,) = json.loads((out / "learning_curves.json").read_text())["rows"]
    assert (row["s_to_0.5"], row["it_to_0.5"], row["s_to_0.9"], row["s_to_0.99"]) == (60.0, 50, 120.0, None)
    assert (row["iterations"], row["f1_last"], row["f1_max"]) == (100, 0.93, 0.93)
    assert "| run | 60 | 120 | — | 100 | 120 | 0.930 |" in capsys.readouterr().out
    assert (out / "learning_curves.png").is_file()
    assert bench_main("learning_curves", [str(tmp_path)], monkeypatch) == 2  # not a run
    (out / "learning_curves.png").unlink()
    assert bench_main("learning_curves", [*argv, "--column", "eval_score"], monkeypatch) == 0  # a panel more
    assert (out / "learning_curves.png").is_file()
    assert bench_main("learning_curves", [*argv, "--column", "eval_f1[nominal]"], monkeypatch) == 2  # not there


@pytest.mark.slow
def test_gmd_benchmark_scores_each_policy_per_file_and_bucket_as_evaluate_does(tmp_path, monkeypatch, capsys):
    from robot_drummer.options.evaluate import baseline_task
    from tests.helpers import fake_gmd

    root, out = fake_gmd(tmp_path / "gmd"), tmp_path / "out"
    argv = ["--gmd", str(root), "--split", "validation", "--policies", "planner", "random", "--out", str(out)]
    assert bench_main("gmd", argv, monkeypatch) == 0
    rows = json.loads((out / "gmd.json").read_text())["rows"]
    assert [(r["file"], r["policy"], r["style"], r["bucket"]) for r in rows] == [
        ("1_rock_120_beat_4-4", "planner", "rock", "mid 90-129"),
        ("1_rock_120_beat_4-4", "random", "rock", "mid 90-129"),
    ]
    chain = load_song(root / "d1" / "1_rock_120_beat_4-4.mid").chain
    planner = score_rollouts(rollout(chain, baseline_task(), "planner", 1, backend="native"))
    assert rows[0]["f1"] == round(planner["f1"]["mean"], 4) > rows[1]["f1"]
    with open(out / "gmd_buckets.csv") as fh:
        table = list(csv.DictReader(fh))
    assert {(r["group"], r["policy"]) for r in table} >= {("all", "planner"), ("style", "random"), ("tempo", "planner")}
    assert (out / "gmd.png").stat().st_size > 0
    songs = tmp_path / "songs"
    three = ["builtin:funk-16ths", "builtin:rock-beat", "builtin:five-four"]
    assert bench_main("gmd", ["--songs", *three, "--policies", "random", "--out", str(songs)], monkeypatch) == 0
    rows = json.loads((songs / "gmd.json").read_text())["rows"]
    assert [(r["file"], r["style"], r["policy"]) for r in rows][0] == ("funk-16ths", "-", "random")
    # Q1: ρ of each song feature against the policy's F1 over the files, as scipy computes it.
    from scipy.stats import spearmanr

    rho = {r["key"]: r for r in json.loads((songs / "gmd_features.json").read_text())["rows"]}
    assert set(rho) == {"drums", "entropy", "npvi", "bpm", "polyphony"}
    feats = [load_song(s).report() for s in three]
    for key in ("npvi", "entropy"):
        want = spearmanr([f[key] for f in feats], [r["f1"] for r in rows]).statistic
        assert rho[key]["n"] == 3 and (
            rho[key]["rho"] == pytest.approx(want) or (math.isnan(want) and math.isnan(rho[key]["rho"]))
        )
    assert (songs / "gmd_features.png").stat().st_size > 0
    assert bench_main("gmd", ["--gmd", str(tmp_path / "nope")], monkeypatch) == 2
    assert "no Groove MIDI Dataset" in capsys.readouterr().err


@pytest.mark.slow
def test_guide_noise_plays_the_planner_alone_at_std_0_and_noisier_below_it(tmp_path, monkeypatch):
    out = tmp_path / "gn"
    argv = ["builtin:funk-16ths", "--std", "0", "0.3", "--edge-margin", "0", "--rollouts", "2", "--out", str(out)]
    assert bench_main("guide_noise", argv, monkeypatch) == 0
    alone, noisy = json.loads((out / "guide_noise.json").read_text())["rows"]
    task = TaskOptions(planner=PlannerParams(timing="best", edge_margin=0))
    planner = score_rollouts(rollout(load_song("builtin:funk-16ths").chain, task, "planner", 1, backend="native"))
    assert (alone["std"], alone["rollouts"], noisy["rollouts"]) == (0, 1, 2)
    assert alone["f1"] == round(planner["f1"]["mean"], 3) > noisy["f1"]


def test_teacher_refuses_a_world_it_cannot_follow(tmp_path, monkeypatch, capsys):
    assert bench_main("teacher", ["builtin:funk-16ths", "--worlds", "latency 1 step"], monkeypatch) == 2
    assert "latency" in capsys.readouterr().err
    assert bench_main("teacher", ["builtin:funk-16ths", "--worlds", "moon"], monkeypatch) == 2
    assert bench_main("teacher", ["builtin:funk-16ths", "--rollouts", "0"], monkeypatch) == 2


@pytest.mark.slow
def test_teacher_plays_both_teachers_and_the_table_alone_is_the_planners_rollout(tmp_path, monkeypatch):
    from robot_drummer.generalist.learn import generalist_task

    out = tmp_path / "t"
    argv = ["builtin:funk-16ths", "--std", "0", "--worlds", "nominal", "actuator -15 %", "--out", str(out)]
    assert bench_main("teacher", argv, monkeypatch) == 0
    rows = json.loads((out / "teacher.json").read_text())["rows"]
    assert [(r["world"], r["teacher"]) for r in rows] == [
        ("nominal", "table"), ("nominal", "corrective"), ("actuator -15 %", "table"), ("actuator -15 %", "corrective")
    ]  # fmt: skip
    planner = score_rollouts(rollout(load_song("builtin:funk-16ths").chain, generalist_task(), "planner", 1,
                                     backend="native"))  # fmt: skip
    assert rows[0]["f1"] == round(planner["f1"]["mean"], 3)
    assert rows[3]["f1"] > rows[2]["f1"]  # weaker motors: the closed loop follows them, the table does not


@pytest.mark.slow
def test_generalist_fit_refits_a_runs_demonstrations_and_scores_the_validation_files(tmp_path, monkeypatch):
    from robot_drummer.generalist.learn import Trainer
    from robot_drummer.music.gmd import read_info, select
    from robot_drummer.options.generalist import GeneralistOptions
    from tests.helpers import fake_gmd

    files = read_info(fake_gmd(tmp_path / "gmd"))
    opts = GeneralistOptions(rollouts=1, dagger_rounds=0, epochs=1, min_planner_f1=0.0)
    run = tmp_path / "run"
    Trainer(run, opts, select(files, "train"), select(files, "validation"), progress=False).run()
    out = tmp_path / "fit"
    argv = [str(run), "--hidden-dims", "16,16", "32", "--epochs", "1", "--drop-last-action", "--out", str(out)]
    assert bench_main("generalist_fit", [*argv, "--fraction", "0.5", "1"], monkeypatch) == 0
    rows = json.loads((out / "generalist_fit.json").read_text())["rows"]
    assert [(r["fraction"], r["hidden_dims"], r["epochs"], r["drop_last_action"]) for r in rows] == [
        (f, dims, 1, True) for f in (0.5, 1.0) for dims in ("16,16", "32")
    ]
    assert all(r["files"] == 1 for r in rows)  # the one train file: at least one file is kept
    with pytest.raises(SystemExit) as bad:
        bench_main("generalist_fit", [*argv, "--fraction", "0"], monkeypatch)
    assert bad.value.code == 2
    assert all(0.0 <= r["validation_f1"] <= 1.0 and len(r["per_file"]) == 1 for r in rows)


def test_compare_applies_the_tolerance_rule(tmp_path, monkeypatch, capsys):
    """bench/compare.py: a lower mean F1 or a song down more than 0.02 breaks the rule (exit 1); one strike
    less on one song with the mean kept does not."""

    def write(folder: str, f1s: list[float], r: float = 0.5) -> str:
        rows = [{"song": f"s{i}", "policy": "planner", "f1": f, "onset_f1": f, "velocity_pearson": r,
                 "velocity_onset_f1": r} for i, f in enumerate(f1s)]  # fmt: skip
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "real_songs.json").write_text(json.dumps({"meta": {}, "rows": rows}))
        return str(tmp_path / folder)

    before = write("before", [0.90, 0.80, 0.95])
    assert bench_main("compare", [before, write("same_mean", [0.89, 0.82, 0.95])], monkeypatch) == 0
    assert "the tolerance rule holds" in capsys.readouterr().out
    assert bench_main("compare", [before, write("lower_mean", [0.90, 0.79, 0.95])], monkeypatch) == 1
    assert "mean f1" in capsys.readouterr().out
    assert bench_main("compare", [before, write("one_song_down", [0.87, 0.85, 0.95])], monkeypatch) == 1
    assert "s0 lost 0.030" in capsys.readouterr().out
    assert bench_main("compare", [before, write("velocity_down", [0.90, 0.80, 0.95], r=0.4)], monkeypatch) == 1
    assert bench_main("compare", [before, str(tmp_path / "nowhere")], monkeypatch) == 2


def test_paper_tables_puts_each_variants_f1_beside_the_papers(tmp_path, monkeypatch, capsys):
    grid = tmp_path / "reward-ablation"
    (grid / "report").mkdir(parents=True)
    head = "variant,label,song,f1_mean,f1_std,seeds,precision_mean,recall_mean,onset_f1_mean"
    cells = [
        "full,full reward,x/a.mid,0.9,0.02,2,,,",
        "full,full reward,x/b.mid,0.7,0.1,2,,,",
        "correct-only,correct only,x/a.mid,,,0,,,",
        "correct-only,correct only,x/b.mid,0.3,0.0,1,,,",
    ]
    (grid / "report" / "variants.csv").write_text("\n".join([head, *cells]) + "\n")
    out = tmp_path / "pt"
    assert bench_main("paper_tables", [str(grid), "--out", str(out)], monkeypatch) == 0
    rows = {r["variant"]: r for r in json.loads((out / "paper_tables.json").read_text())["rows"]}
    assert rows["full"]["f1_mean_over_songs"] == pytest.approx(0.8)
    assert (rows["full"]["paper_min"], rows["full"]["paper_max"]) == (0.88, 0.99)  # the paper's Table II
    assert rows["correct-only"]["f1[a]"] is None and rows["correct-only"]["f1_mean_over_songs"] == 0.3
    printed = capsys.readouterr().out
    assert "| full reward (`full`) | 0.90 ± 0.02 (2) | 0.70 ± 0.10 (2) | 0.80 | 0.88–0.99 | 0.92 |" in printed
    assert bench_main("paper_tables", [str(tmp_path)], monkeypatch) == 2  # no report


def _grid_report(grid: Path, variant: str) -> Path:
    """A grid directory whose report/variants.csv has one cell: ``variant`` on song x/a.mid."""
    (grid / "report").mkdir(parents=True)
    head = "variant,label,song,f1_mean,f1_std,seeds,precision_mean,recall_mean,onset_f1_mean"
    (grid / "report" / "variants.csv").write_text(f"{head}\n{variant},{variant},x/a.mid,0.5,0.1,2,,,\n")
    return grid


def test_paper_tables_puts_decomposition_time_and_multi_song_beside_the_papers(tmp_path, monkeypatch, capsys):
    grid = _grid_report(tmp_path / "decomposition-ablation", "segments")
    head = "song,variant,jobs_alone,f1_mean,f1_std,seeds,s_to_0.1_mean,reached_0.1,s_to_0.5_mean,reached_0.5"
    cells = ["x/a.mid,segments,2,0.5,0.1,2,100.0,2,300.0,1", "x/a.mid,whole-song,2,0.4,0.1,2,400.0,2,,0"]
    (grid / "report" / "time_to_f1.csv").write_text("\n".join([head, *cells]) + "\n")
    head = "song,policy,multi_song,f1_mean,f1_std,seeds"
    cells = ["x/a.mid,specialist,False,0.9,0.05,2", "x/a.mid,multi-song,True,0.6,0.1,2"]
    (grid / "report" / "multi_song.csv").write_text("\n".join([head, *cells]) + "\n")
    out = tmp_path / "pt"
    assert bench_main("paper_tables", [str(grid), "--out", str(out)], monkeypatch) == 0
    times = json.loads((out / "paper_time_to_f1.json").read_text())["rows"]
    assert [(r["target_f1"], r["ratio"]) for r in times] == [(0.1, 0.25), (0.5, None)]  # 0.5: whole-song never
    assert times[0]["segments_reached"] == "2/2" and times[1]["whole_song_reached"] == "0/2"
    (multi,) = json.loads((out / "paper_multi_song.json").read_text())["rows"]
    assert multi["drop"] == pytest.approx(-0.3) and multi["specialist_seeds"] == 2
    printed = capsys.readouterr().out
    assert "| a | 0.1 | 100 (2/2) | 400 (2/2) | 0.25 |" in printed and "0.22–0.38" in printed
    assert "| a | 0.90 ± 0.05 (2) | `multi-song` | 0.60 ± 0.10 (2) | -0.30 |" in printed


def test_paper_tables_says_what_the_grids_cost(tmp_path, monkeypatch, capsys):
    head = "job,status,iterations,env_steps,train_wall_s,eval_s,attempts,others_cpu_share_max,alone,reused_from"
    first = _grid_report(tmp_path / "reward-ablation", "full")
    jobs = ["a,done,10,30,600,1,1,0,True,", "b,done,10,30,1200,1,1,0.5,False,", "c,running,5,15,300,,1,0,True,"]
    (first / "report" / "jobs.csv").write_text("\n".join([head, *jobs]) + "\n")
    second = _grid_report(tmp_path / "decomposition-ablation", "segments")
    jobs = ["d,done,10,30,900,1,1,0,True,", "a2,done,10,30,600,1,1,0,True,reward-ablation/jobs/a"]
    (second / "report" / "jobs.csv").write_text("\n".join([head, *jobs]) + "\n")
    out = tmp_path / "pt"
    assert bench_main("paper_tables", [str(first), str(second), "--out", str(out)], monkeypatch) == 0
    rows = {r["grid"]: r for r in json.loads((out / "paper_cost.json").read_text())["rows"]}
    # The running job is left out; the adopted one counts as a job of its grid, not as training there.
    assert (rows["reward-ablation"]["jobs"], rows["reward-ablation"]["trained"]) == (2, 2)
    assert rows["reward-ablation"]["train_h"] == pytest.approx(0.5) and rows["reward-ablation"]["alone"] == 1
    assert (rows["decomposition-ablation"]["trained"], rows["decomposition-ablation"]["reused"]) == (1, 1)
    assert rows["all"]["train_h"] == pytest.approx(0.75) and rows["all"]["alone_max_s"] == 900
    assert "| all | 4 | 3 | 1 | 0.75 | 2 | 600–900 | 750 |" in capsys.readouterr().out


def test_paper_tables_says_what_training_did_per_variant(tmp_path, monkeypatch, capsys):
    grid = _grid_report(tmp_path / "reward-ablation", "full")
    head = "iteration,wall_s,env_steps,env_steps_per_s,mean_reward,train_f1,train_precision,train_recall,eval_f1"
    for seed, (p_last, best, status) in enumerate([(0.5, 0.3, "done"), (0.7, 0.5, "done"), (0.9, 0.9, "running")]):
        job = grid / "jobs" / f"a__full__seed{seed}"
        job.mkdir(parents=True)
        lines = [
            head,
            "0,1,1,1,0,0.1,0.1,0.1,0.0",
            f"1,2,2,1,0,0.2,{p_last},0.2,",
            f"2,3,3,1,0,0.3,{p_last},0.4,{best}",
        ]
        (job / "progress.csv").write_text("\n".join(lines) + "\n")
        record = {"variant": "full", "songs": ["x/a.mid"], "status": status, "f1": {"x/a.mid": best - 0.1}}
        (job / "job.json").write_text(json.dumps(record))
    # A multi-song job: one row for its songs together, its last F1 the mean over them.
    job = grid / "jobs" / "multi2__multi-song__seed1"
    job.mkdir(parents=True)
    (job / "progress.csv").write_text(f"{head}\n0,1,1,1,0,0.1,0.1,0.1,0.2\n")
    record = {"variant": "multi-song", "songs": ["x/a.mid", "x/b.mid"], "status": "done"}
    (job / "job.json").write_text(json.dumps({**record, "f1": {"x/a.mid": 0.2, "x/b.mid": 0.4}}))
    out = tmp_path / "pt"
    assert bench_main("paper_tables", [str(grid), "--out", str(out), "--last", "2"], monkeypatch) == 0
    row, multi = json.loads((out / "paper_training.json").read_text())["rows"]  # the running job is left out
    assert (multi["song"], multi["seeds"], multi["last_mean"]) == ("2 songs together", 1, pytest.approx(0.3))
    assert row["seeds"] == 2 and row["precision_mean"] == pytest.approx(0.6)  # last 2 iterations, then seeds
    assert row["recall_mean"] == pytest.approx(0.3) and row["best_validation_mean"] == pytest.approx(0.4)
    assert row["last_mean"] == pytest.approx(0.3)
    assert bench_main("paper_tables", [str(grid), "--out", str(tmp_path / "x"), "--last", "0"], monkeypatch) == 2
    assert not (tmp_path / "x").exists()
    assert "| `full` | a | 2 | 0.60 | 0.30 | 0.25 | 0.40 | 0.30 |" in capsys.readouterr().out


def test_gmd_planner_set_types_values_and_reaches_every_assignment(capsys):
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from gmd import planner_overrides
    finally:
        sys.path.remove(str(ROOT / "bench"))
    out = planner_overrides(["velocity_wait=6", "assign.rushed=4", "dynamics=0", "presses=0.02,0.14"])
    assert out is not None and out["velocity_wait"] == 6 and out["dynamics"] is False
    assert out["presses"] == (0.02, 0.14)
    defaults = PlannerParams().assignments
    assert len(out["assignments"]) == len(defaults) and all(a.rushed == 4.0 for a in out["assignments"])
    assert [a.side for a in out["assignments"]] == [a.side for a in defaults]  # the others' own costs kept
    for bad in ("assign.nope=1", "rushed=4", "assign.rushed=x", "velocity_wait=", "presses=0.1,x"):
        assert planner_overrides([bad]) is None
        assert capsys.readouterr().err.startswith("error: --planner-set")


@pytest.mark.slow
def test_grip_benchmark_scores_the_rigid_grip_and_each_pair_as_evaluate_does(tmp_path, monkeypatch, capsys):
    """bench/grip.py: one planner rollout per song and grip, each (damping, ζ) pair the compliant StickCfg."""
    import dataclasses

    from robot_drummer.options.evaluate import baseline_task
    from robot_drummer.scene_cfg import DrummerCfg, StickCfg

    out = tmp_path / "grip"
    argv = ["--songs", "builtin:funk-16ths", "--pairs", "0.1:0.3", "--out", str(out)]
    assert bench_main("grip", argv, monkeypatch) == 0
    rows = json.loads((out / "grip.json").read_text())["rows"]
    assert [(r["song"], r["grip"]) for r in rows] == [("funk-16ths", "rigid"), ("funk-16ths", "compliant 0.1:0.3")]
    chain = load_song("builtin:funk-16ths").chain
    compliant = StickCfg(grip="compliant", grip_damping=0.1, rebound_solref=(0.01, 0.3))
    for row, stick in zip(rows, (StickCfg(), compliant), strict=True):
        task = dataclasses.replace(baseline_task(), drummer=DrummerCfg(stick=stick))
        want = score_rollouts(rollout(chain, task, "planner", 1, backend="native"))
        assert row["f1"] == round(want["f1"]["mean"], 4) and row["precision"] == round(want["precision"]["mean"], 4)
    assert (out / "grip.csv").is_file()
    capsys.readouterr()
    with pytest.raises(SystemExit) as bad:
        bench_main("grip", ["--pairs", "0.1"], monkeypatch)
    assert bad.value.code == 2 and "want DAMPING:ZETA (two numbers), got '0.1'" in capsys.readouterr().err
    assert bench_main("grip", ["--songs", str(tmp_path / "nope.mid"), "--out", str(tmp_path / "x")], monkeypatch) == 2
    assert not (tmp_path / "x").exists()
