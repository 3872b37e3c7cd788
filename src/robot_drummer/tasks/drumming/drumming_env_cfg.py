"""The drumming task's mjlab environment config, built by a factory from a song and options.

``make_drumming_env_cfg(chain, TaskOptions(...))`` returns a plain
``ManagerBasedRlEnvCfg``: scene (drummer + kit + hit sensor), the song command,
observations, joint-position actions, the paper's rewards, and the segment
termination. Everything the paper ablates is a field of
:class:`~robot_drummer.options.task.TaskOptions`;
presets (:mod:`robot_drummer.options.presets`) edit options or terms by name.

The terms are the rows of the term table (:mod:`robot_drummer.mdp.terms`), each an
mjlab class term computing its row on the env (:mod:`.mdp.view`); the song state is
:func:`robot_drummer.mdp.episode.song_cfg`'s. The native backend builds its env from
the same table and song config.

Building a config is cheap and pure: the planner drummer's data that residual
guidance and planner state initialization read (minutes of set-up on a long
song) is computed by the caller with :func:`~robot_drummer.mdp.episode.plan_for_env`
and passed in as ``plan=``. Code that only needs a setting of the env reads it from
the options (:mod:`robot_drummer.mdp`) rather than building a config.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypedDict

import numpy as np
from mjlab.envs import ManagerBasedRlEnvCfg
from mjlab.envs.mdp import reset_joints_by_offset
from mjlab.managers.event_manager import EventTermCfg
from mjlab.managers.observation_manager import ObservationGroupCfg, ObservationTermCfg
from mjlab.managers.reward_manager import RewardTermCfg
from mjlab.managers.scene_entity_config import SceneEntityCfg
from mjlab.managers.termination_manager import TerminationTermCfg
from mjlab.sim import SimulationCfg
from mjlab.viewer import ViewerConfig

from robot_drummer.mdp.episode import checked_plan, max_episode_steps, song_cfg
from robot_drummer.mdp.layout import LayoutPlan
from robot_drummer.mdp.terms import TERMS, TermTable
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.segments import Segment
from robot_drummer.options.perturb import draw_worlds
from robot_drummer.options.task import TaskOptions
from robot_drummer.sim.names import ACTUATED_JOINTS, ROBOT
from robot_drummer.sim.scene import drumming_scene_cfg, mujoco_cfg
from robot_drummer.tasks.drumming import mdp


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


def song_command_cfg(
    chains: Sequence[ContactChain], opts: TaskOptions, play: bool = False, plan: LayoutPlan | None = None
) -> tuple[mdp.SongCommandCfg, list[Segment]]:
    """mjlab's song command of a training (or ``play``) env: the shared :func:`song_cfg` as a command term."""
    song, segments = song_cfg(chains, opts, play, plan)
    return mdp.SongCommandCfg(**song.fields()), segments


def observation_cfgs(opts: TaskOptions, randomize: bool, table: TermTable = TERMS) -> dict[str, ObservationGroupCfg]:
    """The actor's and the critic's observation groups: a table term per row of ``observation_terms``."""

    def term(name: str) -> ObservationTermCfg:
        row = table.observation(name)
        params = row.params(opts) | ({"noisy": True} if randomize and row.sensed else {})
        frames = row.frames(opts)  # mjlab's term history (backfilled after a reset), as the native env's
        return ObservationTermCfg(
            func=mdp.table_observation, params=mdp.term_params(row, params), history_length=frames if frames > 1 else 0
        )

    actor = {name: term(name) for name in table.observation_terms(opts)}
    return {
        "actor": ObservationGroupCfg(dict(actor), enable_corruption=False),
        "critic": ObservationGroupCfg(dict(actor), enable_corruption=False),
    }


def reward_cfgs(opts: TaskOptions, table: TermTable = TERMS) -> dict[str, RewardTermCfg]:
    """Every reward row as a table term. Every term stays in the config (weight 0 = off, and mjlab
    skips computing it), so a variant can switch any term back on by name."""
    return {
        row.name: RewardTermCfg(func=mdp.table_reward, weight=w, params=mdp.term_params(row, params))
        for row, w, params in table.rewards_of(opts)
    }


