"""The drumming training env on plain MuJoCo: what ``train --backend native`` hands rsl_rl's runner.

:class:`NativeTrainEnv` is the MDP ``make_drumming_env_cfg(chains, task, plan=plan)``
configures for mjlab, step for step, on :class:`~robot_drummer.native.sim.NativeSim`:

* the song state is the same :class:`~robot_drummer.tasks.drumming.song_timeline.SongTimeline`,
  set up from the same song command config (:func:`~robot_drummer.tasks.drumming.drumming_env_cfg.song_command_cfg`):
  temporal decomposition, music state initialization, planner state initialization,
  per-song training score;
* actions: q_d = β·a + q0, or the residual on the planner's action;
* rewards: the config's terms and weights (``TaskOptions.rewards``), each computed by
  the pure function the mjlab term calls, from the quantities the mjlab term reads:
  this step's hits, the stick tips and ``qacc`` before the last substep (mjlab computes
  rewards before its end-of-step ``forward()``), the raw action and the previous one;
  a term of weight 0 is not computed;
* termination when the segment and its tail are played; done envs are reset in the
  step (rest pose or the planner's state, a new start), as mjlab's auto-reset;
* observations of the state after the step, in the config's term order;
* with ``task.randomize`` > 0 (domain randomization), each episode in a world of the
  pool :func:`~robot_drummer.options.perturb.draw_worlds` draws (mjlab's event draws the
  same): its motors, damping, kit and sticks in its own model (``mujoco.rollout`` steps
  a model per env), its action latency and observation noise here.

The interface is rsl_rl's :class:`~rsl_rl.env.VecEnv`: the same runner, PPO config,
logger, NaN guard, checkpoints and validation train either backend. It runs on the CPU.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from robot_drummer.functional import mdp as F
from robot_drummer.functional.hits import HitState
from robot_drummer.music.chain import ContactChain
from robot_drummer.native.observations import add_sensor_noise, check_terms, observation, term_values
from robot_drummer.native.sim import NativeSim
from robot_drummer.options.perturb import Perturbation, draw_worlds
from robot_drummer.options.task import REWARD_TERMS, TaskOptions
from robot_drummer.sim.robot import ACTUATED_JOINTS
from robot_drummer.tasks.drumming.drumming_env_cfg import (
    checked_plan,
    max_episode_steps,
    observation_terms,
    song_command_cfg,
)
from robot_drummer.tasks.drumming.song_layout import LayoutPlan
from robot_drummer.tasks.drumming.song_timeline import SongTimeline


@dataclass
class NativeEnvCfg:
    """The env config rsl_rl's loggers store (W&B and Neptune call ``to_dict()``)."""

    task: TaskOptions
    backend: str = "native"

    def to_dict(self) -> dict:
        return {"backend": self.backend, "task": self.task.to_dict()}


