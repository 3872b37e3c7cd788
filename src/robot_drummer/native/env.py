"""The play env of a song in plain MuJoCo: full-song rollouts at C speed on a CPU.

:class:`NativePlayEnv` steps R rollouts of the *same* env that
``make_drumming_env_cfg(chain, task, play=True)`` configures for mjlab — the
physics is :class:`~robot_drummer.native.sim.NativeSim` (the scene compiled
from the same MjSpec, stepped by ``mujoco.rollout`` on a persistent thread
pool), the observation terms are the config's in its order
(:func:`~robot_drummer.tasks.drumming.drumming_env_cfg.observation_terms`,
computed by :func:`~robot_drummer.native.observations.observe`), every setting
is read from the same task options (no config is built), the residual plan is
the same :func:`~robot_drummer.tasks.drumming.drumming_env_cfg.plan_for_env`
data, and every number is computed by the pure functions of
:mod:`robot_drummer.functional` that the mjlab terms call. What differs is
only the engine: MuJoCo C (float64) instead of MuJoCo Warp (float32) with
~700 kernel launches per env step.

Per env step: the action becomes PD targets (q_d = β·a + q0, or the residual
on the planner's action), ``decimation`` physics steps run with the contact
sensors read after each one (hit onsets per substep, as the mjlab sensor),
the song step advances, and the observation is computed from the state after
the step (site positions by ``mj_kinematics``, as mjlab's ``forward()``).
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch
from tensordict import TensorDict

from robot_drummer.functional import mdp as F
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.segments import segment_chain
from robot_drummer.native.observations import add_sensor_noise, check_terms, observation, term_values
from robot_drummer.native.sim import NativeSim
from robot_drummer.options.perturb import Perturbation
from robot_drummer.options.task import TaskOptions, check_rate
from robot_drummer.planner.feet import FeetPlan
from robot_drummer.sim.robot import ACTUATED_JOINTS
from robot_drummer.tasks.drumming.drumming_env_cfg import lookahead_steps, observation_terms, plan_for_env
from robot_drummer.tasks.drumming.song_layout import LayoutPlan


class NativePlayEnv:
    """R rollouts of a whole song in plain MuJoCo (see module docstring).

    ``backend`` = "native" (the :class:`~robot_drummer.evaluate.rollout.PlayEnv` interface).

    Args:
        chain: the song.
        task: the run's task options (observation variant, guidance, robot, kit, …).
        num_rollouts: R, stepped in parallel.
        nthread: threads of the MuJoCo rollout pool (default: all cores, at most R).
        plan: with residual guidance, the planner's plan (``plan_for_env(chain, task, play=True)``;
            computed here when not given).
        progress: a progress bar while that plan is computed (minutes on a long song, cold cache).
        perturbation: a perturbed world (:mod:`robot_drummer.options.perturb`), seeded by ``seed``.
    """

    backend = "native"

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
    ):
        if num_rollouts < 1:
            raise ValueError("num_rollouts must be >= 1")
        task.validate()
        check_rate([chain], task)
        self.chain, self.task, self.num_envs = chain, task, num_rollouts
        # Every setting is read from the options, as make_drumming_env_cfg(chain, task, play=True) reads them.
        self.decimation = task.decimation
        self.terms = list(observation_terms(task))
        check_terms(self.terms)
        self.perturbation = perturbation or Perturbation()
        self.sim = NativeSim(task, num_rollouts, nthread, perturbation=self.perturbation, seed=seed)
        self._noise = torch.Generator().manual_seed(seed)  # observation noise
        self._queue: list[torch.Tensor] = []  # actions on their way to the motors (action latency)
        self.model, self.nthread = self.sim.model, self.sim.nthread

        # Actions: q_d = β·a + q0 (ACTUATED_JOINTS order), optionally a residual on the planner.
        self.scale = task.action_scale
        self.offset = torch.tensor([task.drummer.default_pose[j] for j in ACTUATED_JOINTS], dtype=torch.float64)
        self.residual = task.guidance == "residual"
        if self.residual:
            if plan is None:
                plan = plan_for_env(chain, task, play=True, progress=progress)
            assert plan is not None  # residual guidance always needs one
            self.plan = torch.tensor(np.asarray(plan.actions()), dtype=torch.float32)
            self.plan_start = plan.start_step
            self.residual_scale = task.residual_scale

        # The play episode: one segment = the whole song, from lead-in to tail.
        seg = segment_chain(chain, num_segments=1)[0]
        self.start_step = int(chain.steps[seg.first_contact]) - task.lead_in_steps
        self.end_step = seg.last_step + task.tail_steps
        self.last_song_step = seg.last_step
        self.lookahead = lookahead_steps(task)
        self.pad = task.lead_in_steps + 1
        pad_after = self.lookahead + task.tail_steps + task.tolerance_steps + 2
        self.targets_padded = F.pad_targets(torch.tensor(chain.targets, dtype=torch.float32), self.pad, pad_after)
        # Contact goals of every step of the episode, by the same pure function the
        # mjlab command calls per step: a row lookup per env step instead.
        steps = torch.arange(self.start_step, self.end_step + 2)
        last = torch.full_like(steps, self.last_song_step)
        self.goal_table = F.goal_window(self.targets_padded, self.pad, steps, self.lookahead, last).flatten(1)
        velocities = torch.tensor(chain.dense_velocities / 127.0, dtype=torch.float32)
        self.velocity_table = F.goal_window(
            F.pad_targets(velocities, self.pad, pad_after), self.pad, steps, self.lookahead, last
        ).flatten(1)

        self.song_step = np.zeros(num_rollouts, dtype=np.int64)
        self.last_action = torch.zeros(num_rollouts, len(ACTUATED_JOINTS))
        self.feet_plan: FeetPlan | None = None  # the full kit's leg targets (else: the leg pose)

    # ---------------------------------------------------------------- state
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

    def reset(self) -> TensorDict:
        """All rollouts at the start of the song, in the rest pose; returns the first observation."""
        self.sim.reset(np.arange(self.num_envs))
        self.song_step[:] = self.start_step
        self.last_action.zero_()
        self._queue = [torch.zeros_like(self.last_action) for _ in range(self.perturbation.action_latency)]
        return self.observe()

    # ----------------------------------------------------------------- step
    def planner_action(self, offset: int = 0) -> torch.Tensor:
        """The planner's action for song step t + offset (residual guidance). Shape: [R, 15]."""
        i = torch.from_numpy(self.song_step + offset - self.plan_start).clamp(0, self.plan.shape[0] - 1)
        return self.plan[i]

    def step(self, action: torch.Tensor) -> TensorDict:
        """Step every rollout by one env step with ``action [R, 15]``; returns the next observation.

        The step's hits: :meth:`step_hits`.
        """
        self.apply(action)
        return self.observe()

    def apply(self, action: torch.Tensor) -> None:
        """Simulate one env step with ``action [R, 15]`` (no observation); its hits: :meth:`step_hits`."""
        a = action.detach().to("cpu", torch.float32)
        self.last_action = a.clone()
        if self.residual:
            a = F.residual_action(self.planner_action(), a, self.residual_scale)
        if self._queue:  # action latency: the motors get the (whole) action of `action_latency` steps ago
            self._queue.append(a)
            a = self._queue.pop(0)
        legs = None if self.feet_plan is None else self.feet_plan.targets_at(self.song_step)
        self.sim.step(F.joint_targets(a.double(), self.scale, self.offset).numpy(), legs)
        self.song_step += 1

    def observe(self) -> TensorDict:
        """The actor observation ``[R, D]`` of the current state, as the env config orders its terms."""
        step = torch.from_numpy(self.song_step)
        start, end = torch.full_like(step, self.start_step), torch.full_like(step, self.end_step)
        env_terms = {
            "last_action": lambda: self.last_action,
            "contact_goals": lambda: self.goal_table[(step - self.start_step).clamp(0, len(self.goal_table) - 1)],
            "velocity_goals": lambda: self.velocity_table[(step - self.start_step).clamp(0, len(self.goal_table) - 1)],
            "phase": lambda: F.segment_phase(step, start, end)[:, None],
            "planner_targets": lambda: torch.cat([self.planner_action(0), self.planner_action(1)], dim=-1),
        }
        values = term_values(self.terms, self.sim, env_terms)
        if sigma := self.perturbation.observation_noise:
            add_sensor_noise(values, sigma, self._noise)
        return observation(values)

    def close(self) -> None:
        self.sim.close()
