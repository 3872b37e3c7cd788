"""`robot-drummer export`: the ONNX policy computes what the torch actor computes, on a real rollout's observations."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from tensordict import TensorDict

from robot_drummer.cli import main
from robot_drummer.evaluate.rollout import load_run_policy, rollout
from robot_drummer.export import INPUT_NAME, ONNX_OPSET, OUTPUT_NAME
from robot_drummer.planner.params import PlannerParams
from robot_drummer.runs import load_actor, load_run
from robot_drummer.sim.robot import ACTUATED_JOINTS
from tests.trained_run import tiny_run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return tiny_run(tmp_path_factory)


def _recorded_observations(run_dir) -> tuple[torch.Tensor, np.ndarray]:
    """Every observation of a full-song native rollout of the run's policy, and the song steps they were taken at."""
    cfg, chain, policy = load_run_policy(run_dir)
    seen: list[torch.Tensor] = []

    def recording(obs):
        seen.append(obs["actor"].clone())
        return policy(obs)

    ro = rollout(chain, cfg.task, recording, num_rollouts=1, backend="native")
    return torch.cat(seen), ro.steps


@pytest.mark.slow
def test_export_matches_the_torch_actor_on_a_rollout(run, tmp_path, capsys):
    out = tmp_path / "drummer.onnx"
    assert main(["export", str(run), "--onnx", str(out), "--checkpoint", "1"]) == 0, capsys.readouterr().err
    meta = json.loads(out.with_suffix(".json").read_text())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drummer.json", "drummer.onnx"]  # no temporary files

    obs, steps = _recorded_observations(run)
    assert obs.shape[0] > 400 and obs.shape[1] == meta["observation"]["size"]
    actor, _ = load_actor(run, obs.shape[1], checkpoint=run / "model_1.pt")
    with torch.no_grad():
        expected = actor(TensorDict({"actor": obs}, batch_size=[obs.shape[0]])).numpy()
    onnx_run = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    assert [i.name for i in onnx_run.get_inputs()] == [INPUT_NAME]
    assert [o.name for o in onnx_run.get_outputs()] == [OUTPUT_NAME]
    got = onnx_run.run([OUTPUT_NAME], {INPUT_NAME: obs.numpy()})[0]  # the whole rollout as one batch
    assert got.shape == expected.shape == (obs.shape[0], 15)
    assert np.abs(got - expected).max() <= 1e-5
    one = onnx_run.run([OUTPUT_NAME], {INPUT_NAME: obs[:1].numpy()})[0]  # batch 1, as a controller calls it
    assert np.abs(one - expected[:1]).max() <= 1e-5
    # The normalizer is inside the graph: raw observations in, and it is not the identity after training.
    assert not torch.allclose(actor.obs_normalizer._mean, torch.zeros_like(actor.obs_normalizer._mean))

    model = onnx.load(str(out))
    assert model.opset_import[0].version == ONNX_OPSET == meta["onnx"]["opset"]
    props = {p.key: p.value for p in model.metadata_props}
    assert props["joint_names"].split(",") == list(ACTUATED_JOINTS)
    assert json.loads(props["robot_drummer_metadata"]) == meta

    # The documented layout is the observation: terms tile it, and the contact goals are the song's targets.
    cfg, chain = load_run(run)
    terms = {t["name"]: t for t in meta["observation"]["terms"]}
    assert list(terms) == ["joint_pos", "joint_vel", "last_action", "drum_positions", "stick_tips", "contact_goals"]
    assert sum(t["size"] for t in terms.values()) == obs.shape[1]
    assert [t["start"] for t in terms.values()] == list(np.cumsum([0] + [t["size"] for t in terms.values()])[:-1])
    g, lookahead = terms["contact_goals"], meta["observation"]["lookahead_steps"]
    padded = np.vstack([chain.targets, np.zeros((lookahead + 1, 6))])
    for k in range(len(steps) - 1):
        t = steps[k]  # the observation before step k was taken at song step t
        if 0 <= t < chain.num_steps - lookahead:
            window = obs[k, g["start"] : g["start"] + g["size"]].numpy().reshape(lookahead + 1, 6)
            np.testing.assert_array_equal(window, padded[t : t + lookahead + 1])
    d = terms["drum_positions"]
    np.testing.assert_allclose(
        obs[:, d["start"] : d["start"] + d["size"]],
        np.tile(meta["observation"]["drum_positions_value"], (len(obs), 1)),
        atol=1e-6,
    )
    np.testing.assert_allclose(obs[0].numpy(), meta["observation"]["initial_observation"], atol=1e-6)
    la = terms["last_action"]
    np.testing.assert_allclose(obs[1:, la["start"] : la["start"] + la["size"]].numpy(), expected[:-1], atol=1e-6)

    assert meta["joints"]["names"] == list(ACTUATED_JOINTS)
    assert meta["joints"]["kp"][0] == 100.0 and meta["joints"]["kd"][0] == 2.0  # the paper's waist gains
    assert meta["action"]["scale"] == cfg.task.action_scale and meta["control"]["rate_hz"] == 50.0
    assert meta["run"]["iteration"] == 1 and meta["run"]["checkpoint"] == "model_1.pt"
    assert PlannerParams.from_dict(meta["run"]["planner"]) == cfg.task.planner  # the planner it was trained with
    assert "residual" not in meta


