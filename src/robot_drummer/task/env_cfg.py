"""The drumming task's mjlab environment config, built by a factory from a song and options.

``drumming_env_cfg(chain, TaskOptions(...))`` returns a plain
``ManagerBasedRlEnvCfg``: scene (drummer + kit + hit sensor), the song command,
observations, joint-position actions, the paper's rewards, and the segment
termination. Everything the paper ablates is a field of :class:`TaskOptions`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from mjlab.envs import ManagerBasedRlEnvCfg
from mjlab.envs.mdp import action_rate_l2, joint_acc_l2, joint_pos_rel, joint_vel_rel, last_action, reset_joints_by_offset
from mjlab.envs.mdp.actions import JointPositionActionCfg
from mjlab.managers.event_manager import EventTermCfg
from mjlab.managers.observation_manager import ObservationGroupCfg, ObservationTermCfg
from mjlab.managers.reward_manager import RewardTermCfg
from mjlab.managers.scene_entity_config import SceneEntityCfg
from mjlab.managers.termination_manager import TerminationTermCfg
from mjlab.scene import SceneCfg
from mjlab.sim import MujocoCfg, SimulationCfg
from mjlab.viewer import ViewerConfig
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.segments import segment_chain
from robot_drummer.sim.hits import DrumHitSensorCfg
from robot_drummer.sim.kit import KitCfg, kit_entity_cfg
from robot_drummer.sim.robot import ACTUATED_JOINTS, DrummerCfg, drummer_entity_cfg
from robot_drummer.task import mdp
from robot_drummer.task.guidance import ResidualJointPositionActionCfg, planner_targets
from robot_drummer.task.song_command import SongCommandCfg

OBS_VARIANTS = ("goals", "phase", "none")


@dataclass
class RewardWeights:
    """The paper's reward table; 0 switches a term off."""

    correct: float = 1.0
    wrong: float = -0.5
    missed: float = -2.0
    proximity: float = -1.0
    action_rate: float = -1.0e-3
    joint_acc: float = -2.5e-7
    restrike: float = 0.0  # not in the paper: same drum again within restrike_window steps


@dataclass
class TaskOptions:
    """Knobs of the drumming MDP (defaults: the paper's setup)."""

    num_envs: int = 64
    # Temporal decomposition: segment_seconds (or num_segments); decomposition=False
    # trains on the whole song per episode.
    decomposition: bool = True
    segment_seconds: float = 4.0
    num_segments: int | None = None
    music_state_init: bool = True
    lookahead_s: float = 0.5
    observation: str = "goals"  # goals | phase | none
    rewards: RewardWeights = field(default_factory=RewardWeights)
    tolerance_steps: int = 0
    restrike_window: int = 3
    action_scale: float = 0.5  # β in q_d = β·a + q0
    force_threshold: float = 5.0  # N, minimum normal force of a hit
    physics_dt: float = 0.005
    decimation: int = 4  # 50 Hz policy with 5 ms physics
    lead_in_steps: int = 10
    tail_steps: int = 10
    # Planner guidance: "none" (pure RL, the paper) or "residual" (the policy
    # corrects the planner drummer's actions by at most residual_scale).
    guidance: str = "none"
    residual_scale: float = 0.25
    kit: KitCfg = field(default_factory=KitCfg)
    drummer: DrummerCfg = field(default_factory=DrummerCfg)

    def validate(self) -> None:
        if self.guidance not in ("none", "residual"):
            raise ValueError(f"guidance must be 'none' or 'residual', got {self.guidance!r}")
        if self.observation not in OBS_VARIANTS:
            raise ValueError(f"observation must be one of {OBS_VARIANTS}, got {self.observation!r}")
        if self.num_envs < 1:
            raise ValueError("num_envs must be >= 1")
        if self.segment_seconds <= 0 and self.num_segments is None:
            raise ValueError("segment_seconds must be positive")
        if self.tolerance_steps < 0 or self.lookahead_s < 0:
            raise ValueError("tolerance and lookahead must be >= 0")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "TaskOptions":
        d = dict(d)
        d["rewards"] = RewardWeights(**d.get("rewards", {}))
        kit = dict(d.get("kit", {}))
        if "offset" in kit:
            kit["offset"] = tuple(kit["offset"])
        d["kit"] = KitCfg(**kit)
        dr = dict(d.get("drummer", {}))
        from robot_drummer.sim.robot import PDGains, StickCfg

        stick = {k: tuple(v) if isinstance(v, list) else v for k, v in dr.get("stick", {}).items()}
        gains = {k: tuple(v) for k, v in dr.get("gains", {}).items()}
        d["drummer"] = DrummerCfg(stick=StickCfg(**stick), gains=PDGains(**gains), default_pose=dr.get("default_pose") or DrummerCfg().default_pose)
        return cls(**d)


def control_hz(opts: TaskOptions) -> float:
    return 1.0 / (opts.physics_dt * opts.decimation)


