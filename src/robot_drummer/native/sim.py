"""N drumming scenes in plain MuJoCo, stepped in parallel: the physics both native envs share.

:class:`NativeSim` compiles the scene the mjlab env simulates (the same MjSpec:
drummer + kit + hit sensors, same actuators and physics options) and steps N
copies of it with ``mujoco.rollout`` on a persistent thread pool (MuJoCo C
releases the GIL, so every core works), ``decimation`` physics steps per env
step with the PD targets held. The hit detector runs on the contact sensors
of every substep (:func:`~robot_drummer.functional.hits.hit_control_step`, as
the mjlab sensor).

With ``reward_sensors`` the model also carries read-only sensors (they do not
change the dynamics) for the two quantities mjlab's reward terms read *before*
its end-of-step ``forward()``, i.e. at the state before the last substep: the
stick tips (``framepos``) and the joint accelerations ``qacc`` (recovered
exactly from the ``frameangacc`` of each joint's body and of its parent, and
the joint axis from the body's ``framequat``: q̈ = axis · (α_body − α_parent)).

Known difference to MuJoCo Warp: the solver's warm start is carried across the
substeps of one env step but restarts from zero at each env step
(``mujoco.rollout`` does not return it); with 10 Newton iterations on these
small contact problems this changes contact forces by far less than the 5 N hit
threshold (``tests/native/test_equivalence.py``).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from robot_drummer.functional.hits import HitState, hit_control_step, new_hit_state, reset_hit_state
from robot_drummer.music.kit import DRUMS, NUM_DRUMS, PEDALS
from robot_drummer.options.perturb import Perturbation
from robot_drummer.options.task import TaskOptions
from robot_drummer.sim.hits import hit_sensor_addresses, pedal_sensor_addresses, read_contacts
from robot_drummer.sim.names import KIT, ROBOT, ROOT_BODY, TIP_SITES, scoped
from robot_drummer.sim.pedals import hihat_closed
from robot_drummer.sim.pedals import joint_name as pedal_joint
from robot_drummer.sim.perturb import perturb_model
from robot_drummer.sim.robot import ACTUATED_JOINTS, LEG_JOINTS, rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene

TIP_SENSOR = "native_tip_{}"
ANGACC_SENSOR = "native_angacc_{}"
QUAT_SENSOR = "native_quat_{}"


def _joint_body_parents(spec: mujoco.MjSpec) -> dict[str, str]:
    """{body of each actuated joint: its parent body} in the scene's spec."""
    out = {}
    for j in ACTUATED_JOINTS:
        body = spec.joint(scoped(ROBOT, j)).parent
        out[body.name] = body.parent.name
    return out


def add_reward_sensors(spec: mujoco.MjSpec) -> None:
    """Read-only sensors of the stick tips, the joint bodies' angular accelerations and orientations."""
    for s in TIP_SITES:
        spec.add_sensor(
            name=TIP_SENSOR.format(s),
            type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=scoped(ROBOT, s),
        )
    parents = _joint_body_parents(spec)
    for b in sorted(set(parents) | set(parents.values())):  # each joint's body and its parent
        spec.add_sensor(
            name=ANGACC_SENSOR.format(b),
            type=mujoco.mjtSensor.mjSENS_FRAMEANGACC,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=b,
        )
    for b in parents:
        spec.add_sensor(
            name=QUAT_SENSOR.format(b),
            type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
            objtype=mujoco.mjtObj.mjOBJ_XBODY,  # the body frame (mjOBJ_BODY: its inertial frame)
            objname=b,
        )


def _sensor_slice(m: mujoco.MjModel, name: str) -> np.ndarray:
    s = m.sensor(name)
    return np.arange(int(s.adr[0]), int(s.adr[0]) + int(s.dim[0]))


