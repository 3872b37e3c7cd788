"""Export a trained run's policy as ONNX, with a metadata JSON a controller outside Python can use.

``robot-drummer export RUN_DIR`` writes ``RUN_DIR/policy.onnx`` and
``RUN_DIR/policy.json`` (``--onnx OUT`` → ``OUT`` and ``OUT`` with ``.json``):

* the ONNX graph is rsl_rl's exportable actor (``MLPModel.as_onnx()``, what
  mjlab's runner exports): the empirical observation normalizer, the MLP and
  the Gaussian head's mean — the deterministic action. Opset
  :data:`ONNX_OPSET`, one input ``obs`` ``float32 [batch, D]`` (raw, not
  normalized), one output ``actions`` ``float32 [batch, A]`` (A = TaskOptions.action_dim: 15, one more
  with a plan lead); the batch axis is dynamic. The legacy TorchScript exporter (``dynamo=False``) is used, as
  mjlab's ``export_policy_to_onnx`` does.
* the metadata (also attached to the ONNX file's ``metadata_props`` with
  mjlab's ``attach_metadata_to_onnx``, under mjlab's key names) says how to
  build the observation, term by term, and what to do with the action:
  joint order, default pose q0, rest pose, action scale β, control rate, PD
  gains, effort limits; for ``--guidance residual`` runs the output is a
  correction, a = a_planner + s·clip(a_policy, −1, 1), and the observation
  needs the planner's actions (the run's planner table is included).

Writes are atomic: both files are written under temporary names and renamed
at the end, so a failed export leaves no partial file. See docs/deployment.md.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from robot_drummer import __version__
from robot_drummer.atomic import write_json
from robot_drummer.errors import UsageError

if TYPE_CHECKING:  # the simulator stack loads only once the run is known to be good
    from robot_drummer.mdp.layout import LayoutPlan

ONNX_OPSET = 18
INPUT_NAME = "obs"
OUTPUT_NAME = "actions"
# 2: a residual run's plan_lead and plan_lead_formula (the output has one more column with a plan lead), and
#    with observe_tracking its planner_joint_positions.
METADATA_FORMAT = 2
DEFAULT_NAME = "policy.onnx"


class ExportError(UsageError, ValueError):
    """A run, checkpoint or output path that cannot be exported (one line, for the CLI)."""


@dataclass
class ExportResult:
    onnx: Path
    metadata: Path
    checkpoint: Path
    obs_dim: int
    action_dim: int


def observation_layout(task) -> list[dict]:
    """The actor observation term by term: name, start, size, meaning (the env config's order;
    the meanings are the term table's, in the robot frame: pelvis origin, world axes)."""
    from robot_drummer.mdp.terms import TERMS

    layout, start = [], 0
    for name in TERMS.observation_terms(task):
        row = TERMS.observation(name)
        layout.append(
            {"name": name, "start": start, "size": row.width(task), "frames": row.frames(task), "meaning": row.doc}
        )
        start += row.width(task)
    return layout


def resolve_checkpoint(run_dir: Path, checkpoint: str | None) -> Path:
    """:func:`robot_drummer.runs.resolve_checkpoint`, failing with an ExportError."""
    from robot_drummer.runs import resolve_checkpoint as resolve

    try:
        return resolve(run_dir, checkpoint)
    except FileNotFoundError as exc:
        raise ExportError(exc.problem, exc.setting) if isinstance(exc, UsageError) else ExportError(str(exc)) from None


def _check_output(out: Path) -> None:
    if out.is_dir():
        raise ExportError(f"{out}: is a directory", "onnx")
    parent = out.parent
    if not parent.is_dir():
        raise ExportError(f"{out}: folder {parent} does not exist", "onnx")
    if not os.access(parent, os.W_OK):
        raise ExportError(f"{out}: folder {parent} is not writable", "onnx")
    if out.with_suffix(".json") == out:
        raise ExportError(f"{out}: the metadata would overwrite the model (use a .onnx name)", "onnx")


def export_policy(
    run_dir: str | Path, onnx_path: str | Path | None = None, checkpoint: str | None = None, progress: bool = False
):
    """Export a run's actor (with its normalizer) as ONNX plus ``<name>.json`` metadata; returns ExportResult.

    ``progress``: a bar while a residual run's plan is computed (minutes on a long song, cold cache).

    Raises ExportError (one line) for a path that is not a run, no/unknown checkpoint, an unwritable output.
    """
    run_dir = Path(run_dir)
    out = Path(onnx_path) if onnx_path else run_dir / DEFAULT_NAME
    if not (run_dir / "run.json").is_file() or not (run_dir / "chain.npz").is_file():  # before the simulator loads
        raise ExportError(f"{run_dir}: not a Robot Drummer run directory (no run.json/chain.npz)")
    import torch

    from robot_drummer.runs import load_actor, load_run, make_env

    try:
        cfg, chain = load_run(run_dir)
    except (FileNotFoundError, ValueError) as exc:
        raise ExportError(str(exc)) from None
    ckpt = resolve_checkpoint(run_dir, checkpoint)
    _check_output(out)
    meta_path = out.with_suffix(".json")

    from robot_drummer.mdp.episode import plan_for_env
    from robot_drummer.native.env import NativePlayEnv

    plan = plan_for_env(
        chain, cfg.task, play=True, progress=progress
    )  # residual runs: the table the policy corrects (else None)
    env = cast(
        "NativePlayEnv", make_env(chain, cfg.task, play=True, plan=plan, backend="native", num_envs=1, nthread=1)
    )
    try:
        obs0 = env.reset()["actor"][0]
        model = env.model
        forcerange = model.actuator_forcerange[env.sim.act].tolist()
        q_rest = env.sim.q_rest.tolist()
    finally:
        env.close()
    obs_dim = int(obs0.shape[-1])
    layout = observation_layout(cfg.task)
    if sum(t["size"] for t in layout) != obs_dim:
        raise ExportError(f"observation layout ({sum(t['size'] for t in layout)}) ≠ observation size {obs_dim}")
    try:
        actor, _ = load_actor(run_dir, obs_dim, "cpu", ckpt)
        state = torch.load(ckpt, map_location="cpu", weights_only=False)
    except (RuntimeError, KeyError, EOFError, OSError) as exc:  # wrong shapes, truncated or foreign file
        raise ExportError(f"{ckpt}: not a checkpoint of this run ({str(exc).splitlines()[0]})") from None
    bad = [n for n, p in actor.state_dict().items() if p.is_floating_point() and not torch.isfinite(p).all()]
    if bad:
        raise ExportError(f"{ckpt}: non-finite parameters ({', '.join(bad[:3])}); export an earlier checkpoint")
    meta = metadata(cfg, plan, layout, obs0.numpy(), q_rest, forcerange, ckpt, int(state.get("iter", -1)), out)

    tmp_onnx = out.with_name(f".{out.name}.tmp")
    tmp_meta = meta_path.with_name(f".{meta_path.name}.tmp")
    try:
        _write_onnx(actor, tmp_onnx, meta)
        write_json(tmp_meta, meta)
        os.replace(tmp_meta, meta_path)
        os.replace(tmp_onnx, out)
    except OSError as exc:
        raise ExportError(f"{out}: cannot write ({exc.strerror or exc})", "onnx") from None
    finally:
        tmp_onnx.unlink(missing_ok=True)
        tmp_meta.unlink(missing_ok=True)
    return ExportResult(out, meta_path, ckpt, obs_dim, cfg.task.action_dim)


def _write_onnx(actor, path: Path, meta: dict) -> None:
    import torch
    from mjlab.rl.exporter_utils import attach_metadata_to_onnx

    model = actor.as_onnx(verbose=False).to("cpu").eval()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the legacy exporter's deprecation notice (mjlab uses it on purpose)
        torch.onnx.export(
            model,
            model.get_dummy_inputs(),
            str(path),
            export_params=True,
            opset_version=ONNX_OPSET,
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}},
            dynamo=False,
        )
    # mjlab's key names (as its velocity/tracking exports), plus the whole metadata as JSON.
    act = meta["action"]
    attach_metadata_to_onnx(
        str(path),
        {
            "run_path": meta["run"]["run_dir"],
            "joint_names": list(meta["joints"]["names"]),
            "joint_stiffness": list(meta["joints"]["kp"]),
            "joint_damping": list(meta["joints"]["kd"]),
            "default_joint_pos": list(meta["joints"]["default_pose"]),
            "observation_names": [t["name"] for t in meta["observation"]["terms"]],
            "action_scale": act["scale"],
            "robot_drummer_metadata": _json(meta),
        },
    )


