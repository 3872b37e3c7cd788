"""Unitree G1 drumming env configs and the named task variants (presets).

A preset is a function ``TaskOptions -> TaskOptions``; the CLI
(``train --preset``) and the benchmarks share them from here.

* ``paper`` — the paper's exact-step contact reward (the default);
* ``fast`` — strikes within ±1 control step count as correct and re-strikes
  of a drum within 3 steps cost 0.5: learns visibly on a CPU in minutes
  (BENCHMARKS.md). Evaluation always uses the paper's metric.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from mjlab.envs import ManagerBasedRlEnvCfg

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.song import load_song
from robot_drummer.music.songs import DEFAULT_SONG
from robot_drummer.tasks.drumming.drumming_env_cfg import TaskOptions, make_drumming_env_cfg, plan_for_env

PAPER_NUM_ENVS = 8192  # the paper's parallel envs (Isaac Gym on an RTX 4090)


def paper_preset(opts: TaskOptions) -> TaskOptions:
    """The paper's reward: exact-step credit, no re-strike penalty."""
    return opts.replace(tolerance_steps=0, rewards=dataclasses.replace(opts.rewards, restrike=0.0))


def fast_preset(opts: TaskOptions) -> TaskOptions:
    """±1-step credit and a re-strike penalty of 0.5 (learns faster on a CPU)."""
    return opts.replace(tolerance_steps=1, rewards=dataclasses.replace(opts.rewards, restrike=-0.5))


PRESETS: dict[str, Callable[[TaskOptions], TaskOptions]] = {"paper": paper_preset, "fast": fast_preset}


def unitree_g1_drumming_env_cfg(
    chain: ContactChain | None = None, opts: TaskOptions | None = None, play: bool = False
) -> ManagerBasedRlEnvCfg:
    """The G1 drumming env of ``chain`` (default: the built-in default song at the paper's scale)."""
    if chain is None:
        chain = load_song(f"builtin:{DEFAULT_SONG}").chain
    if opts is None:
        opts = TaskOptions(num_envs=1 if play else PAPER_NUM_ENVS)
    return make_drumming_env_cfg(chain, opts, play=play, plan=plan_for_env(chain, opts, play=play))
