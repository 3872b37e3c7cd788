"""The drumming env on plain MuJoCo: training (``train --backend native``) and play, one class.

:class:`NativeTrainEnv` is the MDP ``make_drumming_env_cfg(chains, task, play, plan)`` configures
for mjlab, step for step, on :class:`~robot_drummer.native.sim.NativeSim` (the scene compiled from
the same MjSpec, stepped by ``mujoco.rollout`` on a persistent thread pool):

* the song state is the same :class:`~robot_drummer.mdp.song.SongTimeline`, set up from the same
  :func:`~robot_drummer.mdp.episode.song_cfg`: temporal decomposition, music state
  initialization, planner state initialization, per-song training score;
* actions: q_d = β·a + q0, or the residual on the planner's action, through one latency buffer
  (each world's action latency);
* rewards and observations: the rows of the term table (:mod:`robot_drummer.mdp.terms`), computed
  on this env's :class:`~robot_drummer.native.view.NativeView` by the same functions the mjlab terms
  call; rewards from the quantities mjlab's reward manager reads (the stick tips and ``qacc`` before
  the last substep: mjlab computes rewards before its end-of-step ``forward()``), observations of
  the state after the step; a reward of weight 0 is not computed;
* training: termination when the segment and its tail are played, done envs reset in the step (rest
  pose or the planner's state, a new start), as mjlab's auto-reset; with ``task.randomize`` > 0 each
  episode in a world of the pool :func:`~robot_drummer.options.perturb.draw_worlds` draws (mjlab's
  event draws the same): its motors, damping, kit and sticks in its own model, its action latency and
  observation noise here.

``play=True`` (:class:`NativePlayEnv`): R rollouts of one whole song from rest in one world (a
perturbation of the nominal one, or the nominal one; or rollout r in world r mod W of several, each
seeded as it would be alone), no rewards and no resets: what ``evaluate``,
``play``, ``view`` and ``export`` step. The interface of training is rsl_rl's
:class:`~rsl_rl.env.VecEnv` (the same runner, PPO config, logger, checkpoints and validation train
either backend). It runs on the CPU; the engine is MuJoCo C (float64) where mjlab's is MuJoCo Warp.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from robot_drummer.functional import mdp as F
from robot_drummer.functional.hits import HitState
from robot_drummer.mdp.episode import checked_plan, max_episode_steps, plan_for_env, song_cfg
from robot_drummer.mdp.layout import LayoutPlan
from robot_drummer.mdp.song import SongTimeline
from robot_drummer.mdp.terms import TERMS, TermTable
from robot_drummer.music.chain import ContactChain
from robot_drummer.native.sim import NativeSim
from robot_drummer.native.view import NativeView
from robot_drummer.options.perturb import Perturbation, draw_worlds
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.feet import FeetPlan
from robot_drummer.sim.names import ACTUATED_JOINTS


@dataclass
class NativeEnvCfg:
    """The env config rsl_rl's loggers store (W&B and Neptune call ``to_dict()``)."""

    task: TaskOptions
    backend: str = "native"

    def to_dict(self) -> dict:
        return {"backend": self.backend, "task": self.task.to_dict()}