def body_positions(model: mujoco.MjModel, ids: list[int]) -> np.ndarray:
    """``[len(ids), 3]`` world positions of these bodies in the model's rest state."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    return d.xpos[ids].copy()


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``v [..., 3]`` by unit quaternions ``q [..., 4]`` (w, x, y, z)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


class FeetSim:
    """The full kit's part of :class:`NativeSim`: the legs' actuators, the pedals' hits and angles.

    Attributes:
        hit_state: the pedals' hit detector, ``[N, 1, 2]`` (striker × pedal, PEDALS order).
        hihat_closed: ``[N]`` bool, the hi-hat pedal is closed after the last step (within CLOSED_ANGLE of its stop).
    """

    def __init__(self, m: mujoco.MjModel, task: TaskOptions, num_envs: int, rest: dict[str, float]):
        self.qadr, self.dadr, self.act = actuated_joint_indices(m, LEG_JOINTS)
        self.q_rest = np.array([rest[j] for j in LEG_JOINTS])
        pose = task.drummer.leg_pose
        self.q_default = np.tile([pose[j] for j in LEG_JOINTS], (num_envs, 1))
        self.found_adr, self.force_adr = pedal_sensor_addresses(m)
        self.pedal_qadr = np.array([m.jnt_qposadr[m.joint(scoped(KIT, pedal_joint(p))).id] for p in PEDALS])
        self.hit_state: HitState = new_hit_state(num_envs, None, len(PEDALS), 1)
        self.hihat_closed = np.zeros(num_envs, bool)

    def reset(self, ids: np.ndarray, qpos: np.ndarray) -> None:
        qpos[:, self.qadr] = self.q_rest
        reset_hit_state(self.hit_state, ids)
        self.hihat_closed[ids] = False

    def after_step(self, sd: np.ndarray, qpos: np.ndarray, threshold: float, decimation: int) -> None:
        """Pedal hits of the substeps' sensor data ``sd [K, N, nsensordata]``, the hi-hat's state after them."""
        touching, force = read_contacts(sd, self.found_adr, self.force_adr)
        self.hit_state = hit_control_step(self.hit_state, touching, force, threshold, decimation)
        self.hihat_closed = hihat_closed(qpos[:, self.pedal_qadr[PEDALS.index("hihat_pedal")]])


class NativeSim:
    """N copies of the drumming scene in plain MuJoCo (see module docstring).

    Args:
        task: the physics settings (drummer, kit, physics_dt, decimation, force_threshold).
        num_envs: N.
        nthread: threads of the rollout pool (default: the cores this process may use, at most N).
        reward_sensors: also read the stick tips and qacc before the last substep (training envs).
        perturbation: the model part of a perturbed world (motors, damping, kit, sticks), seeded by ``seed``.
        worlds: the model parts of more worlds (domain randomization), world w seeded by ``seed + w``
            (``world_seeds``: by these); each env simulates world :attr:`world` ``[N]`` (0: the one above;
            :meth:`set_worlds`).
    """

    def __init__(
        self,
        task: TaskOptions,
        num_envs: int,
        nthread: int | None = None,
        reward_sensors: bool = False,
        perturbation: Perturbation | None = None,
        seed: int = 0,
        worlds: Sequence[Perturbation] = (),
        world_seeds: Sequence[int] | None = None,
    ):
        self.num_envs, self.decimation, self.threshold = num_envs, task.decimation, task.force_threshold
        m = self.model = compile_scene(
            task.drummer,
            task.kit,
            task.physics_dt,
            task.force_threshold,
            task.decimation,
            spec_fn=add_reward_sensors if reward_sensors else None,
            full_kit=task.full_kit,
        )
        if perturbation is not None:
            perturb_model(m, perturbation, seed)
        self.models = [m]
        seeds = list(world_seeds) if world_seeds is not None else [seed + w for w in range(1, len(worlds) + 1)]
        for p, world_seed in zip(worlds, seeds, strict=True):
            self.models.append(copy.copy(m))
            perturb_model(self.models[-1], p, world_seed)
        self.world = np.zeros(num_envs, dtype=np.int64)
        self.qadr, self.dadr, self.act = actuated_joint_indices(m)
        self.tip_sites = np.array([m.site(scoped(ROBOT, s)).id for s in TIP_SITES])
        self.found_adr, self.force_adr = hit_sensor_addresses(m)  # [2 sticks, 6 drums]
        rest = rest_pose(task.drummer, legs=task.full_kit)
        self.q_rest = np.array([rest[j] for j in ACTUATED_JOINTS])
        self.feet = FeetSim(m, task, num_envs, rest) if task.full_kit else None
        self.reward_sensors = reward_sensors
        if reward_sensors:
            self._tip_adr = np.stack([_sensor_slice(m, TIP_SENSOR.format(s)) for s in TIP_SITES])
            jids = [m.joint(scoped(ROBOT, j)).id for j in ACTUATED_JOINTS]
            bodies = [m.jnt_bodyid[j] for j in jids]
            self._axis = m.jnt_axis[jids]  # [J, 3] in the joint body's frame
            self._angacc_adr = np.stack([_sensor_slice(m, ANGACC_SENSOR.format(m.body(b).name)) for b in bodies])
            self._parent_adr = np.stack(
                [_sensor_slice(m, ANGACC_SENSOR.format(m.body(m.body_parentid[b]).name)) for b in bodies]
            )
            self._quat_adr = np.stack([_sensor_slice(m, QUAT_SENSOR.format(m.body(b).name)) for b in bodies])

        self.nstate = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.nthread = max(1, min(nthread or len(os.sched_getaffinity(0)), num_envs))  # the cores it may use
        self._pool = mj_rollout.Rollout(nthread=self.nthread)
        self._datas = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._kin = mujoco.MjData(m)  # scratch data for kinematics
        # Preallocated rollout buffers (skip_checks: the wrapper's shape checks cost more than 1 rollout).
        self._ctrl = np.zeros((num_envs, self.decimation, m.nu))
        self._state_out = np.zeros((num_envs, self.decimation, self.nstate))
        self._sensor_out = np.zeros((num_envs, self.decimation, m.nsensordata))
        # A state row of the model at rest (time, qpos, qvel, …): resets copy it, then write the joints.
        mujoco.mj_resetData(m, self._kin)
        self._blank = np.zeros(self.nstate)
        mujoco.mj_getState(m, self._kin, self._blank, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.state = np.tile(self._blank, (num_envs, 1))
        self.hit_state: HitState = new_hit_state(num_envs, None, NUM_DRUMS)
        self.steps_taken = 0  # env steps simulated since construction
        mujoco.mj_kinematics(m, self._kin)
        self.root = self._kin.xpos[m.body(scoped(ROBOT, ROOT_BODY)).id].copy()  # the fixed base
        drum_ids = [m.body(scoped(KIT, d)).id for d in DRUMS]
        self.world_drums = np.stack([body_positions(w, drum_ids) for w in self.models])  # [W, 6, 3], fixed kits

    def set_worlds(self, ids: np.ndarray, worlds: np.ndarray) -> None:
        """Envs ``ids`` simulate worlds ``worlds`` (indices into :attr:`models`) from their next step."""
        self.world[ids] = worlds

    def env_drums(self) -> np.ndarray:
        """``[N, 6, 3]`` each env's drum positions (world frame)."""
        return self.world_drums[self.world]

    # ---------------------------------------------------------------- state
    @property
    def qpos(self) -> np.ndarray:
        """``[N, nq]`` joint positions (the model's qpos order; a view)."""
        return self.state[:, 1 : 1 + self.model.nq]

    @property
    def qvel(self) -> np.ndarray:
        nq, nv = self.model.nq, self.model.nv
        return self.state[:, 1 + nq : 1 + nq + nv]

    @property
    def joint_pos(self) -> np.ndarray:
        """``[N, 15]`` actuated joint positions (ACTUATED_JOINTS order)."""
        return self.qpos[:, self.qadr]

    @property
    def joint_vel(self) -> np.ndarray:
        return self.qvel[:, self.dadr]

    def set_state(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, engaged: np.ndarray | None = None) -> None:
        """Envs ``ids`` in a fresh state with these ``[n, nq]``/``[n, nv]`` joints (hit engagement ``[n, 2, 6]``)."""
        nq = self.model.nq
        self.state[ids] = self._blank
        self.state[ids, 1 : 1 + nq] = qpos
        self.state[ids, 1 + nq : 1 + nq + self.model.nv] = qvel
        if engaged is not None:
            self.hit_state.engaged[ids] = engaged

    def reset(self, ids: np.ndarray, joint_pos: np.ndarray | None = None, joint_vel: np.ndarray | None = None) -> None:
        """Envs ``ids`` at rest (or in these actuated joint states ``[n, 15]``), nothing engaged."""
        n = len(ids)
        qpos = np.zeros((n, self.model.nq))
        qvel = np.zeros((n, self.model.nv))
        qpos[:, self.qadr] = self.q_rest if joint_pos is None else joint_pos
        if joint_vel is not None:
            qvel[:, self.dadr] = joint_vel
        if self.feet is not None:
            self.feet.reset(ids, qpos)
        self.set_state(ids, qpos, qvel)
        reset_hit_state(self.hit_state, ids)

    # ----------------------------------------------------------------- step
    def step(self, q_d: np.ndarray, q_legs: np.ndarray | None = None) -> HitState:
        """One env step of every env with PD targets ``q_d [N, 15]`` held over the substeps; returns its hits.

        On the full kit ``q_legs [N, 6]`` are the legs' PD targets (LEG_JOINTS; default: the leg pose) and
        :attr:`feet` has the pedals' hits of the step.

        An env whose simulation diverged comes out with NaN joint positions and velocities, as MuJoCo Warp
        propagates them (MuJoCo C instead resets such an env's data and goes on from there, which the time
        in its state shows): the training runner's NaN/Inf guard then stops training and names it.
        """
        time_before = self.state[:, 0].copy()
        self._ctrl[:, :, self.act] = q_d[:, None, :]
        if self.feet is not None:
            self._ctrl[:, :, self.feet.act] = (self.feet.q_default if q_legs is None else q_legs)[:, None, :]
        self._pool.rollout(
            [self.models[w] for w in self.world],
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
        diverged = self.state[:, 0] < time_before + (self.decimation - 0.5) * self.model.opt.timestep
        if diverged.any():
            self.state[diverged, 1 : 1 + self.model.nq + self.model.nv] = np.nan
        sd = self._sensor_out.transpose(1, 0, 2)  # [substep, N, sensordata]
        touching, force = read_contacts(sd, self.found_adr, self.force_adr)  # [K, N, 2, 6]
        self.hit_state = hit_control_step(self.hit_state, touching, force, self.threshold, self.decimation)
        if self.feet is not None:
            self.feet.after_step(sd, self.qpos, self.threshold, self.decimation)
        self.steps_taken += 1
        return self.hit_state

    def stale_tips(self) -> np.ndarray:
        """``[N, 2, 3]`` stick tips at the state before the last substep of the last step (mjlab's rewards)."""
        return self._sensor_out[:, -1][:, self._tip_adr]

    def stale_qacc(self) -> np.ndarray:
        """``[N, 15]`` joint accelerations of the last substep's forward dynamics (mjlab's ``joint_acc``)."""
        sd = self._sensor_out[:, -1]
        axis = quat_rotate(sd[:, self._quat_adr], np.broadcast_to(self._axis, (self.num_envs, *self._axis.shape)))
        return np.einsum("njk,njk->nj", axis, sd[:, self._angacc_adr] - sd[:, self._parent_adr])

    def tips(self) -> np.ndarray:
        """``[N, 2, 3]`` stick tips (world) of the current state (``mj_kinematics`` of each env)."""
        m, d = self.model, self._kin
        out = np.empty((self.num_envs, 2, 3))
        qpos = self.qpos
        for r in range(self.num_envs):
            d.qpos[:] = qpos[r]
            mujoco.mj_kinematics(m, d)
            out[r] = d.site_xpos[self.tip_sites]
        return out

    def close(self) -> None:
        self._pool.close()
