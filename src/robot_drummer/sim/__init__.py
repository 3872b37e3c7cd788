"""Simulation: the G1 drummer, the kit, hit detection, tip IK, the compiled scene, shared names."""

# mjlab's own __init__ loads the task entry points (robot_drummer.tasks.drumming.config.g1),
# which import this package's modules. Importing mjlab here, before any of them,
# lets that happen with none of ours half-initialized.
import mjlab  # noqa: F401