class NativeTrainEnv(VecEnv):
    """``task.num_envs`` envs of ``chains`` in plain MuJoCo (see module docstring).

    Args:
        chains: the song(s) (several: one env over every song's segments; play: one song).
        task: the run's task options.
        plan: the planner data the options read (:func:`~robot_drummer.mdp.episode.plan_for_env`); None
            when they read none (play: computed here when residual guidance needs it).
        seed: seeds torch's and NumPy's generators (music state initialization), as mjlab's env does,
            the randomized worlds and the observation noise.
        nthread: threads of the MuJoCo rollout pool (default: all cores, at most the envs).
        play: whole-song rollouts from rest, no rewards, no resets (:class:`NativePlayEnv`).
        num_envs: the envs (default ``task.num_envs``; play: the rollouts).
        perturbation: play: the world (default: the nominal one), seeded by ``seed``.
        worlds: play, instead of ``perturbation``: rollout r plays in ``worlds[r % W]``, each seeded by ``seed``.
        progress: play: a progress bar while the plan is computed (minutes on a long song, cold cache).
        table: the term table (:data:`~robot_drummer.mdp.terms.TERMS`, the mjlab config's too).
    """

    backend = "native"

    def __init__(
        self,
        chains: ContactChain | Sequence[ContactChain],
        task: TaskOptions,
        plan: LayoutPlan | None = None,
        seed: int | None = None,
        nthread: int | None = None,
        play: bool = False,
        num_envs: int | None = None,
        perturbation: Perturbation | None = None,
        progress: bool = False,
        table: TermTable = TERMS,
        worlds: Sequence[Perturbation] | None = None,
    ):
        task.validate()
        chains = [chains] if isinstance(chains, ContactChain) else list(chains)
        if play and plan is None:
            plan = plan_for_env(chains, task, play=True, progress=progress)
        plan = checked_plan(task, plan, play)
        if seed is not None and not play:
            torch.manual_seed(seed)
            np.random.seed(seed)
        song, segments = song_cfg(chains, task, play, plan)
        n = self.num_envs = task.num_envs if num_envs is None else num_envs
        if n < 1:
            raise ValueError("an env needs at least one rollout")
        self.task, self.play, self.table, self.device = task, play, table, torch.device("cpu")
        self.song = SongTimeline()  # the song state (mjlab: the song command)
        self.song.setup_song(song, n, self.device)
        self._rng = np.random.default_rng(seed)  # the worlds and which env plays in which
        self._noise = torch.Generator().manual_seed(0 if seed is None else seed)
        self._rollout_noise: list[torch.Generator] | None = None  # a play env in several worlds: one per rollout
        if play:
            if worlds and (perturbation is not None or not worlds[0].is_nominal()):
                raise ValueError("a play env in several worlds plays the nominal one first, and no other perturbation")
            self.worlds = list(worlds) if worlds else [perturbation or Perturbation()]
            others = self.worlds[1:]
            self.sim = NativeSim(
                task, n, nthread, perturbation=self.worlds[0], seed=seed or 0, worlds=others,
                world_seeds=[seed or 0] * len(others),
            )  # fmt: skip
        else:
            self.worlds = draw_worlds(task.randomize, self._rng, task.randomize_latency) if task.randomize else []
            self.worlds = self.worlds or [Perturbation()]
            self.sim = NativeSim(task, n, nthread, reward_sensors=True, seed=seed or 0, worlds=self.worlds[1:])
        self.model, self.nthread, self.decimation = self.sim.model, self.sim.nthread, task.decimation
        self.latency = torch.tensor([w.action_latency for w in self.worlds])
        self.noise_std = torch.tensor([w.observation_noise for w in self.worlds], dtype=torch.float32)
        self.num_actions = task.action_dim
        # As mjlab: ceil(episode_length_s / step_dt), episode_length_s = steps / fps.
        self.max_episode_length_s = max_episode_steps(segments, task) / task.fps
        self.max_episode_length = math.ceil(self.max_episode_length_s / (task.physics_dt * task.decimation))
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        self.common_step_counter = 0
        self.cfg = NativeEnvCfg(task)
        self.terms = list(table.observation_terms(task))  # the observation's terms, in order
        rows = [table.observation(name) for name in self.terms]
        self.observation_rows = [(row, row.params(task)) for row in rows]  # params: read once, not per step
        # Terms that show their last K + 1 values (TaskOptions.history_steps): [N, K + 1, size], oldest first.
        self.history: dict[str, torch.Tensor | None] = {row.name: None for row in rows if row.frames(task) > 1}
        self.history_fresh = torch.ones(n, dtype=torch.bool)  # envs reset since the last push: backfilled
        self.rewards = [(row, w, p) for row, w, p in table.rewards_of(task) if w != 0.0 and not play]
        self.episode_sums = {row.name: torch.zeros(n) for row, _, _ in table.rewards_of(task)}

        self.scale = task.action_scale
        self.offset = torch.tensor([task.drummer.default_pose[j] for j in ACTUATED_JOINTS], dtype=torch.float64)
        self.residual = plan is not None and task.guidance == "residual"
        if self.residual:
            assert plan is not None
            self.plan = torch.tensor(np.asarray(plan.actions()), dtype=torch.float32)
            self.plan_start = plan.start_step
            self.residual_scale = task.residual_scale
            self.plan_lead = task.plan_lead
        self.action = torch.zeros(n, self.num_actions)
        self.prev_action = torch.zeros(n, self.num_actions)
        # The actions sent to the motors in the last steps (row k: k steps ago), for the action latency.
        self.sent = torch.zeros(int(self.latency.max()) + 1, n, len(ACTUATED_JOINTS))
        self.feet_plan: FeetPlan | None = None  # play on the full kit: the legs' targets (else: the leg pose)
        self.extras: dict = {"log": {}}
        self.step_rewards: dict[str, torch.Tensor] = {}
        self.reset()

    @property
    def unwrapped(self) -> NativeTrainEnv:
        return self

    # ---------------------------------------------------------------- resets
    def reset(self) -> tuple[TensorDict, dict]:
        """Every env at the start of a new episode (play: the song's, from rest); (observation, extras)."""
        self.extras = {"log": {}}
        ids = torch.arange(self.num_envs)
        self.reset_envs(ids)
        self.song.advance(ids)
        return self._observe(push=True), self.extras

    def reset_envs(self, ids: torch.Tensor, starts: torch.Tensor | None = None) -> None:
        """New episodes of the envs ``ids`` (starting at song steps ``starts``, default: sampled)."""
        log = self.extras["log"]
        for name, sums in self.episode_sums.items():
            log[f"Episode_Reward/{name}"] = sums[ids].mean() / self.max_episode_length_s
            sums[ids] = 0.0
        self.action[ids] = 0.0
        self.prev_action[ids] = 0.0
        song = self.song
        start = song.sample_starts(ids) if starts is None else starts
        song.begin_episodes(ids, start)
        state = song.start_state(start)
        idx = ids.numpy()
        if state is None:
            self.sim.reset(idx)
        else:
            self.sim.reset(idx, state[0].double().numpy(), state[1].double().numpy())
        if len(self.worlds) > 1:  # play: rollout r in world r mod W; training: a random world per episode
            which = idx % len(self.worlds) if self.play else self._rng.integers(0, len(self.worlds), len(idx))
            self.sim.set_worlds(idx, which)
        if self.play:  # until the first action arrives the motors get a = 0 (the default pose)
            self.sent[:, ids] = 0.0
        else:  # … hold the start pose
            self.sent[:, ids] = ((torch.from_numpy(self.sim.joint_pos[idx]) - self.offset) / self.scale).float()
        self.episode_length_buf[ids] = 0
        self.history_fresh[ids] = True

    # ----------------------------------------------------------------- step
    def planner_action(self, offset: int = 0) -> torch.Tensor:
        """The planner's action for song step t + offset (residual guidance). Shape: [N, 15]."""
        return F.plan_action(self.plan, self.plan_start, self.song.step + offset)

    def _simulate(self, actions: torch.Tensor) -> HitState:
        """Simulate one env step with the policy's ``actions [N, TaskOptions.action_dim]``; the step's hits."""
        a = actions.detach().to("cpu", torch.float32)
        if a.shape[-1] != self.num_actions:  # as mjlab's action manager
            raise ValueError(
                f"expected actions of width {self.num_actions} (TaskOptions.action_dim), got {a.shape[-1]}"
            )
        self.prev_action, self.action = self.action, a.clone()
        if self.residual:
            a = F.residual_targets(self.plan, self.plan_start, self.song.step, a, self.residual_scale, self.plan_lead)
        legs = None if self.feet_plan is None else self.feet_plan.targets_at(self.song.step.numpy())
        hits = self.sim.step(F.joint_targets(self.delayed(a).double(), self.scale, self.offset).numpy(), legs)
        self.episode_length_buf += 1
        self.common_step_counter += 1
        return hits

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        self.extras = {"log": {}}
        hits = self._simulate(actions)
        view = NativeView(self, hits, stale=True)
        done = self.song.done.clone()
        # Weighted terms of this step (a term of weight 0 is not computed, as mjlab's reward manager).
        # NaN/Inf zeroed as mjlab's reward manager does (the runner's guard checks the physics state).
        self.step_rewards = {
            row.name: torch.nan_to_num(w * row.fn(view, **p).float(), nan=0.0, posinf=0.0, neginf=0.0)
            for row, w, p in self.rewards
        }
        reward = torch.zeros(self.num_envs)
        for name, value in self.step_rewards.items():
            reward += value
            self.episode_sums[name] += value
        self.song.record_hits(view.drum_hits)
        ids = done.nonzero().flatten()
        if len(ids) and not self.play:
            self.reset_envs(ids)
            self.extras["log"]["Episode_Termination/segment_done"] = len(ids)  # as mjlab's termination manager
        self.song.advance()
        return self._observe(push=True), reward, done.long(), self.extras

    def delayed(self, a: torch.Tensor) -> torch.Tensor:
        """What reaches the motors this step: the action of ``latency`` steps ago in each env's world."""
        if len(self.sent) == 1:
            return a
        self.sent = torch.roll(self.sent, 1, dims=0)
        self.sent[0] = a
        lat = self.latency[torch.from_numpy(self.sim.world)]
        return self.sent[lat, torch.arange(self.num_envs)]

    # ---------------------------------------------------------- observation
    def get_observations(self) -> TensorDict:
        """``{"actor", "critic"}`` observations ``[N, D]`` (float32): the terms' values in order (the history
        terms' as of the last step, as mjlab's ``get_observations``; the others, and their noise, drawn anew)."""
        return self._observe(push=False)

    def _observe(self, push: bool) -> TensorDict:
        """The observation; ``push``: a step (or reset) happened, so the history terms take this value."""
        values = self.term_values()
        for name, buf in self.history.items():
            if push or buf is None:
                buf = self._pushed(buf, values[name])
                self.history[name] = buf
            values[name] = buf.flatten(1)
        if push:
            self.history_fresh[:] = False
        obs = torch.cat(list(values.values()), dim=-1)
        return TensorDict({"actor": obs, "critic": obs}, batch_size=[obs.shape[0]])

    def _pushed(self, buf: torch.Tensor | None, value: torch.Tensor) -> torch.Tensor:
        """A history buffer with ``value`` appended; envs reset since the last push hold it in every slot."""
        frames = self.task.history_steps + 1
        if buf is None:
            return value[:, None].repeat(1, frames, 1)
        buf = torch.cat([buf[:, 1:], value[:, None]], dim=1)
        fresh = self.history_fresh
        buf[fresh] = value[fresh][:, None].expand(-1, frames, -1)
        return buf

    def term_values(self) -> dict[str, torch.Tensor]:
        """Each observation term's value (the actor's and the critic's: one group), with each world's
        noise on what the robot senses (never on the song, the action or the plan)."""
        view = NativeView(self, None, stale=False)
        values = {row.name: row.fn(view, **params).float() for row, params in self.observation_rows}
        if self.noise_std.any():
            sigma = self.noise_std[torch.from_numpy(self.sim.world)][:, None]
            for row, _ in self.observation_rows:
                if row.sensed:
                    values[row.name] = values[row.name] + sigma * row.noise(values[row.name].shape, self._randn)
        return values

    def _randn(self, shape: tuple[int, ...]) -> torch.Tensor:
        """Standard normal noise of ``shape`` [N, D]: one draw for all envs, or (a play env in several worlds)
        one per rollout from its own generator, as a play env of its world alone would draw it."""
        if self._rollout_noise is None:
            return torch.randn(shape, generator=self._noise)
        return torch.stack([torch.randn(shape[1:], generator=g) for g in self._rollout_noise])

    def close(self) -> None:
        self.sim.close()


