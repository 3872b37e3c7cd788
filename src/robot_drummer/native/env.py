"""The play env of a song in plain MuJoCo: full-song rollouts at C speed on a CPU.

:class:`NativePlayEnv` steps R rollouts of the *same* env that
``make_drumming_env_cfg(chain, task, play=True)`` configures for mjlab — the
scene is compiled from the same MjSpec (drummer + kit + hit sensors, same
actuators, physics options and decimation), the observation terms are the
config's in its order (:func:`~robot_drummer.tasks.drumming.drumming_env_cfg.observation_terms`),
every setting is read from the same task options (no config is built), the
residual plan is the same :func:`~robot_drummer.tasks.drumming.drumming_env_cfg.plan_for_env`
data, and every number is computed by the pure functions of
:mod:`robot_drummer.functional` that the mjlab terms call. What differs is
only the engine: MuJoCo C (float64) stepped by ``mujoco.rollout`` on a
persistent thread pool (MuJoCo releases the GIL, so both cores work), instead
of MuJoCo Warp (float32) with ~700 kernel launches per env step.

Per env step: the action becomes PD targets (q_d = β·a + q0, or the residual
on the planner's action), ``decimation`` physics steps run with the contact
sensors read after each one (hit onsets per substep, as the mjlab sensor),
the song step advances, and the observation is computed from the state after
the step (site positions by ``mj_kinematics``, as mjlab's ``forward()``).

Known difference: MuJoCo's solver warm start is carried across the substeps
of one env step but restarts from zero at each env step (``mujoco.rollout``
does not return it); with 10 Newton iterations on these small contact
problems this changes contact forces by far less than the 5 N hit threshold
(measured in ``tests/native/test_equivalence.py``).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout
from tensordict import TensorDict

from robot_drummer.functional import mdp as F
from robot_drummer.functional.hits import HitState, hit_control_step, new_hit_state
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUMS, NUM_DRUMS
from robot_drummer.music.segments import segment_chain
from robot_drummer.options.task import TaskOptions, check_rate
from robot_drummer.sim.hits import hit_sensor_addresses, read_contacts
from robot_drummer.sim.names import KIT, ROBOT, ROOT_BODY, TIP_SITES, scoped
from robot_drummer.sim.robot import ACTUATED_JOINTS, rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene
from robot_drummer.tasks.drumming.drumming_env_cfg import lookahead_steps, observation_terms, plan_for_env
from robot_drummer.tasks.drumming.song_layout import LayoutPlan

# Observation terms the native env computes (the names the env config gives them).
KNOWN_TERMS = (
    "joint_pos",
    "joint_vel",
    "last_action",
    "drum_positions",
    "stick_tips",
    "contact_goals",
    "phase",
    "planner_targets",
)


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
    ):
        if num_rollouts < 1:
            raise ValueError("num_rollouts must be >= 1")
        task.validate()
        check_rate([chain], task)
        self.chain, self.task, self.num_envs = chain, task, num_rollouts
        # Every setting is read from the options, as make_drumming_env_cfg(chain, task, play=True) reads them.
        self.decimation = task.decimation
        self.terms = list(observation_terms(task))
        unknown = set(self.terms) - set(KNOWN_TERMS)
        if unknown:
            raise ValueError(f"the native backend cannot compute observation terms {sorted(unknown)}")

        m = self.model = compile_scene(task.drummer, task.kit, task.physics_dt, task.force_threshold, task.decimation)
        self.qadr, self.dadr, self.act = actuated_joint_indices(m)
        self.tip_sites = np.array([m.site(scoped(ROBOT, s)).id for s in TIP_SITES])
        self.drum_bodies = np.array([m.body(scoped(KIT, d)).id for d in DRUMS])
        self.root_body = m.body(scoped(ROBOT, ROOT_BODY)).id
        self.found_adr, self.force_adr = hit_sensor_addresses(m)  # [2 sticks, 6 drums]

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
        rest = rest_pose(task.drummer)
        self.q_rest = np.array([rest[j] for j in ACTUATED_JOINTS])
        # Contact goals of every step of the episode, by the same pure function the
        # mjlab command calls per step: a row lookup per env step instead.
        steps = torch.arange(self.start_step, self.end_step + 2)
        self.goal_table = F.goal_window(
            self.targets_padded, self.pad, steps, self.lookahead, torch.full_like(steps, self.last_song_step)
        ).flatten(1)

        self.nstate = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.nthread = max(1, min(nthread or os.cpu_count() or 1, num_rollouts))
        self._pool = mj_rollout.Rollout(nthread=self.nthread)
        self._datas = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._kin = mujoco.MjData(m)  # scratch data for kinematics of the observation
        # Preallocated rollout buffers (skip_checks: the wrapper's shape checks cost more than 1 rollout).
        self._ctrl = np.zeros((num_rollouts, self.decimation, m.nu))
        self._state_out = np.zeros(
            (num_rollouts, self.decimation, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        )
        self._sensor_out = np.zeros((num_rollouts, self.decimation, m.nsensordata))
        self.state = np.zeros((num_rollouts, self.nstate))
        self.song_step = np.zeros(num_rollouts, dtype=np.int64)
        self.last_action = torch.zeros(num_rollouts, len(ACTUATED_JOINTS))
        self.hit_state: HitState = new_hit_state(num_rollouts, None, NUM_DRUMS)

    # ---------------------------------------------------------------- state
    @property
    def mj_model(self) -> mujoco.MjModel:
        return self.model

    def step_hits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(hits bool, peak force, onset substep) of the last env step, each ``[R, 2, 6]``."""
        h = self.hit_state
        return h.hits, h.peak, h.onset

    def joint_pos(self, r: int) -> np.ndarray:
        """``[nq]`` joint positions of rollout r (for the video)."""
        return self.qpos[r].copy()

    @property
    def qpos(self) -> np.ndarray:
        """``[R, nq]`` joint positions (the model's qpos order)."""
        return self.state[:, 1 : 1 + self.model.nq]

    @property
    def qvel(self) -> np.ndarray:
        nq, nv = self.model.nq, self.model.nv
        return self.state[:, 1 + nq : 1 + nq + nv]

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, engaged: np.ndarray | None = None) -> None:
        """Put every rollout in the given ``[R, nq]``/``[R, nv]`` state (and hit engagement ``[R, 2, 6]``)."""
        d = self._kin
        for r in range(self.num_envs):
            mujoco.mj_resetData(self.model, d)
            d.qpos[:] = qpos[r]
            d.qvel[:] = qvel[r]
            mujoco.mj_getState(self.model, d, self.state[r], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        if engaged is not None:
            self.hit_state.engaged = np.asarray(engaged, dtype=bool).copy()

    def reset(self) -> TensorDict:
        """All rollouts at the start of the song, in the rest pose; returns the first observation."""
        qpos = np.zeros((self.num_envs, self.model.nq))
        qpos[:, self.qadr] = self.q_rest
        self.set_state(qpos, np.zeros((self.num_envs, self.model.nv)))
        # Fixed base and fixed kit: the root and the drums are where they are in every state.
        d = self._kin
        mujoco.mj_kinematics(self.model, d)
        self._root = torch.from_numpy(np.tile(d.xpos[self.root_body], (self.num_envs, 1)))
        drums = torch.from_numpy(np.tile(d.xpos[self.drum_bodies], (self.num_envs, 1, 1)))
        self._drum_obs = F.points_in_robot_frame(drums, self._root)
        self.song_step[:] = self.start_step
        self.last_action.zero_()
        self.hit_state = new_hit_state(self.num_envs, None, NUM_DRUMS)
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
        q_d = F.joint_targets(a.double(), self.scale, self.offset)
        self._ctrl[:, :, self.act] = q_d.numpy()[:, None, :]  # held over the substeps (zero-order hold)
        self._pool.rollout(
            [self.model] * self.num_envs,
            self._datas,
            self.state,
            self._ctrl,
            control_spec=mujoco.mjtState.mjSTATE_CTRL.value,
            skip_checks=True,
            nstep=self.decimation,
            state=self._state_out,
            sensordata=self._sensor_out,
        )
        self.state = self._state_out[:, -1].copy()
        sd = self._sensor_out.transpose(1, 0, 2)  # [substep, R, sensordata]
        touching, force = read_contacts(sd, self.found_adr, self.force_adr)  # [K, R, 2, 6]
        h = hit_control_step(self.hit_state, touching, force, self.task.force_threshold, self.decimation)
        self.hit_state = h
        self.song_step += 1

    def observe(self) -> TensorDict:
        """The actor observation ``[R, D]`` of the current state, as the env config orders its terms."""
        m, d = self.model, self._kin
        tips = np.empty((self.num_envs, 2, 3))
        for r in range(self.num_envs):
            d.qpos[:] = self.qpos[r]
            mujoco.mj_kinematics(m, d)
            tips[r] = d.site_xpos[self.tip_sites]
        root_t = self._root
        step = torch.from_numpy(self.song_step)
        parts = []
        for term in self.terms:
            if term == "joint_pos":
                x = F.joint_pos_rel(torch.from_numpy(self.qpos[:, self.qadr]), torch.from_numpy(self.q_rest))
            elif term == "joint_vel":
                x = torch.from_numpy(self.qvel[:, self.dadr])
            elif term == "last_action":
                x = self.last_action
            elif term == "drum_positions":
                x = self._drum_obs
            elif term == "stick_tips":
                x = F.points_in_robot_frame(torch.from_numpy(tips), root_t)
            elif term == "contact_goals":
                x = self.goal_table[(step - self.start_step).clamp(0, len(self.goal_table) - 1)]
            elif term == "phase":
                x = F.segment_phase(step, torch.full_like(step, self.start_step), torch.full_like(step, self.end_step))[
                    :, None
                ]
            else:  # planner_targets
                x = torch.cat([self.planner_action(0), self.planner_action(1)], dim=-1)
            parts.append(x.float())
        obs = torch.cat(parts, dim=-1)
        return TensorDict({"actor": obs, "critic": obs}, batch_size=[self.num_envs])

    def close(self) -> None:
        self._pool.close()
