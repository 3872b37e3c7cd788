"""The planner drummer: stick assignment, IK strike poses, timed joint targets (imports sim, music and metrics).

This package's ``__init__`` imports nothing, so :mod:`robot_drummer.planner.params` loads without a
simulator. The modules that need one import :mod:`robot_drummer.sim` (hence mjlab, whose entry point
imports the task) before any planner module the task imports: see :mod:`robot_drummer.planner.cfg`,
which imports no simulator.
"""