class NativePlayEnv(NativeTrainEnv):
    """R rollouts of one whole song (``NativeTrainEnv(..., play=True)``): the
    :class:`~robot_drummer.evaluate.rollout.PlayEnv` interface, whose ``step`` returns the observation."""

    def __init__(
        self,
        chain: ContactChain,
        task: TaskOptions,
        num_rollouts: int,
        nthread: int | None = None,
        plan: LayoutPlan | None = None,
        progress: bool = False,
        perturbation: Perturbation | None = None,
        seed: int = 0,
        worlds: Sequence[Perturbation] | None = None,
    ):
        super().__init__(
            chain,
            task,
            plan=plan,
            seed=seed,
            nthread=nthread,
            play=True,
            num_envs=num_rollouts,
            perturbation=perturbation,
            progress=progress,
            worlds=worlds,
        )
        self.perturbation = self.worlds[0]
        # The observation noise of the rollouts starts at the caller's reset (the constructor's drew some).
        self._noise = torch.Generator().manual_seed(seed)
        if worlds:  # each rollout's noise as its world's play env alone draws it
            self._rollout_noise = [torch.Generator().manual_seed(seed) for _ in range(num_rollouts)]
        # The play episode: one segment = the whole song, from its lead-in to its tail.
        self.start_step = int(self.song.contact_steps[self.song.seg_first[0]]) - task.lead_in_steps
        self.end_step = int(self.song.seg_end_step[0]) + task.tail_steps

    def reset(self) -> TensorDict:  # ty: ignore[incompatible-method-override]
        """All rollouts at the start of the song, in the rest pose; the first observation."""
        obs, _ = super().reset()
        return obs

    def step(self, action: torch.Tensor) -> TensorDict:  # ty: ignore[incompatible-method-override]
        """Step every rollout by one env step with ``action [R, TaskOptions.action_dim]``; the next observation
        (its hits: :meth:`step_hits`)."""
        obs, _, _, _ = super().step(action)
        return obs

    @property
    def song_step(self) -> np.ndarray:
        """``[R]`` the song step each rollout is about to play."""
        return self.song.step.numpy()

    @property
    def mj_model(self) -> mujoco.MjModel:
        return self.model

    def step_hits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(hits bool, peak force, onset substep) of the last env step, each ``[R, 2, 6]``."""
        h = self.sim.hit_state
        return h.hits, h.peak, h.onset

    def step_feet(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The full kit's pedals in the last env step: (hits, peak force, onset substep) each ``[R, 2]``
        (PEDALS order) and ``[R]`` whether the hi-hat is closed after it; None on the paper's kit."""
        feet = self.sim.feet
        if feet is None:
            return None
        h = feet.hit_state
        return h.hits[:, 0], h.peak[:, 0], h.onset[:, 0], feet.hihat_closed

    def set_feet_plan(self, plan: FeetPlan | None) -> None:
        """The legs follow ``plan``'s targets at each song step (the planner's feet); None: the leg pose."""
        self.feet_plan = plan

    def joint_pos(self, r: int) -> np.ndarray:
        """``[nq]`` joint positions of rollout r (for the video)."""
        return self.qpos[r].copy()

    @property
    def qpos(self) -> np.ndarray:
        """``[R, nq]`` joint positions (the model's qpos order)."""
        return self.sim.qpos

    @property
    def qvel(self) -> np.ndarray:
        return self.sim.qvel

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, engaged: np.ndarray | None = None) -> None:
        """Put every rollout in the given ``[R, nq]``/``[R, nv]`` state (and hit engagement ``[R, 2, 6]``)."""
        self.sim.set_state(np.arange(self.num_envs), qpos, qvel, engaged)