class NativeTrainEnv(VecEnv):
    """``task.num_envs`` training envs of ``chains`` in plain MuJoCo (see module docstring).

    Args:
        chains: the song(s) (several: one env over every song's segments).
        task: the run's task options.
        plan: the planner data the options read (:func:`plan_for_env`), None when they read none.
        seed: seeds torch's and NumPy's generators (music state initialization), as mjlab's env does,
            and the randomized worlds.
        nthread: threads of the MuJoCo rollout pool (default: all cores).
    """

    backend = "native"

    def __init__(
        self,
        chains: ContactChain | Sequence[ContactChain],
        task: TaskOptions,
        plan: LayoutPlan | None = None,
        seed: int | None = None,
        nthread: int | None = None,
    ):
        task.validate()
        chains = [chains] if isinstance(chains, ContactChain) else list(chains)
        plan = checked_plan(task, plan)
        if seed is not None:
            torch.manual_seed(seed)
            np.random.seed(seed)
        song_cfg, segments = song_command_cfg(chains, task, plan=plan)
        n = self.num_envs = task.num_envs
        self.task, self.device = task, torch.device("cpu")
        self.song = SongTimeline()  # the song state (mjlab: the song command)
        self.song.setup_song(song_cfg, n, self.device)
        self._rng = np.random.default_rng(seed)  # the worlds and which env plays in which
        self._noise = torch.Generator().manual_seed(0 if seed is None else seed)
        self.worlds = (
            draw_worlds(task.randomize, self._rng, task.randomize_latency) if task.randomize else [Perturbation()]
        )
        self.sim = NativeSim(task, n, nthread, reward_sensors=True, seed=seed or 0, worlds=self.worlds[1:])
        self.latency = torch.tensor([w.action_latency for w in self.worlds])
        self.noise_std = torch.tensor([w.observation_noise for w in self.worlds], dtype=torch.float32)
        self.num_actions = len(ACTUATED_JOINTS)
        # As mjlab: ceil(episode_length_s / step_dt), episode_length_s = steps / fps.
        self.max_episode_length_s = max_episode_steps(segments, task) / task.fps
        self.max_episode_length = math.ceil(self.max_episode_length_s / (task.physics_dt * task.decimation))
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        self.common_step_counter = 0
        self.cfg = NativeEnvCfg(task)
        self.terms = list(observation_terms(task))
        check_terms(self.terms)
        self.weights = {name: getattr(task.rewards, field) for name, field in REWARD_TERMS.items()}
        self.episode_sums = {name: torch.zeros(n) for name in self.weights}

        self.scale = task.action_scale
        self.offset = torch.tensor([task.drummer.default_pose[j] for j in ACTUATED_JOINTS], dtype=torch.float64)
        self.residual = plan is not None and task.guidance == "residual"
        if self.residual:
            assert plan is not None
            self.plan = torch.tensor(np.asarray(plan.actions()), dtype=torch.float32)
            self.plan_start = plan.start_step
            self.residual_scale = task.residual_scale
        self.action = torch.zeros(n, self.num_actions)
        self.prev_action = torch.zeros(n, self.num_actions)
        # The actions sent to the motors in the last steps (row k: k steps ago), for the action latency.
        self.sent = torch.zeros(int(self.latency.max()) + 1, n, self.num_actions)
        self.extras: dict = {"log": {}}
        self.step_rewards: dict[str, torch.Tensor] = {}
        self.reset()

    @property
    def unwrapped(self) -> NativeTrainEnv:
        return self

    # ---------------------------------------------------------------- resets
    def reset(self) -> tuple[TensorDict, dict]:
        """Every env at the start of a new episode; (observation, extras)."""
        self.extras = {"log": {}}
        ids = torch.arange(self.num_envs)
        self.reset_envs(ids)
        self.song.advance(ids)
        return self.get_observations(), self.extras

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
        if len(self.worlds) > 1:
            self.sim.set_worlds(idx, self._rng.integers(0, len(self.worlds), len(idx)))
        # Until the first action arrives, the motors hold the start pose.
        self.sent[:, ids] = ((torch.from_numpy(self.sim.joint_pos[idx]) - self.offset) / self.scale).float()
        self.episode_length_buf[ids] = 0

    # ----------------------------------------------------------------- step
    def planner_action(self, offset: int = 0) -> torch.Tensor:
        """The planner's action for song step t + offset (residual guidance). Shape: [N, 15]."""
        i = (self.song.step + offset - self.plan_start).clamp(0, self.plan.shape[0] - 1)
        return self.plan[i]

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        self.extras = {"log": {}}
        a = actions.detach().to("cpu", torch.float32)
        self.prev_action, self.action = self.action, a.clone()
        if self.residual:
            a = F.residual_action(self.planner_action(), a, self.residual_scale)
        hits = self.sim.step(F.joint_targets(self.delayed(a).double(), self.scale, self.offset).numpy())
        drum_hits = torch.from_numpy(hits.hits.any(axis=1))
        self.episode_length_buf += 1
        self.common_step_counter += 1
        done = self.song.done.clone()
        terms = self.reward_terms(drum_hits, hits)
        # Weighted terms of this step (a term of weight 0 is not computed, as mjlab's reward manager).
        # NaN/Inf zeroed as mjlab's reward manager does (the runner's guard checks the physics state).
        self.step_rewards = {
            name: torch.nan_to_num(w * terms[name]().float(), nan=0.0, posinf=0.0, neginf=0.0)
            for name, w in self.weights.items()
            if w != 0.0
        }
        reward = torch.zeros(self.num_envs)
        for name, value in self.step_rewards.items():
            reward += value
            self.episode_sums[name] += value
        self.song.record_hits(drum_hits)
        ids = done.nonzero().flatten()
        if len(ids):
            self.reset_envs(ids)
            self.extras["log"]["Episode_Termination/segment_done"] = len(ids)  # as mjlab's termination manager
        self.song.advance()
        return self.get_observations(), reward, done.long(), self.extras

    def delayed(self, a: torch.Tensor) -> torch.Tensor:
        """What reaches the motors this step: the action of ``latency`` steps ago in each env's world."""
        if len(self.sent) == 1:
            return a
        self.sent = torch.roll(self.sent, 1, dims=0)
        self.sent[0] = a
        lat = self.latency[torch.from_numpy(self.sim.world)]
        return self.sent[lat, torch.arange(self.num_envs)]

    def reward_terms(self, drum_hits: torch.Tensor, hits: HitState) -> dict[str, Callable[[], torch.Tensor]]:
        """Each reward term (unweighted, ``[N]``) of this step, computed on demand (``hits``: the
        step's hit state, per stick)."""
        tol, song = self.task.tolerance_steps, self.song
        cached: dict[str, torch.Tensor] = {}

        def window() -> torch.Tensor:  # read by two terms: computed once
            if "window" not in cached:
                cached["window"] = song.targets_within(tol)
            return cached["window"]

        def proximity() -> torch.Tensor:
            tips = torch.from_numpy(self.sim.stale_tips()).float()
            drums = torch.from_numpy(self.sim.env_drums()).float()
            return F.proximity(tips, drums, song.current_targets() > 0)

        return {
            "correct_strikes": lambda: F.correct_strikes(drum_hits, window()),
            "wrong_strikes": lambda: F.wrong_strikes(drum_hits, window()),
            "missed_strikes": lambda: song.missed(drum_hits, tol),
            "proximity": proximity,
            "action_rate": lambda: ((self.action - self.prev_action) ** 2).sum(-1),
            "joint_acc": lambda: torch.from_numpy(self.sim.stale_qacc() ** 2).sum(-1),
            "restrike": lambda: F.restrikes(drum_hits, song.hit_history, self.task.restrike_window),
            "velocity_error": lambda: F.velocity_error(
                torch.from_numpy(hits.hits),
                torch.from_numpy(hits.peak).float(),
                song.current_targets() > 0,
                song.current_velocities(),
            ),
        }

    # ---------------------------------------------------------- observation
    def get_observations(self) -> TensorDict:
        return observation(self.term_values())

    def term_values(self) -> dict[str, torch.Tensor]:
        """Each observation term's value (the actor's and the critic's: one group), with each world's noise."""
        values = term_values(self.terms, self.sim, self.env_terms())
        if self.noise_std.any():
            add_sensor_noise(values, self.noise_std[torch.from_numpy(self.sim.world)][:, None], self._noise)
        return values

    def env_terms(self) -> dict[str, Callable[[], torch.Tensor]]:
        """The observation terms of the song state, the action and the planner (see :func:`observe`)."""
        return {
            "last_action": lambda: self.action,
            "contact_goals": lambda: self.song.command,
            "velocity_goals": lambda: self.song.velocity_goals,
            "phase": lambda: self.song.phase[:, None],
            "planner_targets": lambda: torch.cat([self.planner_action(0), self.planner_action(1)], dim=-1),
        }

    def close(self) -> None:
        self.sim.close()
