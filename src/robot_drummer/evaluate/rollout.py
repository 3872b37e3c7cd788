"""Full-song rollouts: a policy plays the whole song in N parallel envs, every hit logged.

The play env is the training env with one segment covering the whole song and
no music state initialization: every rollout starts ``lead_in_steps`` before
the first contact step in the rest pose and runs through every segment
boundary to the last contact step plus the tail. Policies see only
proprioception, positions and the lookahead window, so a policy trained on
segments can play the song end to end.

Two backends step the same env config: ``native`` (plain MuJoCo C on a thread
pool, :mod:`robot_drummer.native`; the default on a CPU) and ``mjlab``
(MuJoCo Warp, the training engine and the reference; the default on CUDA).

Policies: a trained run (mean action by default, ``stochastic=True`` samples)
or a baseline of :mod:`robot_drummer.tasks.drumming.baselines`: the planner
drummer, ``zero`` (hold the default pose) or ``random`` (uniform actions in [-1, 1]).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from tensordict import TensorDict

from robot_drummer.errors import UsageError
from robot_drummer.functional.velocity import PEDAL_CURVE, force_to_velocity
from robot_drummer.mdp.episode import plan_for_env
from robot_drummer.mdp.layout import LayoutPlan
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.feet import FeetPart
from robot_drummer.music.kit import DRUMS, PEDAL_FOOT, PEDALS
from robot_drummer.options.evaluate import BASELINES, Backend, check_backend, default_backend
from robot_drummer.options.perturb import Perturbation
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.feet import FeetPlan, plan_feet
from robot_drummer.planner.plan import Planner
from robot_drummer.runs import load_actor, load_run, make_env, quiet, resolve_checkpoint
from robot_drummer.sim.names import HIT_SENSOR, KIT, PEDAL_SENSOR, ROBOT
from robot_drummer.sim.pedals import hihat_closed
from robot_drummer.sim.pedals import joint_name as pedal_joint_name
from robot_drummer.sim.robot import LEG_JOINTS
from robot_drummer.tasks.drumming.baselines import baseline_policy
from robot_drummer.tasks.drumming.mdp.commands import SONG_COMMAND

STICK_NAMES = ("left", "right")
# Who plays each pedal of the full kit.
PEDAL_LIMBS = {pedal: f"{side} foot" for pedal, side in PEDAL_FOOT.items()}


@dataclass
class PedalRecord:
    """What the feet did in N rollouts on the full kit (R rollouts, S recorded steps, PEDALS order).

    Attributes:
        feet: what they were asked to play.
        hits / force / substep: ``[R, S, 2]`` onsets, peak force (N), onset substep (-1: none) per pedal.
        hihat_closed: ``[R, S]`` bool, the hi-hat closed after each step.
        plan: the feet planner's summary (its late starts), or None when no planner moved the legs.
    """

    feet: FeetPart
    hits: np.ndarray
    force: np.ndarray
    substep: np.ndarray
    hihat_closed: np.ndarray
    plan: dict | None = None


@dataclass
class Rollouts:
    """What N rollouts of one song recorded (R = rollouts, S = recorded steps).

    Attributes:
        chain: the song's chain (targets).
        steps: ``[S]`` song control step of each recorded env step (may start < 0).
        hits: ``[R, S, 2, 6]`` bool, stick × drum struck in that step.
        force: ``[R, S, 2, 6]`` peak normal force (N).
        substep: ``[R, S, 2, 6]`` physics substep of the onset (-1 if none).
        qpos: ``[S, nq]`` joint positions of rollout 0 after each step (for video).
        decimation: physics substeps per control step.
        policy: a description of the policy.
        backend: the simulator that played (native or mjlab).
        planner: with the planner policy, what it chose: ``{"timing", "params", "assignment", "waist_damping",
            "strikes", "skipped", "dropped", "reach_f1", "rushed", "left_out"}`` (its table; its PlannerParams;
            the index into ``PlannerParams.assignments`` and the waist feedback it kept; strikes it plays;
            loud strikes too soon after their stick's last for the top lift; strikes its
            stick assignment left out because no stick has time for them; drums dropped from steps
            asking for more than two; the best F1 its stroke times allow two sticks; the left-out cells).
    """

    chain: ContactChain
    steps: np.ndarray
    hits: np.ndarray
    force: np.ndarray
    substep: np.ndarray
    qpos: np.ndarray
    decimation: int
    policy: str
    mj_model: object = None  # the compiled scene, for rendering
    backend: str = "mjlab"
    planner: dict | None = None
    pedals: PedalRecord | None = None  # the full kit's feet (None on the paper's kit)

    @property
    def num_rollouts(self) -> int:
        return int(self.hits.shape[0])

    def executed(self, r: int) -> np.ndarray:
        """``[T, 6]`` drums hit (by either stick) in each song step of rollout r."""
        return self._song_rows(self.hits[r].any(axis=1), False)

    def velocities(self, r: int) -> np.ndarray:
        """``[T, 6]`` MIDI velocity of each drum's hit in each song step of rollout r (0: no hit; a drum
        struck by both sticks in one step plays its harder strike)."""
        force = np.where(self.hits[r], self.force[r], 0.0).max(axis=1)  # [S, 6]
        played = force_to_velocity(force, np.broadcast_to(np.arange(len(DRUMS)), force.shape))
        return self._song_rows(np.where(self.hits[r].any(axis=1), played, 0).astype(np.int64))

    def _song_rows(self, values: np.ndarray, fill=0) -> np.ndarray:
        """``[T, ...]`` per song step of per-recorded-step ``values [S, ...]`` (steps outside the song dropped)."""
        t = self.chain.num_steps
        out = np.full((t, *values.shape[1:]), fill, dtype=values.dtype)
        inside = (self.steps >= 0) & (self.steps < t)
        out[self.steps[inside]] = values[inside]
        return out

    def executed_pedals(self, r: int) -> np.ndarray:
        """``[T, 2]`` pedals struck (kick, hi-hat chick) in each song step of rollout r (full kit)."""
        assert self.pedals is not None
        return self._song_rows(self.pedals.hits[r], False)

    def pedal_velocities(self, r: int) -> np.ndarray:
        """``[T, 2]`` MIDI velocity of each pedal's strike in each song step of rollout r (0: none)."""
        assert self.pedals is not None
        p = self.pedals
        played = force_to_velocity(p.force[r], np.broadcast_to(np.arange(len(PEDALS)), p.force[r].shape), PEDAL_CURVE)
        return self._song_rows(np.where(p.hits[r], played, 0))

    def hihat_closed(self, r: int) -> np.ndarray:
        """``[T]`` bool: the hi-hat was closed in each song step of rollout r (full kit)."""
        assert self.pedals is not None
        return self._song_rows(self.pedals.hihat_closed[r], False)

    def whole_kit(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """(targets, executed), each ``[T, 8]`` over DRUMS + PEDALS: the full kit's paper metric's input."""
        assert self.pedals is not None
        targets = np.concatenate([self.chain.targets, self.pedals.feet.chain.targets], axis=1) > 0
        return targets, np.concatenate([self.executed(r), self.executed_pedals(r)], axis=1)

    def hit_log(self, r: int) -> list[dict]:
        """Every executed hit and every missed target of rollout r, in time order (rows of :class:`HitRows`)."""
        rows = HitRows.of(self.chain)
        log, hit_cells = [], set()
        for k, s in enumerate(self.steps):
            closed = None if self.pedals is None else bool(self.pedals.hihat_closed[r, k])  # the full kit's
            for stick in range(2):
                for d in np.flatnonzero(self.hits[r, k, stick]):
                    hit_cells.add((int(s), int(d)))
                    onset = self.substep[r, k, stick, d] / self.decimation
                    log.append(rows.row(s, d, STICK_NAMES[stick], self.force[r, k, stick, d], onset, closed))
        log += rows.missed(hit_cells)
        if self.pedals is not None:
            log += self._pedal_log(r)
        log.sort(key=lambda e: (e["time_s"], e["drum"]))
        return log

    def _pedal_log(self, r: int) -> list[dict]:
        """The hit log's entries of the pedals (drum: kick / hihat_pedal; stick: the foot)."""
        assert self.pedals is not None
        p = self.pedals
        rows = HitRows.of(p.feet.chain)
        log, hit_cells = [], set()
        for k, s in enumerate(self.steps):
            for d in np.flatnonzero(p.hits[r, k]):
                hit_cells.add((int(s), int(d)))
                log.append(
                    rows.row(s, d, PEDAL_LIMBS[PEDALS[d]], p.force[r, k, d], p.substep[r, k, d] / self.decimation)
                )
        return log + rows.missed(hit_cells)


@dataclass(frozen=True)
class HitRows:
    """Builds the rows of the hit log (``hits.json``; the live viewer's hits) against a chain's targets.

    The chain's columns are its ``drum_names``: the stick drums (DRUMS), the pedals (PEDALS) or both
    (the whole kit, :func:`~robot_drummer.music.song.whole_kit_chain`).
    """

    names: tuple[str, ...]
    targets: np.ndarray  # [T, D] bool
    wanted: np.ndarray  # [T, D] the targets' MIDI velocities
    fps: float

    @classmethod
    def of(cls, chain: ContactChain) -> HitRows:
        return cls(chain.drum_names, chain.targets > 0, chain.dense_velocities, chain.fps)

    def row(
        self,
        step: int,
        column: int,
        player: str | None,
        force: float = 0.0,
        onset: float = 0.0,
        hihat_closed: bool | None = None,
    ) -> dict:
        """The row of a strike of column ``column`` in song step ``step`` (it may lie outside the song) by
        ``player`` (a stick: "left", "right"; a foot: "left foot", "right foot"; None: a missed target)
        with peak force ``force`` (N), ``onset`` the fraction of the step before its onset substep.

        The row: time (s), step, drum, stick (the player), peak force, MIDI velocity
        (:mod:`robot_drummer.functional.velocity`; None for a miss and for a pedal's strike outside the
        song), the target's MIDI velocity (None for a wrong hit) and result (correct, wrong, missed);
        with ``hihat_closed`` (the full kit's pedal state), a hi-hat hit's ``articulation`` (closed, open).
        """
        name = self.names[column]
        inside = 0 <= step < len(self.targets)
        target = inside and bool(self.targets[step, column])
        velocity = None
        if player is not None and name in PEDALS:
            velocity = int(force_to_velocity(force, PEDALS.index(name), PEDAL_CURVE)) if inside else None
        elif player is not None:
            velocity = int(force_to_velocity(force, DRUMS.index(name)))
        row = {
            "time_s": round(float((step + onset) / self.fps), 4),
            "step": int(step),
            "drum": name,
            "stick": player,
            "force_n": round(float(force), 2),
            "velocity": velocity,
            "target_velocity": int(self.wanted[step, column]) if target else None,
            "result": "missed" if player is None else "correct" if target else "wrong",
        }
        if hihat_closed is not None and name == "hihat" and player is not None:
            row["articulation"] = "closed" if hihat_closed else "open"
        return row

    def missed(self, hit_cells: set[tuple[int, int]]) -> list[dict]:
        """The rows of the target cells (step, column) not in ``hit_cells``."""
        return [
            self.row(s, d, None)
            for s, d in zip(*np.nonzero(self.targets), strict=True)
            if (int(s), int(d)) not in hit_cells
        ]


class PlayEnv(Protocol):
    """What a rollout needs of a backend (both backends implement it)."""

    num_envs: int
    backend: str  # "native" or "mjlab"
    start_step: int  # first song step of the episode (lead-in included)
    end_step: int  # last song step (tail included)

    @property
    def song_step(self) -> np.ndarray:
        """``[R]`` song step about to be played."""
        ...

    @property
    def mj_model(self) -> Any: ...

    def reset(self) -> TensorDict: ...
    def step(self, action: torch.Tensor) -> TensorDict: ...
    def step_hits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def step_feet(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None: ...
    def set_feet_plan(self, plan: FeetPlan | None) -> None: ...
    def joint_pos(self, r: int) -> np.ndarray: ...
    def close(self) -> None: ...


class MjlabPlayEnv:
    """The mjlab play env (MuJoCo Warp) behind the :class:`PlayEnv` interface."""

    backend = "mjlab"

    def __init__(
        self,
        chain: ContactChain,
        task: TaskOptions,
        num_rollouts: int,
        device: str = "cpu",
        seed: int = 0,
        plan: LayoutPlan | None = None,
    ):
        self.wrapped = make_env(chain, task, device, play=True, seed=seed, plan=plan, num_envs=num_rollouts)
        self.env = self.wrapped.unwrapped
        self.num_envs = num_rollouts
        self.mj_model = self.env.sim.mj_model
        self.song = self.env.command_manager.get_term(SONG_COMMAND)
        self.start_step = self.end_step = 0
        self.full_kit = task.full_kit
        self.feet_plan: FeetPlan | None = None
        if self.full_kit:
            robot, kit = self.env.scene[ROBOT], self.env.scene[KIT]
            self.leg_ids = torch.tensor(robot.find_joints(LEG_JOINTS, preserve_order=True)[0], device=device)
            self.leg_pose = torch.tensor([task.drummer.leg_pose[j] for j in LEG_JOINTS], device=device)
            self.hihat_id = kit.find_joints(pedal_joint_name("hihat_pedal"))[0][0]

    @property
    def song_step(self) -> np.ndarray:
        return self.song.step.cpu().numpy()

    def reset(self) -> TensorDict:
        with quiet():
            obs, _ = self.wrapped.reset()
        self.start_step, self.end_step = int(self.song.step[0]), int(self.song.end_step[0])
        return obs

    def step(self, action: torch.Tensor) -> TensorDict:
        if self.full_kit:  # the legs' targets: the feet plan's at this song step, else the leg pose
            legs = (
                self.leg_pose.expand(self.num_envs, -1)
                if self.feet_plan is None
                else torch.as_tensor(self.feet_plan.targets_at(self.song_step), dtype=torch.float32)
            )
            self.env.scene[ROBOT].set_joint_position_target(legs.to(self.env.device), joint_ids=self.leg_ids)
        with quiet():
            obs, _, _, _ = self.wrapped.step(action.to(self.env.device))
        return obs

    def step_hits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = self.env.scene[HIT_SENSOR].data
        return d.hits.cpu().numpy(), d.peak_force.cpu().numpy(), d.onset_substep.cpu().numpy()

    def step_feet(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        if not self.full_kit:
            return None
        d = self.env.scene[PEDAL_SENSOR].data
        closed = hihat_closed(self.env.scene[KIT].data.joint_pos[:, self.hihat_id].cpu().numpy())
        return d.hits[:, 0].cpu().numpy(), d.peak_force[:, 0].cpu().numpy(), d.onset_substep[:, 0].cpu().numpy(), closed

    def set_feet_plan(self, plan: FeetPlan | None) -> None:
        self.feet_plan = plan

    def joint_pos(self, r: int) -> np.ndarray:
        return self.env.scene[ROBOT].data.joint_pos[r].cpu().numpy().copy()

    def close(self) -> None:
        self.wrapped.close()


def make_play_env(
    chain: ContactChain,
    task: TaskOptions,
    num_rollouts: int,
    backend: Backend,
    device: str = "cpu",
    seed: int = 0,
    progress: bool = False,
    perturbation: Perturbation | None = None,
    worlds: Sequence[Perturbation] | None = None,
) -> PlayEnv:
    """The play env of a song on a backend; ``progress``: a bar while the planner's plan (residual
    guidance) is computed, which can take minutes on a long song with a cold cache. ``perturbation``:
    a perturbed world (the native backend's), seeded by ``seed``; ``worlds``: instead, rollout r in
    ``worlds[r % W]`` (native), each seeded by ``seed``."""
    check_backend(backend, device)
    if backend != "native" and (worlds or (perturbation is not None and not perturbation.is_nominal())):
        raise UsageError("perturbed worlds are simulated on the native backend", "perturb")
    plan = plan_for_env(chain, task, play=True, progress=progress)  # None unless the env needs one
    if backend != "native":
        return MjlabPlayEnv(chain, task, num_rollouts, device, seed, plan=plan)
    return make_env(
        chain,
        task,
        play=True,
        seed=seed,
        plan=plan,
        backend="native",
        num_envs=num_rollouts,
        perturbation=perturbation,
        worlds=worlds,
    )


def rollout(
    chain: ContactChain,
    task: TaskOptions,
    policy: str | Callable,
    num_rollouts: int = 20,
    device: str = "cpu",
    seed: int = 0,
    backend: Backend | None = None,
    env: PlayEnv | None = None,
    progress: bool = False,
    perturbation: Perturbation | None = None,
    feet: FeetPart | None = None,
) -> Rollouts:
    """Play the whole song ``num_rollouts`` times in parallel.

    ``policy`` is "zero", "random", "planner" or a callable ``obs TensorDict -> actions [N, 15]``.
    ``backend`` defaults to :func:`default_backend` of the device; an ``env`` given is used as is.
    ``perturbation``: play in a perturbed world (:mod:`robot_drummer.options.perturb`; native backend).
    ``feet``: on the full kit (``task.drum_kit``), what the feet play (the song's :class:`FeetPart`): the
    planner's feet play it (:mod:`robot_drummer.planner.feet`); with any other policy the legs hold their pose.
    """
    if num_rollouts < 1:
        raise ValueError("num_rollouts must be >= 1")
    if task.full_kit != (feet is not None):
        raise ValueError("the full kit needs the song's feet part, the paper's kit none")
    if feet is not None and not (feet.chain.num_steps == len(feet.hihat_open) == chain.num_steps):
        raise ValueError("the feet part must span the song's control steps (Song.feet of the same song)")
    if isinstance(policy, str) and policy not in BASELINES:
        raise ValueError(f"policy must be a callable or one of {BASELINES}, got {policy!r}")
    backend = backend or default_backend(device)
    own_env = env is None
    if env is None:
        env = make_play_env(chain, task, num_rollouts, backend, device, seed, progress, perturbation)
    gen = torch.Generator(device="cpu").manual_seed(seed)
    name = policy if isinstance(policy, str) else getattr(policy, "description", "policy")
    threads = torch.get_num_threads()
    if backend == "native":
        # Tiny batches: torch's intra-op threads only contend with MuJoCo's rollout pool.
        torch.set_num_threads(1)
    try:
        with torch.inference_mode():
            obs = env.reset()
            act, plan = (
                baseline_policy(policy, chain, task, env, gen, progress) if isinstance(policy, str) else (policy, None)
            )
            feet_plan = None
            if feet is not None and policy == "planner":
                feet_plan = plan_feet(task.planner_cfg(), feet, chain, env.start_step, env.end_step)
            env.set_feet_plan(feet_plan)
            ro = _play(env, obs, act, chain, task, name, progress, feet)
            if ro.pedals is not None and feet_plan is not None:
                ro.pedals.plan = {"late": feet_plan.late}
    finally:
        torch.set_num_threads(threads)
        if own_env:
            env.close()
    ro.backend = env.backend
    ro.planner = None if plan is None else planner_summary(plan)
    return ro


def planner_summary(plan: Planner) -> dict:
    """What the planner policy chose, as :attr:`Rollouts.planner` records it."""
    a = plan.assignment
    return {
        "timing": plan.mode,
        "params": plan.task.params.to_dict(),  # the planner played (PlannerParams; timing "best" picks ``timing``)
        "assignment": plan.assignment_variant,  # index into PlannerParams.assignments
        "waist_damping": plan.waist_damping if plan.mode == "closed-loop" else None,
        "strikes": len(a.strikes),
        "skipped": len(a.skipped),
        "dropped": len(a.dropped),
        "reach_f1": plan.reach_f1(),  # the best F1 its stroke times allow two sticks
        "rushed": plan.rushed(),  # loud strikes a fast passage leaves no time for the top lift
        # Which (step, drum) cells, so that reports can tell these misses from the others.
        "left_out": [
            {"step": t, "drum": DRUMS[d], "why": why}
            for why, cells in (("skipped", a.skipped), ("dropped", a.dropped))
            for t, d in cells
        ],
    }


def _play(
    env: PlayEnv,
    obs: TensorDict,
    act: Callable,
    chain: ContactChain,
    opts: TaskOptions,
    name: str,
    progress: bool,
    feet_part: FeetPart | None = None,
) -> Rollouts:
    """One batch of rollouts from a fresh reset to the end of the song (``feet_part``: the full kit's)."""
    from tqdm import tqdm

    start, end = env.start_step, env.end_step
    rec_steps, hits, force, sub, qpos, feet = [], [], [], [], [], []
    for _ in tqdm(range(end - start + 1), desc="rollout", unit="step", disable=not progress, leave=False):
        rec_steps.append(int(env.song_step[0]))
        obs = env.step(act(obs))
        h, f, o = env.step_hits()
        hits.append(h.copy())
        force.append(f.copy())
        sub.append(o.copy())
        qpos.append(env.joint_pos(0))
        if (pedals := env.step_feet()) is not None:
            feet.append([x.copy() for x in pedals])
    record = None
    if feet and feet_part is not None:
        ph, pf, po, closed = (np.stack(x, axis=1) for x in zip(*feet, strict=True))
        record = PedalRecord(feet_part, ph, pf, po, closed)
    return Rollouts(
        chain=chain,
        steps=np.array(rec_steps),
        hits=np.stack(hits, axis=1),
        force=np.stack(force, axis=1),
        substep=np.stack(sub, axis=1),
        qpos=np.stack(qpos),
        decimation=opts.decimation,
        policy=name,
        mj_model=env.mj_model,
        pedals=record,
    )


def load_run_policy(run_dir: str | Path, device: str = "cpu", stochastic: bool = False, checkpoint: str | None = None):
    """(run config, chain, policy callable) of a trained run directory; the policy fits either backend.

    The actor is built at the first observation it sees (its size comes from the env).
    """
    run_dir = Path(run_dir)
    cfg, chain = load_run(run_dir)
    ckpt = resolve_checkpoint(run_dir, checkpoint)
    return cfg, chain, RunPolicy(run_dir, ckpt, device, stochastic)


class RunPolicy:
    """A trained run's actor as a rollout policy; built at the first observation (its size comes from the env)."""

    def __init__(self, run_dir: Path, checkpoint: Path, device: str = "cpu", stochastic: bool = False):
        self.run_dir, self.checkpoint, self.device, self.stochastic = run_dir, checkpoint, device, stochastic
        self.description = f"{run_dir.name}/{checkpoint.name}" + (" (stochastic)" if stochastic else "")
        self.model: Any = None

    def __call__(self, obs: TensorDict) -> torch.Tensor:
        if self.model is None:
            self.model, _ = load_actor(self.run_dir, obs["actor"].shape[-1], self.device, self.checkpoint)
        return self.model(obs.to(self.device), stochastic_output=self.stochastic)
