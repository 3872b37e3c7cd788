"""Unitree G1 drumming env configs (the named task variants live in :mod:`robot_drummer.options.presets`)."""

from __future__ import annotations

from mjlab.envs import ManagerBasedRlEnvCfg

from robot_drummer.mdp.episode import plan_for_env
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.song import load_song
from robot_drummer.music.songs import DEFAULT_SONG
from robot_drummer.options.task import PAPER_NUM_ENVS, TaskOptions
from robot_drummer.tasks.drumming.drumming_env_cfg import make_drumming_env_cfg


def unitree_g1_drumming_env_cfg(
    chain: ContactChain | None = None, opts: TaskOptions | None = None, play: bool = False
) -> ManagerBasedRlEnvCfg:
    """The G1 drumming env of ``chain`` (default: the built-in default song at the paper's scale)."""
    if chain is None:
        chain = load_song(f"builtin:{DEFAULT_SONG}").chain
    if opts is None:
        opts = TaskOptions(num_envs=1 if play else PAPER_NUM_ENVS)
    return make_drumming_env_cfg(chain, opts, play=play, plan=plan_for_env(chain, opts, play=play))