@pytest.mark.slow
@pytest.mark.parametrize("lead", [0, 2])
def test_export_of_a_residual_run_says_the_output_is_a_correction(run, tmp_path, capsys, lead):
    from robot_drummer.atomic import write_json
    from robot_drummer.runs import make_actor, new_run_config

    cfg, chain = load_run(run)
    res = tmp_path / "residual"
    res.mkdir()
    rcfg = new_run_config(cfg.song, cfg.task.replace(guidance="residual", plan_lead=lead))
    write_json(res / "run.json", rcfg.to_json())
    shutil.copy(run / "chain.npz", res / "chain.npz")
    # planner_targets: a_planner(t), a_planner(t+1); with a lead, last_action shows its action too.
    obs_dim = 225 + 30 + (1 if lead else 0)
    actor = make_actor(rcfg.ppo, obs_dim, rcfg.task.action_dim)
    torch.save({"actor_state_dict": actor.state_dict(), "iter": 0}, res / "model_0.pt")

    assert main(["export", str(res)]) == 0, capsys.readouterr().err
    meta = json.loads((res / "policy.json").read_text())
    assert meta["action"]["output_is"].startswith("a correction")
    r = meta["residual"]
    assert r["residual_scale"] == rcfg.task.residual_scale and "clip(a_policy" in r["formula"]
    assert r["plan_lead"] == lead and meta["onnx"]["output"]["shape"] == ["batch", 15 + (1 if lead else 0)]
    assert meta["observation"]["terms"][-1] == {
        **meta["observation"]["terms"][-1],
        "name": "planner_targets",
        "size": 30,
    }
    plan = np.asarray(r["planner_actions"])
    assert plan.shape[1] == 15 and len(plan) > chain.num_steps
    # The planner inputs of the first observation are the table's rows of its step (and the next).
    p = meta["observation"]["terms"][-1]
    first = np.asarray(meta["observation"]["initial_observation"])[p["start"] : p["start"] + 30]
    np.testing.assert_allclose(first, plan[:2].reshape(-1), atol=1e-5)
    onnx_run = ort.InferenceSession(str(res / "policy.onnx"), providers=["CPUExecutionProvider"])
    x = np.asarray([meta["observation"]["initial_observation"]], dtype=np.float32)
    with torch.no_grad():
        want = actor(TensorDict({"actor": torch.from_numpy(x)}, batch_size=[1])).numpy()
    got = onnx_run.run(None, {INPUT_NAME: x})[0]
    assert got.shape == (1, rcfg.task.action_dim) and np.abs(got - want).max() <= 1e-5


def test_export_bad_input_one_line_exit_2_no_files(run, tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    empty_run = tmp_path / "no-ckpt"
    empty_run.mkdir()
    shutil.copy(run / "run.json", empty_run)
    shutil.copy(run / "chain.npz", empty_run)
    before = {p.name for p in run.iterdir()}
    cases = [
        ([str(tmp_path)], "not a Robot Drummer run directory"),
        ([str(empty_run)], "no checkpoint"),
        ([str(run), "--checkpoint", "7"], "no such checkpoint"),
        ([str(run), "--onnx", str(tmp_path / "afile" / "p.onnx")], "does not exist"),
        ([str(run), "--onnx", str(tmp_path / "missing" / "p.onnx")], "does not exist"),
        ([str(run), "--onnx", str(tmp_path)], "is a directory"),
    ]
    for argv, fragment in cases:
        rc = main(["export", *argv])
        err = capsys.readouterr().err
        assert rc == 2, argv
        assert len(err.strip().splitlines()) == 1 and fragment in err, (argv, err)
    assert {p.name for p in run.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "no-ckpt"]
    assert sorted(p.name for p in empty_run.iterdir()) == ["chain.npz", "run.json"]


@pytest.mark.slow
def test_the_deployment_doc_example_runs(run, tmp_path, capsys):
    """docs/deployment.md's stand-alone snippet (numpy + onnxruntime only) runs on a fresh export."""
    assert main(["export", str(run), "--onnx", str(tmp_path / "policy.onnx")]) == 0
    doc = (Path(__file__).resolve().parents[1] / "docs" / "deployment.md").read_text()
    code = doc.split("<!-- example: onnx")[1].split("```python\n")[1].split("```")[0]
    exec(compile(code.replace("runs/rock/", f"{tmp_path}/"), "deployment.md", "exec"), {})
    out = capsys.readouterr().out
    assert "action [" in out and "torque [" in out
