"""The paper's experiments as grids: specs (spec.py), jobs (jobs.py), launchers (launch.py), reports (report.py).

``robot-drummer experiment SPEC.toml`` expands a spec into train → evaluate jobs
(songs × variants × seeds at a budget) in an experiment directory
(:mod:`~robot_drummer.experiments.grid`), runs the ones not done yet here or on
a Ray cluster, and ``robot-drummer report EXPERIMENT_DIR`` tabulates them.
"""