class _JointActionKw(TypedDict):
    """The fields the plain and the residual joint-position action configs share."""

    entity_name: str
    actuator_names: tuple[str, ...]
    scale: float
    use_default_offset: bool
    offset: dict[str, float]
    preserve_order: bool
    max_latency: int


def make_drumming_env_cfg(
    chain: ContactChain | Sequence[ContactChain],
    opts: TaskOptions | None = None,
    play: bool = False,
    plan: LayoutPlan | None = None,
    seed: int = 0,
    table: TermTable = TERMS,
) -> ManagerBasedRlEnvCfg:
    """Env config for playing ``chain``. ``play=True``: whole song, no music state init.

    Several chains: one env over all the songs' segments (multi-song training, see
    :mod:`~robot_drummer.mdp.layout`); ``play`` takes one song.

    ``plan``: the planner data of residual guidance and planner state initialization
    (:func:`~robot_drummer.mdp.episode.plan_for_env`; ignored when the options read none). The
    factory only copies arrays: it runs no planner and steps no simulator. ``seed``: the randomized
    training worlds' (``opts.randomize``; a play env plays the nominal world). ``table``: the terms
    (:data:`~robot_drummer.mdp.terms.TERMS`, the native env's too).
    """
    opts = opts or TaskOptions()
    opts.validate()
    plan = checked_plan(opts, plan, play)
    hz = opts.fps
    chains = [chain] if isinstance(chain, ContactChain) else list(chain)
    song_cmd, segments = song_command_cfg(chains, opts, play, plan)
    randomize = opts.randomize > 0 and not play
    events = {
        "reset_robot": EventTermCfg(
            func=reset_joints_by_offset,
            mode="reset",
            params={"position_range": (0.0, 0.0), "velocity_range": (0.0, 0.0), "asset_cfg": SceneEntityCfg(ROBOT)},
        ),
        "record_hits": EventTermCfg(func=mdp.record_hits, mode="step"),
    }
    if randomize:  # the native env's worlds (the same seed draws the same ones)
        worlds = draw_worlds(opts.randomize, np.random.default_rng(seed), opts.randomize_latency)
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
        max_latency=opts.randomize_latency if randomize else 0,
    )
    if plan is not None and opts.guidance == "residual":  # one planner per song, on the env's timeline
        action: mdp.DrummerJointPositionActionCfg = mdp.ResidualJointPositionActionCfg(
            residual_scale=opts.residual_scale,
            plan_lead=opts.plan_lead,
            plan=plan.actions(),
            plan_start_step=plan.start_step,
            **action_kw,
        )
    else:
        action = mdp.DrummerJointPositionActionCfg(**action_kw)
    return ManagerBasedRlEnvCfg(
        decimation=opts.decimation,
        scene=drumming_scene_cfg(
            opts.drummer, opts.kit, opts.force_threshold, opts.decimation, opts.num_envs, opts.full_kit
        ),
        observations=observation_cfgs(opts, randomize, table),
        actions={mdp.ACTION_NAME: action},
        commands={mdp.SONG_COMMAND: song_cmd},
        events=events,
        rewards=reward_cfgs(opts, table),
        terminations={"segment_done": TerminationTermCfg(func=mdp.segment_done, time_out=False)},
        # The full kit: + the feet on the footboards, the beater, the hi-hat stop and the pedals' limits.
        sim=SimulationCfg(
            nconmax=24 if opts.full_kit else 16, njmax=96 if opts.full_kit else 64, mujoco=mujoco_cfg(opts.physics_dt)
        ),
        viewer=viewer_config(opts.full_kit),
        episode_length_s=max_episode_steps(segments, opts) / hz,
        scale_rewards_by_dt=False,
        is_finite_horizon=True,
    )
