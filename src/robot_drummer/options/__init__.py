"""The option dataclasses of a run: task, PPO, presets, run config — no simulator imported.

Every knob is one field (:func:`~robot_drummer.options.fields.knob`: default and help);
the command line's flags and the experiment specs' keys are read from those fields.
Importing any module here loads neither torch, mjlab, warp nor MuJoCo (tests/test_cli_imports.py).
"""
