"""The drumming task's mjlab environment config, built by a factory from a song and options.

``make_drumming_env_cfg(chain, TaskOptions(...))`` returns a plain
``ManagerBasedRlEnvCfg``: scene (drummer + kit + hit sensor), the song command,
observations, joint-position actions, the paper's rewards, and the segment
termination. Everything the paper ablates is a field of
:class:`~robot_drummer.options.task.TaskOptions`;
presets (:mod:`robot_drummer.options.presets`) edit options or terms by name.

Building a config is cheap and pure: the planner drummer's data that residual
guidance and planner state initialization read (minutes of set-up on a long
song) is computed by the caller with :func:`plan_for_env` and passed in as
``plan=``. Code that only needs a setting of the env reads it from the options
(:func:`observation_terms`, :func:`lookahead_steps`, :func:`viewer_config`)
rather than building a config.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from typing import TypedDict

import numpy as np
from mjlab.envs import ManagerBasedRlEnvCfg
from mjlab.envs.mdp import action_rate_l2, joint_acc_l2, last_action, reset_joints_by_offset
from mjlab.envs.mdp.actions import JointPositionActionCfg
from mjlab.managers.event_manager import EventTermCfg
from mjlab.managers.observation_manager import ObservationGroupCfg, ObservationTermCfg
from mjlab.managers.reward_manager import RewardTermCfg
from mjlab.managers.scene_entity_config import SceneEntityCfg
from mjlab.managers.termination_manager import TerminationTermCfg
from mjlab.sim import SimulationCfg
from mjlab.viewer import ViewerConfig

from robot_drummer.errors import UsageError
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.kit import DRUMS
from robot_drummer.music.segments import Segment, segment_chain
from robot_drummer.options.perturb import draw_worlds
from robot_drummer.options.task import REWARD_TERMS, TaskOptions, check_rate
from robot_drummer.sim.names import KIT, ROBOT, TIP_SITES
from robot_drummer.sim.robot import ACTUATED_JOINTS
from robot_drummer.sim.scene import drumming_scene_cfg, mujoco_cfg
from robot_drummer.tasks.drumming import mdp
from robot_drummer.tasks.drumming.song_layout import LayoutPlan, SongLayout, plan_layout, song_gap_steps


def history_steps(opts: TaskOptions) -> int:
    """H: the recent steps of hits the song state keeps (tolerance and re-strike terms)."""
    return max(8, 2 * opts.tolerance_steps + 1, opts.restrike_window)


def lookahead_steps(opts: TaskOptions) -> int:
    """L: how many control steps past the current one the contact goals show (``lookahead_s`` at the control rate)."""
    return int(round(opts.lookahead_s * opts.fps))


def song_layout(chains: ContactChain | Sequence[ContactChain], opts: TaskOptions) -> SongLayout:
    """The songs of a training env on its timeline (what the song command and the residual plan use)."""
    gap = song_gap_steps(
        opts.lead_in_steps, opts.tail_steps, lookahead_steps(opts), opts.tolerance_steps, history_steps(opts)
    )
    return SongLayout.of(chains, gap)


# The observation terms of what the robot senses (its joints, the kit, its sticks): observation noise
# perturbs these, never the song, the last action or the plan.
SENSED_TERMS = ("joint_pos", "joint_vel", "drum_positions", "stick_tips")


def observation_terms(opts: TaskOptions) -> tuple[str, ...]:
    """The actor's (and the critic's) observation terms, in their order in the observation vector."""
    variant = {"goals": ("contact_goals",), "phase": ("phase",), "none": ()}[opts.observation]
    if opts.observe_velocity:  # validate(): only with the contact goals
        variant = (*variant, "velocity_goals")
    guided = ("planner_targets",) if opts.guidance == "residual" else ()
    return ("joint_pos", "joint_vel", "last_action", "drum_positions", "stick_tips", *variant, *guided)


def needs_plan(opts: TaskOptions, play: bool = False) -> bool:
    """Whether the env config of ``opts`` reads planner data: its actions (residual guidance) or the
    states of its performance (planner state initialization, training envs only)."""
    return opts.guidance == "residual" or (opts.planner_state_init and not play)


def checked_plan(opts: TaskOptions, plan: LayoutPlan | None, play: bool = False) -> LayoutPlan | None:
    """``plan`` if the env of ``(opts, play)`` reads one (ValueError if it is missing), else None."""
    if not needs_plan(opts, play):
        return None
    if plan is None:
        raise ValueError("residual guidance and planner state initialization need the planner's plan (plan_for_env)")
    return plan


def plan_for_env(
    chain: ContactChain | Sequence[ContactChain],
    opts: TaskOptions,
    play: bool = False,
    progress: bool = False,
) -> LayoutPlan | None:
    """The planner data :func:`make_drumming_env_cfg` needs for ``(chain, opts, play)``; None when it needs none.

    This runs the planner drummer of every song (seconds to minutes per song): callers compute it once
    and pass it to the factory, which itself never simulates.
    """
    if not needs_plan(opts, play):
        return None
    states = opts.planner_state_init and not play
    return plan_layout(song_layout(chain, opts), opts.planner_cfg(), states=states, progress=progress)


def viewer_config(full_kit: bool = False) -> ViewerConfig:
    """The drumming scene's camera (:func:`robot_drummer.scene_cfg.scene_camera`, the one ``play --video``
    renders with) as mjlab's viewers read it from the env config."""
    from robot_drummer.scene_cfg import scene_camera

    cam = scene_camera(full_kit)
    return ViewerConfig(
        origin_type=ViewerConfig.OriginType.WORLD,
        distance=cam.distance,
        elevation=cam.elevation,
        azimuth=cam.azimuth,
        lookat=cam.lookat,
    )


