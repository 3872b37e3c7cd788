"""The native backend: the drumming env in plain MuJoCo C on a thread pool.

:mod:`.sim` steps N scenes (``mujoco.rollout``), :mod:`.train_env` is the
training env of ``train --backend native``, :mod:`.env` the play env of
``evaluate``/``play``/``view``/``export``, :mod:`.observations` the
observation terms both compute.
"""
