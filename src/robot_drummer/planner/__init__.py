"""The planner drummer: stick assignment, IK strike poses, timed joint targets (imports sim and music only)."""

# robot_drummer.sim imports mjlab, whose __init__ loads our task entry point
# (robot_drummer.tasks.drumming.config.g1), which imports planner.cfg. Importing sim
# here, before any planner module, lets that happen with no planner module
# half-initialized (tests/test_architecture.py imports planner.plan first to check it).
import robot_drummer.sim  # noqa: F401