def unique_song_names(chains: Sequence[ContactChain]) -> list[str]:
    """One name per song (its chain's name; "#2", "#3" … appended to repeats) for logs and tables."""
    names: list[str] = []
    for i, c in enumerate(chains):
        base = c.name or f"song{i + 1}"
        name, k = base, 1
        while name in names:
            k += 1
            name = f"{base}#{k}"
        names.append(name)
    return names


def split_song(chain: ContactChain, opts: TaskOptions, play: bool = False) -> list[Segment]:
    """The segments one song's episodes play (temporal decomposition; one segment when playing or off)."""
    if play or not opts.decomposition:
        return segment_chain(chain, num_segments=1)
    if opts.num_segments is not None:
        return segment_chain(chain, num_segments=opts.num_segments)
    return segment_chain(chain, segment_seconds=opts.segment_seconds)


def max_episode_steps(segments: Sequence[Segment], opts: TaskOptions) -> int:
    """The longest episode of ``segments`` in control steps (lead-in and tail included, plus a margin)."""
    return max(s.last_step - s.first_step for s in segments) + opts.lead_in_steps + opts.tail_steps + 2


def song_command_cfg(
    chains: Sequence[ContactChain], opts: TaskOptions, play: bool = False, plan: LayoutPlan | None = None
) -> tuple[mdp.SongCommandCfg, list[Segment]]:
    """The song state of a training (or ``play``) env of ``chains``, and its segments on the timeline.

    Every backend's song state is set up from this config (mjlab's song command, the native training env).
    """
    if play and len(chains) != 1:
        raise ValueError("a play env plays one song (roll out each song of a multi-song run on its own)")
    check_rate(chains, opts)
    layout = song_layout(chains, opts)
    segments, segment_song = layout.segments(lambda c: split_song(c, opts, play))
    song_cmd = mdp.SongCommandCfg(
        chain=layout.chain.to_dict(),
        segments=[asdict(s) for s in segments],
        lookahead_steps=lookahead_steps(opts),
        lead_in_steps=opts.lead_in_steps,
        tail_steps=opts.tail_steps,
        music_state_init=opts.music_state_init and not play,
        tolerance_steps=opts.tolerance_steps,
        history_steps=history_steps(opts),
        segment_song=segment_song,
        song_names=unique_song_names(chains),
        song_first_step=list(layout.offsets),
        song_num_steps=[c.num_steps for c in chains],
    )
    if plan is not None and opts.planner_state_init and not play:
        song_cmd.start_qpos, song_cmd.start_qvel = plan.states()
        song_cmd.start_states_step = plan.start_step
        song_cmd.joint_names = tuple(ACTUATED_JOINTS)
    return song_cmd, segments


class _JointActionKw(TypedDict):
    """The fields the plain and the residual joint-position action configs share."""

    entity_name: str
    actuator_names: tuple[str, ...]
    scale: float
    use_default_offset: bool
    offset: dict[str, float]
    preserve_order: bool


