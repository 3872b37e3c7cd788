"""The planner drummer: stick assignment, IK strike poses, timed joint targets (imports sim, music and metrics).

This package's ``__init__`` imports nothing, so :mod:`robot_drummer.planner.params` loads without a
simulator. The modules that need one import :mod:`robot_drummer.sim` (plain MuJoCo; mjlab only when a
scene is compiled, :mod:`robot_drummer.sim.cache`); :mod:`robot_drummer.planner.cfg`, which the task
imports, imports no simulator.
"""
