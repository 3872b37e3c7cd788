"""The native backend: the drumming env in plain MuJoCo C on a thread pool.

:mod:`.sim` steps N scenes (``mujoco.rollout``), :mod:`.env` is the env — training
(``train --backend native``) and play (``evaluate``/``play``/``view``/``export``) — and
:mod:`.view` what the term table reads of it.
"""
