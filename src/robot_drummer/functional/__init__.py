"""The drumming MDP's math as pure functions of torch arrays, shared by every backend.

:mod:`.hits` (onset detection per physics substep) and :mod:`.mdp`
(observations, actions, rewards, score counts). The mjlab sensor and terms
are thin adapters around these functions, and the native MuJoCo rollouts
call the same functions, so the two backends cannot drift apart by
re-typing. This package imports neither mjlab nor warp (an import-linter
contract checks it).
"""