def make_drumming_env_cfg(
    chain: ContactChain | Sequence[ContactChain],
    opts: TaskOptions | None = None,
    play: bool = False,
    plan: LayoutPlan | None = None,
    seed: int = 0,
) -> ManagerBasedRlEnvCfg:
    """Env config for playing ``chain``. ``play=True``: whole song, no music state init.

    Several chains: one env over all the songs' segments (multi-song training, see
    :mod:`~robot_drummer.tasks.drumming.song_layout`); ``play`` takes one song.

    ``plan``: the planner data of residual guidance and planner state initialization
    (:func:`plan_for_env`; ignored when :func:`needs_plan` says the options read none). The
    factory only copies arrays: it runs no planner and steps no simulator. ``seed``: the randomized
    training worlds' (``opts.randomize``; a play env plays the nominal world).
    """
    opts = opts or TaskOptions()
    opts.validate()
    plan = checked_plan(opts, plan, play)
    hz = opts.fps
    chains = [chain] if isinstance(chain, ContactChain) else list(chain)
    song_cmd, segments = song_command_cfg(chains, opts, play, plan)
    w = opts.rewards

    def joints() -> SceneEntityCfg:
        return SceneEntityCfg(ROBOT, joint_names=ACTUATED_JOINTS, preserve_order=True)

    def drums() -> SceneEntityCfg:
        return SceneEntityCfg(KIT, body_names=DRUMS, preserve_order=True)

    def tips() -> SceneEntityCfg:
        return SceneEntityCfg(ROBOT, site_names=TIP_SITES, preserve_order=True)

    available = {
        "joint_pos": ObservationTermCfg(func=mdp.joint_pos_rel, params={"asset_cfg": joints()}),
        "joint_vel": ObservationTermCfg(func=mdp.joint_vel_rel, params={"asset_cfg": joints()}),
        "last_action": ObservationTermCfg(func=last_action),
        "drum_positions": ObservationTermCfg(
            func=mdp.drum_positions, params={"kit_cfg": drums(), "robot_cfg": SceneEntityCfg(ROBOT)}
        ),
        "stick_tips": ObservationTermCfg(func=mdp.stick_tip_positions, params={"tips_cfg": tips()}),
        "contact_goals": ObservationTermCfg(func=mdp.contact_goals),
        "velocity_goals": ObservationTermCfg(func=mdp.velocity_goals),
        "phase": ObservationTermCfg(func=mdp.segment_phase),
        "planner_targets": ObservationTermCfg(func=mdp.planner_targets),
    }
    randomize = opts.randomize > 0 and not play
    if randomize:  # what the robot senses carries its world's noise (not the song, the action or the plan)
        for name in SENSED_TERMS:
            term = available[name]
            term.params = {"of": term.func, **term.params}
            term.func = mdp.with_world_noise
    actor = {name: available[name] for name in observation_terms(opts)}
    observations = {
        "actor": ObservationGroupCfg(dict(actor), enable_corruption=False),
        "critic": ObservationGroupCfg(dict(actor), enable_corruption=False),
    }

    tol = {"tolerance": opts.tolerance_steps}
    terms = {
        "correct_strikes": (mdp.correct_strikes, tol),
        "wrong_strikes": (mdp.wrong_strikes, tol),
        "missed_strikes": (mdp.missed_strikes, tol),
        "proximity": (mdp.proximity, {"kit_cfg": drums(), "tips_cfg": tips()}),
        "action_rate": (action_rate_l2, {}),
        "joint_acc": (joint_acc_l2, {"asset_cfg": joints()}),
        "restrike": (mdp.restrikes, {"window": opts.restrike_window}),
        "velocity_error": (mdp.velocity_error, {}),
    }
    # Every term stays in the config (weight 0 = off, and mjlab skips computing it),
    # so a variant can switch any term back on by name.
    rewards = {
        name: RewardTermCfg(func=f, weight=getattr(w, REWARD_TERMS[name]), params=p) for name, (f, p) in terms.items()
    }

    events = {
        "reset_robot": EventTermCfg(
            func=reset_joints_by_offset,
            mode="reset",
            params={"position_range": (0.0, 0.0), "velocity_range": (0.0, 0.0), "asset_cfg": SceneEntityCfg(ROBOT)},
        ),
        "record_hits": EventTermCfg(func=mdp.record_hits, mode="step"),
    }
    if randomize:
        if opts.randomize_latency:
            raise UsageError("action latency is randomized on the native backend only", "randomize_latency")
        worlds = draw_worlds(opts.randomize, np.random.default_rng(seed), latency=False)
        events[mdp.RANDOMIZE_EVENT] = EventTermCfg(
            func=mdp.randomize_world, mode="reset", params={"worlds": worlds, "seed": seed}
        )
    action_kw = _JointActionKw(
        entity_name=ROBOT,
        actuator_names=ACTUATED_JOINTS,
        scale=opts.action_scale,
        use_default_offset=False,  # offset q0 = the commanded default pose, not the rest pose
        offset=dict(opts.drummer.default_pose),
        preserve_order=True,
    )
    if plan is not None and opts.guidance == "residual":  # one planner per song, on the env's timeline
        action: JointPositionActionCfg = mdp.ResidualJointPositionActionCfg(
            residual_scale=opts.residual_scale, plan=plan.actions(), plan_start_step=plan.start_step, **action_kw
        )
    else:
        action = JointPositionActionCfg(**action_kw)
    return ManagerBasedRlEnvCfg(
        decimation=opts.decimation,
        scene=drumming_scene_cfg(
            opts.drummer, opts.kit, opts.force_threshold, opts.decimation, opts.num_envs, opts.full_kit
        ),
        observations=observations,
        actions={mdp.ACTION_NAME: action},
        commands={mdp.SONG_COMMAND: song_cmd},
        events=events,
        rewards=rewards,
        terminations={"segment_done": TerminationTermCfg(func=mdp.segment_done, time_out=False)},
        # The full kit: + the feet on the footboards, the beater, the hi-hat stop and the pedals' limits.
        sim=SimulationCfg(
            nconmax=24 if opts.full_kit else 16, njmax=96 if opts.full_kit else 64, mujoco=mujoco_cfg(opts.physics_dt)
        ),
        viewer=viewer_config(),
        episode_length_s=max_episode_steps(segments, opts) / hz,
        scale_rewards_by_dt=False,
        is_finite_horizon=True,
    )
