"""The generalist drummer: one network that plays any groove at once, learned from the planner.

:mod:`~robot_drummer.generalist.demos` records the planner's (and the network's) full-song
rollouts labelled with the planner's actions; :mod:`~robot_drummer.generalist.learn`
behaviour-clones them into one rsl_rl actor and runs DAgger; :mod:`~robot_drummer.generalist.shipped`
is the checkpoint the package ships (``--policy generalist``).
"""

from __future__ import annotations

from pathlib import Path

from robot_drummer.errors import UsageError

# A generalist run's own record: its command, options, files, the planner's F1 on each, its rounds.
STATE_FILE = "generalist.json"
# The run directory the package ships (run.json, chain.npz, generalist.json, one checkpoint).
SHIPPED = Path(__file__).with_name("shipped")


def shipped_run() -> Path:
    """The shipped generalist's run directory (UsageError if this installation lacks it)."""
    if not (SHIPPED / "run.json").is_file():
        raise UsageError(f"generalist: this installation ships no checkpoint ({SHIPPED} is missing)", "policy")
    return SHIPPED
