"""What the task options make of a song, for every backend: segments, lookahead, the song state's
config and the planner data an env reads.

Pure: no simulator engine is imported (the planner runs only in :func:`plan_for_env`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict

from robot_drummer.mdp.layout import LayoutPlan, SongLayout, plan_layout, song_gap_steps
from robot_drummer.mdp.song import SongCfg
from robot_drummer.mdp.sticks import stick_targets
from robot_drummer.mdp.terms import lookahead_steps
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.segments import Segment, segment_chain
from robot_drummer.options.task import TaskOptions, check_rate
from robot_drummer.scene_cfg import ACTUATED_JOINTS


def history_steps(opts: TaskOptions) -> int:
    """H: the recent steps of hits the song state keeps (tolerance and re-strike terms)."""
    return max(8, 2 * opts.tolerance_steps + 1, opts.restrike_window)


def song_layout(chains: ContactChain | Sequence[ContactChain], opts: TaskOptions) -> SongLayout:
    """The songs of a training env on its timeline (what the song state and the residual plan use)."""
    # The history terms look back opts.history_steps (plan_tracking reads the timeline there).
    back = max(history_steps(opts), opts.history_steps)
    gap = song_gap_steps(opts.lead_in_steps, opts.tail_steps, lookahead_steps(opts), opts.tolerance_steps, back)
    return SongLayout.of(chains, gap)


def needs_plan(opts: TaskOptions, play: bool = False) -> bool:
    """Whether the env of ``opts`` reads planner data: its actions (residual guidance) or the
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
    """The planner data an env of ``(chain, opts, play)`` reads; None when it reads none.

    This runs the planner drummer of every song (seconds to minutes per song): callers compute it once
    and pass it to the env (or the mjlab config factory), which itself never plans.
    """
    if not needs_plan(opts, play):
        return None
    states = (opts.planner_state_init and not play) or opts.observe_tracking
    return plan_layout(song_layout(chain, opts), opts.planner_cfg(), states=states, progress=progress)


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


def song_cfg(
    chains: Sequence[ContactChain], opts: TaskOptions, play: bool = False, plan: LayoutPlan | None = None
) -> tuple[SongCfg, list[Segment]]:
    """The song state of a training (or ``play``) env of ``chains``, and its segments on the timeline.

    Every backend's song state is set up from this config (mjlab's song command, the native env). A play
    env plays one song, whole, from its lead-in to its tail, with no music state initialization.
    """
    if play and len(chains) != 1:
        raise ValueError("a play env plays one song (roll out each song of a multi-song run on its own)")
    check_rate(chains, opts)
    layout = song_layout(chains, opts)
    segments, segment_song = layout.segments(lambda c: split_song(c, opts, play))
    cfg = SongCfg(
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
    if opts.observe_sticks:
        cfg.stick_targets = stick_targets(layout.chain, opts)
    if plan is not None and opts.planner_state_init and not play:
        cfg.start_qpos, cfg.start_qvel = plan.states()
        cfg.start_states_step = plan.start_step
        cfg.joint_names = tuple(ACTUATED_JOINTS)
    if plan is not None and opts.observe_tracking:
        cfg.track_qpos, cfg.track_step = plan.states()[0], plan.start_step
    return cfg, segments