def drumming_env_cfg(chain: ContactChain, opts: TaskOptions | None = None, play: bool = False) -> ManagerBasedRlEnvCfg:
    """Env config for playing ``chain``. ``play=True``: whole song, no music state init."""
    opts = opts or TaskOptions()
    opts.validate()
    hz = control_hz(opts)
    if abs(hz - chain.fps) > 1e-6:
        raise ValueError(f"chain is at {chain.fps:g} Hz but the policy runs at {hz:g} Hz")
    whole_song = play or not opts.decomposition
    if whole_song:
        segments = segment_chain(chain, num_segments=1)
    elif opts.num_segments is not None:
        segments = segment_chain(chain, num_segments=opts.num_segments)
    else:
        segments = segment_chain(chain, segment_seconds=opts.segment_seconds)
    lookahead = int(round(opts.lookahead_s * hz))
    w = opts.rewards

    song_cmd = SongCommandCfg(
        chain=chain.to_dict(),
        segments=[asdict(s) for s in segments],
        lookahead_steps=lookahead,
        lead_in_steps=opts.lead_in_steps,
        tail_steps=opts.tail_steps,
        music_state_init=opts.music_state_init and not play,
        tolerance_steps=opts.tolerance_steps,
        history_steps=max(8, 2 * opts.tolerance_steps + 1, opts.restrike_window),
    )

    robot_joints = SceneEntityCfg("robot", joint_names=ACTUATED_JOINTS, preserve_order=True)
    actor = {
        "joint_pos": ObservationTermCfg(func=joint_pos_rel, params={"asset_cfg": robot_joints}),
        "joint_vel": ObservationTermCfg(func=joint_vel_rel, params={"asset_cfg": robot_joints}),
        "last_action": ObservationTermCfg(func=last_action),
        "drum_positions": ObservationTermCfg(func=mdp.drum_positions),
        "stick_tips": ObservationTermCfg(func=mdp.stick_tip_positions),
    }
    if opts.observation == "goals":
        actor["contact_goals"] = ObservationTermCfg(func=mdp.contact_goals)
    elif opts.observation == "phase":
        actor["phase"] = ObservationTermCfg(func=mdp.segment_phase)
    if opts.guidance == "residual":
        actor["planner_targets"] = ObservationTermCfg(func=planner_targets)
    observations = {
        "actor": ObservationGroupCfg(dict(actor), enable_corruption=False),
        "critic": ObservationGroupCfg(dict(actor), enable_corruption=False),
    }

    tol = {"tolerance": opts.tolerance_steps}
    candidates = {
        "correct_strikes": (mdp.correct_strikes, w.correct, tol),
        "wrong_strikes": (mdp.wrong_strikes, w.wrong, tol),
        "missed_strikes": (mdp.missed_strikes, w.missed, tol),
        "proximity": (mdp.proximity, w.proximity, {}),
        "action_rate": (action_rate_l2, w.action_rate, {}),
        "joint_acc": (joint_acc_l2, w.joint_acc, {"asset_cfg": robot_joints}),
        "restrike": (mdp.restrikes, w.restrike, {"window": opts.restrike_window}),
    }
    rewards = {name: RewardTermCfg(func=f, weight=wt, params=p) for name, (f, wt, p) in candidates.items() if wt != 0}

    events = {
        "reset_robot": EventTermCfg(
            func=reset_joints_by_offset,
            mode="reset",
            params={"position_range": (0.0, 0.0), "velocity_range": (0.0, 0.0), "asset_cfg": SceneEntityCfg("robot")},
        ),
        "record_hits": EventTermCfg(func=mdp.record_hits, mode="step"),
    }
    action_kw = dict(
        entity_name="robot",
        actuator_names=ACTUATED_JOINTS,
        scale=opts.action_scale,
        use_default_offset=False,  # offset q0 = the commanded default pose, not the rest pose
        offset=dict(opts.drummer.default_pose),
        preserve_order=True,
    )
    if opts.guidance == "residual":
        action = ResidualJointPositionActionCfg(residual_scale=opts.residual_scale, task=opts.to_dict(), **action_kw)
    else:
        action = JointPositionActionCfg(**action_kw)
    longest = max(s.last_step - s.first_step for s in segments) + opts.lead_in_steps + opts.tail_steps + 2
    return ManagerBasedRlEnvCfg(
        decimation=opts.decimation,
        scene=SceneCfg(
            num_envs=opts.num_envs,
            env_spacing=3.0,
            terrain=None,
            entities={"robot": drummer_entity_cfg(opts.drummer), "kit": kit_entity_cfg(opts.kit)},
            sensors=(DrumHitSensorCfg(force_threshold=opts.force_threshold, decimation=opts.decimation),),
        ),
        observations=observations,
        actions={"joint_pos": action},
        commands={"song": song_cmd},
        events=events,
        rewards=rewards,
        terminations={"segment_done": TerminationTermCfg(func=mdp.segment_done, time_out=False)},
        sim=SimulationCfg(
            nconmax=16,
            njmax=64,
            mujoco=MujocoCfg(timestep=opts.physics_dt, iterations=10, ls_iterations=20),
        ),
        viewer=ViewerConfig(origin_type=ViewerConfig.OriginType.WORLD, distance=2.2, elevation=-25.0, azimuth=200.0, lookat=(0.5, 0.0, 0.8)),
        episode_length_s=longest / hz,
        scale_rewards_by_dt=False,
        is_finite_horizon=True,
    )
