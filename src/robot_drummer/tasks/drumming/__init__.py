"""The drumming task: a fixed-base G1 plays a ContactChain on a six-piece kit.

* :mod:`.drumming_env_cfg` — ``make_drumming_env_cfg(chain, TaskOptions)``, the plain env config;
* :mod:`.mdp` — mjlab terms (song command, observations, rewards, actions, terminations),
  thin adapters around the pure functions of :mod:`robot_drummer.functional`;
* :mod:`.config.g1` — the G1 variants, the PPO config and the mjlab registration;
* :mod:`.rl` — the runner (atomic checkpoints, training F1) and behaviour cloning.
"""