def _json(d: dict) -> str:
    import json

    return json.dumps(d, separators=(",", ":"), default=float)


def metadata(
    cfg,
    plan: LayoutPlan | None,
    layout,
    obs0: np.ndarray,
    q_rest,
    forcerange,
    ckpt: Path,
    iteration: int,
    out: Path,
) -> dict:
    """The metadata JSON of an export (see docs/deployment.md for every field); ``plan``: the residual's
    :class:`~robot_drummer.tasks.drumming.song_layout.LayoutPlan` (None without guidance)."""
    from robot_drummer.mdp.terms import lookahead_steps
    from robot_drummer.music.kit import DRUMS
    from robot_drummer.sim.robot import ACTUATED_JOINTS

    task = cfg.task
    joints = list(ACTUATED_JOINTS)
    gains = [task.drummer.gains.for_joint(j) for j in joints]
    drums = next(t for t in layout if t["name"] == "drum_positions")
    residual = task.guidance == "residual"
    meta: dict = {
        "format": "robot-drummer-onnx-policy",
        "format_version": METADATA_FORMAT,
        "package_version": __version__,
        "onnx": {
            "file": out.name,
            "opset": ONNX_OPSET,
            "input": {"name": INPUT_NAME, "dtype": "float32", "shape": ["batch", int(obs0.shape[-1])]},
            "output": {"name": OUTPUT_NAME, "dtype": "float32", "shape": ["batch", task.action_dim]},
            "contains": "observation normalizer (running mean/std of training) → MLP → mean action (deterministic)",
        },
        "run": {
            "run_dir": str(ckpt.parent),
            "checkpoint": ckpt.name,
            "iteration": iteration,
            "song": cfg.song,
            "guidance": task.guidance,
            "observation_variant": task.observation,
            "planner": task.planner.to_dict(),  # the planner drummer the run was trained with (PlannerParams)
        },
        "control": {
            "rate_hz": task.fps,
            "physics_dt_s": task.physics_dt,
            "decimation": task.decimation,
            "hold": "the PD targets of one action are held for the whole control step (zero-order hold)",
        },
        "joints": {
            "names": joints,
            "default_pose": [task.drummer.default_pose[j] for j in joints],
            "rest_pose": list(q_rest),
            "kp": [g[0] for g in gains],
            "kd": [g[1] for g in gains],
            "effort_limit": [abs(hi) for _, hi in forcerange],
            "units": "rad, N·m/rad, N·m·s/rad, N·m",
        },
        "action": {
            "scale": task.action_scale,
            "pd_target": "q_d = default_pose + scale · a  (per joint, joint order)",
            "torque": "τ = kp·(q_d − q) − kd·q̇, clipped to ±effort_limit",
            "output_is": "a correction of the planner's action" if residual else "the action a itself",
        },
        "observation": {
            "size": int(obs0.shape[-1]),
            "terms": layout,
            "drums": list(DRUMS),
            "sticks": ["left", "right"],
            "lookahead_steps": lookahead_steps(task),
            "drum_positions_value": obs0[drums["start"] : drums["start"] + drums["size"]].tolist(),
            "initial_observation": obs0.tolist(),
        },
    }
    if residual:
        assert plan is not None, "a residual run's export needs its plan"
        meta["residual"] = {
            "formula": "a = a_planner(t) + residual_scale · clip(a_policy, −1, 1); then q_d = default_pose + scale · a",
            "residual_scale": task.residual_scale,
            "plan_lead": task.plan_lead,
            "plan_lead_formula": "with plan_lead K > 0 the output's last column l is a lead λ = K·clip(l, 0, 1) "
            "control steps, and a_planner is interpolated linearly at song step t + λ",
            "planner_inputs": "observation term planner_targets = [a_planner(t), a_planner(t+1)] (with a history: "
            "of each of the last K + 1 steps, oldest first); the last_action term is the policy's own output a_policy",
            "planner_actions_start_step": int(plan.start_step),
            "planner_actions": np.asarray(plan.actions()).round(6).tolist(),
            "planner_actions_note": "row k is a_planner at song step start_step + k; steps outside use the first "
            "or last row",
        }
        if task.observe_tracking:  # the plan_tracking term reads the planner's performance
            meta["residual"]["planner_joint_positions"] = np.asarray(plan.states()[0]).round(6).tolist()
            meta["residual"]["planner_joint_positions_note"] = (
                "row k: the planner's joint positions at the start of song step start_step + k (plan_tracking); "
                "steps outside use the first or last row"
            )
    return meta
